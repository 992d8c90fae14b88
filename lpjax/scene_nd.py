"""2D scenes from YAML: a bed or pool in a container (the tungsten powder trough, the
mercury thimble), its outputs and its headline diagnostic; the mercury jet has its own
module (:mod:`lpjax.scene_jet`) and is dispatched from here.

A scene file has the sections of a 1D case (:mod:`lpjax.scene1d`) plus the physics the
scene declares::

    scene:      kind (powder-trough, mercury-thimble), name, geometry (n, width, depth),
                surface perturbation, gas_gap (m; > 0: a lid that far above the surface
                and the gap filled with the gas of section gas), t_end
    gas:        rho, pressure, gamma of the ideal gas in the gap (air by default); two
                materials then (lpjax.materials.mixture), the headline over the bed only
    material:   the powder EOS coefficients (lpjax.materials.TungstenPowder), or for the
                thimble mercury's (lpjax.materials.Mercury: gamma, rho0, c0,
                p_cavitation, p_vapour; its step has the cavitation model)
    beam:       the pulse (lpjax.beam): sigma (a Gaussian) or table (a CSV of x, y,
                energy_density on a full grid, in the scene's coordinates: x from the
                trough's middle, y from its floor; table_energy_unit, table_length_unit;
                a relative path is taken from the working directory, else from the
                scene file's folder), protons_per_pulse, energy_per_proton (null: from
                the table's absolute values), gruneisen, pulse_length (s; 0:
                instantaneous); longitudinal_table (a CSV of z, energy_density, relative
                weights, instead of the uniform profile over the trough's 4 cm;
                longitudinal_length_unit) and section_z (m along the beam where the
                section lies; default the middle of the uniform length, or the table's peak)
    gravity:    g (m/s^2); 0 builds a step without a gravity term
    numerics:   order, cfl, limiter, precision, chunk, closure, kappa (search radius in
                local spacings; null: 2.5, lpjax.pairs.KAPPA), dissipation ("axis" or
                "normal", lpjax.sweep.normal_jump), jump_ratio (particles across a larger
                pressure ratio are at a jump, and the closure leaves out those compressed
                or only on its low side, lpjax.sweep.closure_fixed_at_jump; .inf: none),
                pair_radius ("min", "max" or a cap c >= 1, lpjax.pairs.pair_radius;
                null: 2, lpjax.pairs.PAIR_RADIUS), reference_pressure ("min" or
                "zero": the constant taken from the pair pressures in the momentum
                flux, lpjax.sweep.reference_pressure_of; 0 at a free surface or a
                pressure jump)
    output:     dir, name, snapshots, plot, progress

Unknown keys are refused, naming the key and the valid ones. :func:`run_case` writes, in
a run directory: ``config.yaml``, an HDF5 snapshot at t = 0 and at ``output.snapshots``
equal intervals with an XDMF series for ParaView, a PNG frame per snapshot
(``frame_*.png``, particles coloured by u_y), ``splash.png`` (splash velocity and lift
height against time) and ``summary.json``; it prints the headline numbers as a table and
then one JSON line.

Headline diagnostic (docs/applications.md): the splash velocity, the largest upward
particle velocity, and the lift height, the rise of the highest particle above its start.
"""
from __future__ import annotations

import json
import time as _time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import io as lpio
from .config import Choice, ConfigError, Required, dump_config, load_config, set_by_dotted, validate
from .geometry import CLOSURE_ITERS
from .scene1d import SCHEMA as SCHEMA_1D
from .scene1d import _check_numerics, _check_output, _count, _fields, _new_run_dir, _number
from .sweep import JUMP_RATIO, REFERENCE_PRESSURES

__all__ = ["KINDS", "SCHEMA", "resolve", "load_case", "build_problem", "run_case", "splash"]

KINDS = ("powder-trough", "mercury-thimble", "mercury-jet")  # the jet's: lpjax.scene_jet
CONTAINED = ("powder-trough", "mercury-thimble")  # a bed or pool in a container: this module

TABLE_KEYS = {  # a deposition table instead of the Gaussian, and the pulse length (every 2D scene's beam)
    "table": None,  # CSV x, y, energy_density (a FLUKA export), in the scene's coordinates
    "table_energy_unit": Choice("GeV/cm^3", "J/m^3"),
    "table_length_unit": Choice("cm", "mm", "m"),
    "pulse_length": 0.0,  # s; 0: instantaneous (the rise is in the initial pressure)
    "longitudinal_table": None,  # CSV z, energy_density (relative weights) instead of the uniform profile
    "longitudinal_length_unit": Choice("cm", "mm", "m"),
    "section_z": None,  # m along the beam where the 2D section lies; default: the profile's peak
}

SCHEMA = {
    "scene": {
        "kind": Choice(*CONTAINED, doc="what is simulated"),
        "name": None,
        "n": 10,  # particles across the bed's depth
        "width": 0.02,  # trough width (m)
        "depth": 0.01,  # bed depth (m)
        "amplitude": 0.0,  # surface perturbation (m); 0: flat
        "wavelength": None,  # of a cosine perturbation (m); default: the width
        "seed": None,  # random perturbation (five modes) instead of a cosine
        "gas_gap": 0.0,  # m; > 0: a lid this far above the surface, the gap filled with the gas below
        "t_end": Required(float, doc="final time (s)"),
    },
    "gas": {  # the gas in the gap (scene.gas_gap > 0): an ideal gas, air by default
        "rho": 1.2,  # kg/m^3
        "pressure": 1.0e5,  # Pa
        "gamma": 1.4,
    },
    "material": {
        "gamma": 10.0,
        "rho0": 9650.0,  # bulk density (kg/m^3)
        "n": 0.5,  # compaction exponent of the offset
        "c0": 100.0,  # sound speed at rest (m/s)
    },
    "beam": {
        "sigma": 0.002,  # transverse Gaussian (m), centred in the bed
        **TABLE_KEYS,
        "protons_per_pulse": 3e11,
        "energy_per_proton": None,  # J deposited in the bed per proton; default 1e-12, or with a table
        # null (or absent): from the table's absolute values
        "gruneisen": 1.7,  # dP = Gamma_G q
    },
    "gravity": 9.81,
    "numerics": {
        "order": Choice(2, 1),
        "cfl": 0.4,
        "limiter": Choice("extremum", "vanleer", "none"),
        "precision": Choice("float64", "float32"),
        "chunk": 64,
        "closure": CLOSURE_ITERS,  # Jacobi sweeps of the area closure (lpjax.geometry.close)
        "kappa": None,  # null: lpjax.pairs.KAPPA (2.5 in 2D)
        "dissipation": Choice("axis", "normal"),  # lpjax.sweep.normal_jump
        "jump_ratio": JUMP_RATIO,  # lpjax.sweep.jump; .inf closes the areas everywhere
        "pair_radius": None,  # null: lpjax.pairs.PAIR_RADIUS (a cap of 2); "min", "max" or a cap c >= 1
        "reference_pressure": Choice(*REFERENCE_PRESSURES),  # lpjax.sweep.reference_pressure_of; the first is the default
    },
    "output": SCHEMA_1D["output"],  # the same output section as a 1D case
}


DEFAULT_ENERGY_PER_PROTON = 1e-12  # J per proton in the bed, when no table gives it

# The mercury thimble's material section (lpjax.materials.Mercury) replaces the powder's;
# its other sections are the trough's (the thimble's cross-section is the same container).
MERCURY_MATERIAL = {"gamma": 8.8, "rho0": 13534.0, "c0": 1451.4, "p_cavitation": -1.0e5,
                    "p_vapour": 0.0}


def _schema(kind) -> dict:
    if kind != "mercury-thimble":
        return SCHEMA
    return {**SCHEMA, "material": MERCURY_MATERIAL}


def is_scene_nd(cfg: Mapping) -> bool:
    """True when a raw config's scene kind is one of this module's (else it is 1D)."""
    scene = cfg.get("scene") if isinstance(cfg, Mapping) else None
    return isinstance(scene, Mapping) and scene.get("kind") in KINDS


def resolve(cfg: Mapping) -> dict:
    """Validate a scene and return it with every default filled in (idempotent); raises
    :class:`ConfigError` naming the offending key."""
    if _jet(cfg):
        from . import scene_jet
        return scene_jet.resolve(cfg)
    kind = cfg.get("scene", {}).get("kind") if isinstance(cfg.get("scene"), Mapping) else None
    out = validate(cfg, _schema(kind))
    s = out["scene"]
    s["name"] = s["name"] or s["kind"]
    _count("scene.n (particles across the depth)", s["n"])
    if s["n"] < 8:
        raise ConfigError(f"scene.n must be >= 8 particles across the depth; got {s['n']}")
    for key in ("width", "depth", "t_end"):
        if not _number(f"scene.{key}", s[key]) > 0:
            raise ConfigError(f"scene.{key} must be > 0; got {s[key]!r}")
    if not 0 <= _number("scene.amplitude", s["amplitude"]) < s["depth"]:
        raise ConfigError(f"scene.amplitude must be in [0, depth); got {s['amplitude']!r}")
    if s["wavelength"] is not None and not _number("scene.wavelength", s["wavelength"]) > 0:
        raise ConfigError(f"scene.wavelength must be > 0; got {s['wavelength']!r}")
    if s["seed"] is not None and (isinstance(s["seed"], bool) or not isinstance(s["seed"], int)):
        raise ConfigError(f"scene.seed must be an integer; got {s['seed']!r}")
    if not _number("scene.gas_gap", s["gas_gap"]) >= 0:
        raise ConfigError(f"scene.gas_gap must be >= 0 (m; 0: an open top); got {s['gas_gap']!r}")
    if s["gas_gap"] > 0:
        gas = out["gas"]
        for key, lo in (("rho", 0.0), ("pressure", 0.0), ("gamma", 1.0)):
            if not _number(f"gas.{key}", gas[key]) > lo:
                raise ConfigError(f"gas.{key} must be > {lo:g}; got {gas[key]!r}")
    m = out["material"]
    if not _number("material.gamma", m["gamma"]) > 1:
        raise ConfigError(f"material.gamma must be > 1; got {m['gamma']!r}")
    if s["kind"] == "mercury-thimble":
        if not _number("material.p_cavitation", m["p_cavitation"]) < 0:
            raise ConfigError(f"material.p_cavitation must be < 0 (a tension); got {m['p_cavitation']!r}")
        if not _number("material.p_vapour", m["p_vapour"]) >= 0:
            raise ConfigError(f"material.p_vapour must be >= 0; got {m['p_vapour']!r}")
    elif not _number("material.n", m["n"]) < 1:
        raise ConfigError(f"material.n (compaction exponent) must be < 1; got {m['n']!r}")
    for key in ("rho0", "c0"):
        if not _number(f"material.{key}", m[key]) > 0:
            raise ConfigError(f"material.{key} must be > 0; got {m[key]!r}")
    b = out["beam"]
    for key, lo in (("sigma", 0), ("gruneisen", 0)):
        if not _number(f"beam.{key}", b[key]) > lo:
            raise ConfigError(f"beam.{key} must be > 0; got {b[key]!r}")
    if not _number("beam.protons_per_pulse", b["protons_per_pulse"]) >= 0:
        raise ConfigError(f"beam.protons_per_pulse must be >= 0; got {b['protons_per_pulse']!r}")
    check_beam_source(cfg, b, DEFAULT_ENERGY_PER_PROTON)
    if not _number("gravity", out["gravity"]) >= 0:
        raise ConfigError(f"gravity (g, m/s^2, pointing down) must be >= 0; got {out['gravity']!r}")
    check_numerics_and_output(out)
    return out


def check_beam_source(raw: Mapping, b: dict, default: float) -> None:
    """The beam keys every 2D scene shares, in a resolved beam section ``b``: table and
    longitudinal_table (paths), section_z (a number or None), pulse_length (>= 0 s) and
    energy_per_proton. Left out (None), the energy comes
    from the table's absolute values, or is ``default`` without a table; written null
    without a table it is refused. Idempotent."""
    for key in ("table", "longitudinal_table"):
        if b[key] is not None and not isinstance(b[key], str):
            raise ConfigError(f"beam.{key} must be the path of a CSV file; got {b[key]!r}")
    if b["section_z"] is not None:
        _number("beam.section_z", b["section_z"])
    if not _number("beam.pulse_length", b["pulse_length"]) >= 0:
        raise ConfigError(f"beam.pulse_length must be >= 0 s (0: instantaneous); got {b['pulse_length']!r}")
    if b["energy_per_proton"] is None:
        if b["table"] is None:
            raw_beam = raw.get("beam") if isinstance(raw.get("beam"), Mapping) else {}
            if "energy_per_proton" in raw_beam:
                raise ConfigError("beam.energy_per_proton is null, which takes the energy from a table's "
                                  "absolute values, but no beam.table is given")
            b["energy_per_proton"] = default
    elif not _number("beam.energy_per_proton", b["energy_per_proton"]) >= 0:
        raise ConfigError(f"beam.energy_per_proton must be >= 0; got {b['energy_per_proton']!r}")


def beam_table(b: Mapping):
    """The :class:`~lpjax.beam.TableProfile` of a resolved beam section, or None."""
    if b["table"] is None:
        return None
    from .beam import TableProfile
    try:
        return TableProfile.from_csv(b["table"], energy_unit=b["table_energy_unit"],
                                     length_unit=b["table_length_unit"])
    except ValueError as exc:
        raise ConfigError(f"beam.table: {exc}") from None


def beam_longitudinal(b: Mapping, length: float):
    """The longitudinal profile of a resolved beam section: the
    :class:`~lpjax.beam.TableLongitudinal` of ``longitudinal_table``, or uniform over
    ``length`` (m)."""
    from .beam import TableLongitudinal, UniformLongitudinal
    if b["longitudinal_table"] is None:
        return UniformLongitudinal(length)
    try:
        return TableLongitudinal.from_csv(b["longitudinal_table"], length_unit=b["longitudinal_length_unit"])
    except ValueError as exc:
        raise ConfigError(f"beam.longitudinal_table: {exc}") from None


def check_numerics_and_output(out: Mapping) -> None:
    """The numerics and output sections every 2D scene shares (``SCHEMA``'s)."""
    _check_numerics(out["numerics"])
    c = out["numerics"]["closure"]
    if isinstance(c, bool) or not isinstance(c, int) or c < 0:
        raise ConfigError(f"numerics.closure (Jacobi sweeps) must be an integer >= 0; got {c!r}")
    from .pairs import check_kappa
    try:
        check_kappa(out["numerics"]["kappa"])
        pair_radius_rule(out["numerics"])
    except ValueError as exc:
        raise ConfigError(f"numerics.{exc}") from None
    _check_output(out["output"])


def pair_radius_rule(numerics: Mapping):
    """The pair radius rule of a scene's ``numerics`` (lpjax.pairs.pair_radius), checked:
    its ``pair_radius``, or lpjax.pairs.PAIR_RADIUS where that is null."""
    from .pairs import PAIR_RADIUS, check_pair_radius
    rule = numerics.get("pair_radius")
    return check_pair_radius(PAIR_RADIUS if rule is None else rule)


def _jet(cfg) -> bool:
    scene = cfg.get("scene") if isinstance(cfg, Mapping) else None
    return isinstance(scene, Mapping) and scene.get("kind") == "mercury-jet"


def load_case(path, overrides=(), settings: Mapping[str, Any] | None = None) -> dict:
    """Load a scene file (with ``extends``), apply overrides and settings, resolve.

    A relative ``beam.table`` (or ``beam.longitudinal_table``) is a path from the working
    directory; where no such file is there, it is the path from the scene file's folder (a
    scene and its tables kept side by side run from anywhere)."""
    cfg = load_config(path, overrides)
    for key, value in (settings or {}).items():
        set_by_dotted(cfg, key, value)
    beam = cfg.get("beam")
    for key in ("table", "longitudinal_table"):
        table = beam.get(key) if isinstance(beam, Mapping) else None
        if isinstance(table, str) and not Path(table).expanduser().exists():
            beside = Path(path).parent / table
            if beside.is_file():
                cfg["beam"][key] = str(beside)
    return resolve(cfg)


def build_problem(cfg: Mapping):
    """The :class:`~lpjax.solver_nd.ProblemND` a scene describes (sets the precision)."""
    from . import problems_nd
    from .materials import TungstenPowder
    from .precision import set_precision

    if _jet(cfg):
        from . import scene_jet
        return scene_jet.build_problem(cfg)
    cfg = resolve(cfg)
    s, m, b, prec = cfg["scene"], cfg["material"], cfg["beam"], cfg["numerics"]["precision"]
    set_precision(prec)
    if s["kind"] == "mercury-thimble":
        from .materials import Mercury
        try:
            eos = Mercury(gamma=m["gamma"], p_cavitation=m["p_cavitation"], p_vapour=m["p_vapour"],
                          rho0=m["rho0"], c0=m["c0"])
        except ValueError as exc:
            raise ConfigError(f"material: {exc}") from None
    else:
        eos = TungstenPowder(gamma=m["gamma"], rho0=m["rho0"], n=m["n"], c0=m["c0"])
    g = float(cfg["gravity"])
    table = beam_table(b)
    prob = problems_nd.powder_trough(
        s["n"], width=s["width"], depth=s["depth"], sigma=b["sigma"],
        protons_per_pulse=b["protons_per_pulse"], energy_per_proton=b["energy_per_proton"],
        gruneisen=b["gruneisen"], g=g, amplitude=s["amplitude"], wavelength=s["wavelength"],
        seed=s["seed"], eos=eos, transverse=table, longitudinal=beam_longitudinal(b, problems_nd.TROUGH_LENGTH),
        section_z=b["section_z"], pulse_length=b["pulse_length"], air_gap=s["gas_gap"],
        air=(cfg["gas"]["rho"], cfg["gas"]["pressure"], cfg["gas"]["gamma"]), precision=prec)
    if g == 0.0:
        prob.gravity = None  # the step is built without a gravity term
    prob.name = s["name"]
    return prob


def splash(state, y_top0: float, bed=None) -> dict:
    """The headline diagnostic: splash velocity (largest u_y, m/s) and lift height (the
    highest particle's rise above the initial highest particle, m), over the bed's
    particles ``bed`` (a mask; None: all, as without a gas above the bed)."""
    u = np.asarray(state.u)
    y = np.asarray(state.x[:, 1])
    if bed is not None:
        u, y = u[bed], y[bed]
    return {"splash_velocity": float(u[:, 1].max()), "lift_height": float(y.max() - y_top0)}


def _frame(path: Path, state, t: float, title: str, box, bed=None, lid=None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.asarray(state.x)
    bed = np.ones(len(x), bool) if bed is None else bed
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    if not bed.all():  # the gas above the bed, in grey
        ax.scatter(1e3 * x[~bed, 0], 1e3 * x[~bed, 1], c="0.8", s=3)
    sc = ax.scatter(1e3 * x[bed, 0], 1e3 * x[bed, 1], c=np.asarray(state.u[bed, 1]), s=6, cmap="coolwarm")
    fig.colorbar(sc, ax=ax, label="u_y (m/s)")
    (x0, x1), y1 = box
    ax.plot(1e3 * np.array([x0, x0, x1, x1]), 1e3 * np.array([y1, 0, 0, y1]), "k-", lw=1.5)
    if lid is not None:
        ax.plot(1e3 * np.array([x0, x1]), 1e3 * np.array([lid, lid]), "k-", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"{title}, t = {1e3 * t:.3f} ms", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


EXPERIMENT_BAND = {"powder-trough": (0.1, 0.5)}  # m/s, the seminar's HiRadMat powder splash


def _history_plot(path: Path, hist: list, title: str, kind: str = "powder-trough") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = 1e3 * np.array([h["t"] for h in hist])
    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3.4))
    a.plot(t, [h["splash_velocity"] for h in hist], "o-")
    a.set_xlabel("t (ms)")
    a.set_ylabel("splash velocity (m/s)")
    if kind in EXPERIMENT_BAND:
        lo, hi = EXPERIMENT_BAND[kind]
        a.axhspan(lo, hi, color="0.9", label=f"experiment {lo}-{hi} m/s")
        a.legend(fontsize=7)
    b.plot(t, [1e3 * h["lift_height"] for h in hist], "o-")
    b.set_xlabel("t (ms)")
    b.set_ylabel("lift height (mm)")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_scene(cfg: Mapping, problem, *, diagnostic, frame, history_plot, history_name: str,
              headline: dict, rows, echo: bool = True, w0: float | None = None):
    """The run and outputs every 2D scene shares (module docstring): ``config.yaml``,
    HDF5 snapshots with an XDMF series, ``frame_*.png`` (``frame(path, state, t)``), the
    history plot ``history_name`` (``history_plot(path, hist, title)``) of
    ``diagnostic(state)`` (a dict) against time, ``summary.json`` and the printed table.

    ``headline``: entries of the summary beside the last diagnostic and the run's
    figures; ``rows(h, result)``: the scene's lines of the printed table (case, time,
    conservation, wall time and run directory are added). Returns (ResultND, run_dir)."""
    from . import solver_nd
    from .scene1d import output_times

    w0 = _time.perf_counter() if w0 is None else w0
    s, nm, out = cfg["scene"], cfg["numerics"], cfg["output"]
    schedule = output_times(cfg)
    run_dir = _new_run_dir(cfg, False)
    (run_dir / "config.yaml").write_text(dump_config(cfg))
    attrs = {"case": s["name"], "kind": s["kind"]}
    hist = []

    def write(i, st, t, step):
        hist.append({"t": t, "step": step, **diagnostic(st)})
        path = lpio.write_snapshot(lpio.snapshot_path(run_dir, i), _fields(st, problem.eos), time=t,
                                   step=step, config=cfg, attrs={**attrs, "index": i})
        if out["plot"]:
            frame(run_dir / f"frame_{i:05d}.png", st, t)
        return path

    write(0, problem.state, 0.0, 0)
    pending = iter(range(1, len(schedule)))
    try:
        result = solver_nd.run(problem, s["t_end"], order=nm["order"], cfl=nm["cfl"], limiter=nm["limiter"],
                               chunk=nm["chunk"], closure=nm["closure"], kappa=nm["kappa"],
                               dissipation=nm["dissipation"], jump_ratio=nm["jump_ratio"],
                               pair_radius=pair_radius_rule(nm), reference_pressure=nm["reference_pressure"],
                               output_times=schedule[1:-1],
                               on_output=lambda st, t, step: write(next(pending), st, t, step),
                               progress=out["progress"])  # on_output at every time, t_end too
    finally:
        lpio.write_xdmf(run_dir)
    if out["plot"]:
        history_plot(run_dir / history_name, hist, f"{s['name']}: {problem.state.n} particles")
    c = result.conservation
    h = {"case": s["name"], "kind": s["kind"], "particles": int(problem.state.n), "t": float(result.t),
         **{k: v for k, v in hist[-1].items() if k not in ("t", "step")}, **headline,
         "steps": int(result.steps), "mass_rel_change": float(c["mass_rel_change"]),
         "energy_rel_drift": float(c["energy_rel_drift"]),
         "reallocations": result.diagnostics["reallocations"],
         "reallocation_causes": result.diagnostics["reallocation_causes"], "wall_time_s": float(result.wall_time),
         "history": hist, "run_dir": str(run_dir), "total_time_s": _time.perf_counter() - w0}
    (run_dir / "summary.json").write_text(json.dumps(h, indent=2) + "\n")
    if echo:
        table = [("case", f"{s['name']} ({s['kind']}, {problem.state.n} particles)"),
                 ("t", f"{result.t:.4g} s after {result.steps} steps"), *rows(h, result),
                 ("mass change", f"{h['mass_rel_change']:.3e}"),
                 ("wall time", f"{h['wall_time_s']:.2f} s (including JIT compile)"),
                 ("run directory", str(run_dir))]
        w = max(len(k) for k, _ in table)
        print("\n".join(f"{k:<{w}}  {v}" for k, v in table))
        print(json.dumps({k: v for k, v in h.items() if k != "history"}), flush=True)
    return result, run_dir


def run_case(cfg: Mapping, *, echo: bool = True):
    """Run a 2D scene and write its outputs (module docstring); returns (ResultND, run_dir)."""
    if _jet(cfg):
        from . import scene_jet
        return scene_jet.run_case(cfg, echo=echo)
    w0 = _time.perf_counter()
    cfg = resolve(cfg)
    problem = build_problem(cfg)
    s = cfg["scene"]
    bed = np.asarray(problem.meta["bed"]) if s["gas_gap"] > 0 else None
    y_top0 = float(np.asarray(problem.state.x[:, 1])[bed if bed is not None else slice(None)].max())
    lid = problem.meta["lid"]
    box = ((-0.5 * s["width"], 0.5 * s["width"]), lid or s["depth"] + s["amplitude"] + 0.5 * s["depth"])
    band = EXPERIMENT_BAND.get(s["kind"])

    def rows(h, result):
        return [("splash velocity", f"{h['splash_velocity']:.4f} m/s"
                 + (f" (experiment: {band[0]}-{band[1]} m/s)" if band else "")),
                ("lift height", f"{1e3 * h['lift_height']:.4f} mm"),
                ("energy drift", f"{h['energy_rel_drift']:.3e} (gravity's potential included; "
                                 "released tension adds energy)")]

    return run_scene(cfg, problem, diagnostic=lambda st: splash(st, y_top0, bed),
                     frame=lambda path, st, t: _frame(path, st, t, s["name"], box, bed, lid),
                     history_plot=lambda path, hist, title: _history_plot(path, hist, title, s["kind"]),
                     history_name="splash.png", headline={"peak_pressure_rise": problem.meta["peak_dP"]},
                     rows=rows, echo=echo, w0=w0)
