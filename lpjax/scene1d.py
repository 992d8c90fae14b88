"""1D cases from YAML: the case schema, the problem it builds and a run that writes its outputs.

A case file has three sections (see ``configs/`` for examples)::

    scene:      what is simulated (kind, states, domain, boundaries, gamma, n, t_end)
    numerics:   how (method lp|sph, scheme, order, cfl, limiter, precision, chunk; sph options)
    output:     where to (dir, name, snapshots, plot, progress)

``scene.kind`` decides which scene keys are used; a key is required only by the kinds
that use it, and setting one a kind does not use is an error (so a typo in ``kind`` is
not silently run as something else):

=================  ==================================================================
kind               scene keys used
=================  ==================================================================
``riemann``        ``left``, ``right`` = [rho, u, P] (required); ``x0`` (default: the
                   middle of ``domain``); ``layout``; ``boundary`` (default walls; any
                   kind of :mod:`lpjax.boundary`)
``vacuum-column``  ``left`` = [rho, u, P] of the gas in ``domain`` (default [0, 0.5]);
                   a wall at the left end, vacuum to the right (``boundary`` is fixed)
``smooth-wave``    ``amplitude`` (default 1e-3) of a right-moving simple wave in the
                   periodic box ``domain`` (``boundary`` is fixed)
=================  ==================================================================

Every kind uses ``domain``, ``gamma`` (default 1.4), ``n`` (default 400) and ``t_end``
(required); ``layout`` has a default and is ignored by the kinds that do not use it.

:func:`run_case` makes a run directory ``output.dir/output.name`` (default name: the
case name and the time), saves the resolved config there (``config.yaml``), writes an
HDF5 snapshot at t = 0 and at ``output.snapshots`` equally spaced times (the solver lands
on each), an XDMF series for ParaView, a PNG of the final profiles with the exact
solution where one is known, and ``summary.json``; it prints the headline numbers as a
table and, as the last line, one JSON object.
"""
from __future__ import annotations

import datetime as _dt
import json
import math
import time as _time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import io as lpio
from .boundary import KINDS as BOUNDARY_KINDS
from .config import Choice, ConfigError, Required, dump_config, load_config, set_by_dotted, validate
from .problems import LAYOUTS, MIN_PARTICLES, Problem
from .riemann_exact import ExactRiemannSolver, Side
from .verify import l1_density_error

__all__ = [
    "SCHEMA", "KINDS", "CONFIG_DIR", "resolve", "load_case", "build_problem", "output_times",
    "exact_solution", "headline", "format_table", "run_case", "list_configs", "find_config",
]

KINDS = ("riemann", "vacuum-column", "smooth-wave")

#: Scene keys with no schema default that only some kinds use: {key: kinds using it}.
KIND_KEYS = {
    "left": ("riemann", "vacuum-column"),
    "right": ("riemann",),
    "x0": ("riemann",),
    "amplitude": ("smooth-wave",),
}
DEFAULT_DOMAIN = {"riemann": [0.0, 1.0], "vacuum-column": [0.0, 0.5], "smooth-wave": [0.0, 1.0]}
#: Boundaries a kind fixes (None: free, default walls).
FIXED_BOUNDARY = {"vacuum-column": ["wall", "vacuum"], "smooth-wave": ["periodic", "periodic"]}
DEFAULT_AMPLITUDE = 1e-3

SCHEMA = {
    "scene": {
        "kind": Choice(*KINDS, doc="what is simulated"),
        "name": None,  # case name (run directory, plot title, JSON "case"); default: kind
        "left": None,
        "right": None,
        "x0": None,
        "domain": None,
        "boundary": None,
        "gamma": 1.4,
        "n": 400,
        "layout": Choice(*LAYOUTS),
        "amplitude": None,
        "t_end": Required(float, doc="final time"),
    },
    "numerics": {
        "method": Choice("lp", "sph"),
        "scheme": Choice("conservative", "pressure"),
        "order": Choice(2, 1),
        "cfl": 0.5,
        "limiter": Choice("extremum", "vanleer", "none"),
        "precision": Choice("float64", "float32"),
        "chunk": 256,
        "sph": {  # used only with method: sph (lpjax.sph.run's options)
            "kernel": Choice("m4", "quintic", "wendland_c2", "wendland_c4"),
            "momentum": Choice("symmetric", "pair_sum", "difference"),
            "eta": None,
            "alpha": 1.0,
            "beta": 2.0,
            "switch": Choice("none", "balsara"),
            "integrator": "heun",
        },
    },
    "output": {
        "dir": "runs",
        "name": None,
        "snapshots": 10,
        "plot": True,
        "progress": True,
    },
}

#: The case files shipped with lpjax (``configs/`` beside the package source).
CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"


# ----------------------------------------------------------------------------- checks
def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(key: str, v, what: str = "a number") -> float:
    if not _is_number(v) or not math.isfinite(v):
        raise ConfigError(f"{key} must be {what}; got {v!r}")
    return float(v)


def _state(key: str, v) -> list[float]:
    """[rho, u, P] of a gas: three finite numbers, rho > 0, P > 0."""
    if not isinstance(v, (list, tuple)) or len(v) != 3 or not all(_is_number(q) for q in v):
        raise ConfigError(f"{key} must be a list [rho, u, P] of three numbers; got {v!r}")
    rho, u, P = (float(q) for q in v)
    for name, q in (("density", rho), ("velocity", u), ("pressure", P)):
        if not math.isfinite(q):
            raise ConfigError(f"{key}: {name} must be finite; got {q!r}")
    if not rho > 0:
        raise ConfigError(f"{key}: density must be > 0; got {rho!r}")
    if not P > 0:
        raise ConfigError(f"{key}: pressure must be > 0; got {P!r}")
    return [rho, u, P]


def _check_scene(s: dict) -> None:
    kind = s["kind"]
    for key, kinds in KIND_KEYS.items():
        if s[key] is not None and kind not in kinds:
            raise ConfigError(
                f"scene.{key} is not used by scene.kind {kind!r} (only by "
                f"{', '.join(map(repr, kinds))}); remove it or set it to null")
    if s["name"] is not None and (not isinstance(s["name"], str) or not s["name"]):
        raise ConfigError(f"scene.name must be a non-empty string; got {s['name']!r}")
    if s["name"] is None:
        s["name"] = kind

    g = _number("scene.gamma", s["gamma"])
    if not g > 1.0:
        raise ConfigError(f"scene.gamma (ratio of specific heats) must be > 1; got {g!r}")
    n = s["n"]
    if isinstance(n, bool) or not isinstance(n, int) or n < MIN_PARTICLES:
        raise ConfigError(
            f"scene.n (particle count) must be an integer >= {MIN_PARTICLES}; got {n!r}")
    t_end = _number("scene.t_end", s["t_end"])
    if not t_end > 0:
        raise ConfigError(f"scene.t_end (final time) must be > 0; got {t_end!r}")

    dom = DEFAULT_DOMAIN[kind] if s["domain"] is None else s["domain"]
    if (not isinstance(dom, (list, tuple)) or len(dom) != 2
            or not all(_is_number(q) and math.isfinite(q) for q in dom)):
        raise ConfigError(f"scene.domain must be a list [a, b] of two finite numbers; got {dom!r}")
    a, b = float(dom[0]), float(dom[1])
    if not a < b:
        raise ConfigError(f"scene.domain [a, b] needs a < b; got {[a, b]!r}")
    s["domain"] = [a, b]

    bnd = s["boundary"]
    fixed = FIXED_BOUNDARY.get(kind)
    if bnd is None:
        bnd = list(fixed) if fixed else ["wall", "wall"]
    if (not isinstance(bnd, (list, tuple)) or len(bnd) != 2
            or not all(isinstance(k, str) for k in bnd)):
        raise ConfigError(
            f"scene.boundary must be a list [left, right] of boundary kinds; got {bnd!r}")
    for side, k in zip(("left", "right"), bnd):
        if k not in BOUNDARY_KINDS:
            raise ConfigError(f"scene.boundary: unknown {side} boundary {k!r}; "
                              f"valid: {', '.join(BOUNDARY_KINDS)}")
    if (bnd[0] == "periodic") != (bnd[1] == "periodic"):
        raise ConfigError(f"scene.boundary: periodic must be periodic at both ends; got {bnd!r}")
    if fixed and list(bnd) != fixed:
        raise ConfigError(f"scene.boundary of scene.kind {kind!r} is {fixed!r}; got {list(bnd)!r}")
    s["boundary"] = list(bnd)

    if kind == "riemann":
        for side in ("left", "right"):
            if s[side] is None:
                raise ConfigError(f"missing required config key 'scene.{side}' "
                                  f"([rho, u, P], needed by scene.kind 'riemann')")
            s[side] = _state(f"scene.{side}", s[side])
        x0 = 0.5 * (a + b) if s["x0"] is None else _number("scene.x0", s["x0"])
        if not a < x0 < b:
            raise ConfigError(f"scene.x0 = {x0!r} must lie inside scene.domain {[a, b]!r}")
        s["x0"] = x0
    elif kind == "vacuum-column":
        if s["left"] is None:
            raise ConfigError("missing required config key 'scene.left' ([rho, u, P] of the "
                              "gas column, needed by scene.kind 'vacuum-column')")
        s["left"] = _state("scene.left", s["left"])
    else:  # smooth-wave
        amp = DEFAULT_AMPLITUDE if s["amplitude"] is None else s["amplitude"]
        amp = _number("scene.amplitude", amp)
        if not 0 < amp < 0.5:
            raise ConfigError(f"scene.amplitude must lie in (0, 0.5); got {amp!r}")
        s["amplitude"] = amp


def _count(what: str, v) -> None:
    """Raise unless v is an integer >= 1 (bools refused), naming the key."""
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ConfigError(f"{what} must be an integer >= 1; got {v!r}")


def _check_numerics(nm: dict) -> None:
    cfl = _number("numerics.cfl", nm["cfl"])
    if not 0 < cfl <= 1:
        raise ConfigError(f"numerics.cfl (CFL number) must lie in (0, 1]; got {cfl!r}")
    _count("numerics.chunk (steps per compiled scan)", nm["chunk"])


def _check_output(out: dict) -> None:
    if not isinstance(out["dir"], str) or not out["dir"]:
        raise ConfigError(f"output.dir must be a non-empty path; got {out['dir']!r}")
    name = out["name"]
    if name is not None and (not isinstance(name, str) or not name or "/" in name
                             or "\\" in name or name in (".", "..")):
        raise ConfigError(f"output.name must be a plain directory name (no '/'); got {name!r}")
    _count("output.snapshots (number of output times)", out["snapshots"])


def resolve(cfg: Mapping) -> dict:
    """Validate a case (schema, then physics) and return it with every default filled in.

    Idempotent: a resolved case resolves to itself. Raises :class:`ConfigError` (a
    ``ValueError``) naming the offending key.
    """
    out = validate(cfg, SCHEMA)
    _check_scene(out["scene"])
    _check_numerics(out["numerics"])
    _check_output(out["output"])
    return out


def load_case(path, overrides=(), settings: Mapping[str, Any] | None = None) -> dict:
    """Load a case file (with ``extends``), apply ``key=value`` overrides, then ``settings``
    (``{"dotted.key": value}``, values not parsed, e.g. from command-line flags), resolve."""
    cfg = load_config(path, overrides)
    for key, value in (settings or {}).items():
        set_by_dotted(cfg, key, value)
    return resolve(cfg)


def list_configs(config_dir: Path | None = None) -> list[Path]:
    """The case files in ``configs/`` (sorted)."""
    d = CONFIG_DIR if config_dir is None else Path(config_dir)
    return sorted(d.glob("*.yaml")) if d.is_dir() else []


def find_config(name: str) -> Path:
    """``name`` as a path if it exists, else ``configs/<name>`` or ``configs/<name>.yaml``."""
    p = Path(name).expanduser()
    if p.is_file():
        return p
    for cand in (CONFIG_DIR / name, CONFIG_DIR / f"{name}.yaml"):
        if "/" not in name and cand.is_file():
            return cand
    raise FileNotFoundError(f"config file not found: {name} (and no {name!r} in {CONFIG_DIR}; "
                            "see 'lpjax list')")


# ----------------------------------------------------------------------------- problem
def build_problem(cfg: Mapping) -> Problem:
    """The :class:`~lpjax.problems.Problem` a case describes (sets the JAX precision)."""
    from . import problems
    from .precision import set_precision

    cfg = resolve(cfg)
    s, prec = cfg["scene"], cfg["numerics"]["precision"]
    set_precision(prec)
    a, b = s["domain"]
    kind = s["kind"]
    if kind == "riemann":
        return problems.riemann_problem(
            tuple(s["left"]), tuple(s["right"]), gamma=s["gamma"], n=s["n"], x0=s["x0"],
            domain=(a, b), boundary=tuple(s["boundary"]), layout=s["layout"], precision=prec,
            name=s["name"])
    if kind == "vacuum-column":
        rho, u, P = s["left"]
        return problems.vacuum_column(rho, u, P, gamma=s["gamma"], n=s["n"], length=b - a,
                                      x_wall=a, precision=prec, name=s["name"])
    p = problems.simple_wave(s["n"], amplitude=s["amplitude"], gamma=s["gamma"],
                             length=b - a, precision=prec, name=s["name"])
    if a != 0.0:  # simple_wave lives in [0, L): shift it to the domain asked for
        p.state = type(p.state)(p.state.x + a, p.state.V, p.state.u, p.state.P, p.state.m)
        p.boundary = p.boundary._replace(x_left=a, x_right=b)
    p.meta["x_offset"] = a
    return p


def output_times(cfg: Mapping) -> list[float]:
    """The snapshot times t_end * i / snapshots, i = 0 .. snapshots (t = 0 included)."""
    t_end, k = float(cfg["scene"]["t_end"]), int(cfg["output"]["snapshots"])
    return [t_end * i / k for i in range(k)] + [t_end]


# ----------------------------------------------------------------------------- exact
def _end_front(ghost, gas, gamma, toward: str) -> float:
    """Speed of the fastest wave a boundary sends into the gas (+inf/-inf if none).

    ``toward="right"``: a left end, ghost state on the left of the gas; the front is the
    largest wave speed. ``"left"``: a right end, the smallest.
    """
    if tuple(ghost) == tuple(gas):  # a wall at rest, an outflow end: nothing comes in
        return -math.inf if toward == "right" else math.inf
    g, h = Side(*gas, gamma), Side(*ghost, gamma)
    sol = ExactRiemannSolver(h, g) if toward == "right" else ExactRiemannSolver(g, h)
    speeds = sol.wave_speeds().values()
    return max(speeds) if toward == "right" else min(speeds)


def exact_solution(cfg: Mapping, problem: Problem, t: float):
    """The exact solution of a case at time t, where one is known.

    Returns ``(fn, (lo, hi), note)``: ``fn(x) -> (rho, u, P)`` and the interval of x on
    which it holds, or ``(None, None, reason)``.

    Riemann cases (and the vacuum column, a Riemann problem gas | vacuum at the column's
    end) use :class:`~lpjax.riemann_exact.ExactRiemannSolver`. It holds between the
    waves each boundary sends into the gas (a wall where the gas moves, a vacuum end, a
    periodic seam: each is the Riemann problem of the gas and its ghost state), provided
    those have not yet met the waves of the initial discontinuity. Smooth waves use
    :func:`~lpjax.problems.simple_wave_exact` until the wave breaks.
    """
    from .problems import simple_wave_exact

    s = resolve(cfg)["scene"]
    a, b = s["domain"]
    g = s["gamma"]
    if s["kind"] == "smooth-wave":
        tb = problem.meta["t_break"]
        if t >= tb:
            return None, None, f"the wave breaks at t = {tb:.4g}"
        off = problem.meta.get("x_offset", 0.0)
        return (lambda x: simple_wave_exact(problem, np.asarray(x) - off, t)), \
            (-math.inf, math.inf), "simple wave (characteristics)"

    L = tuple(s["left"])
    if s["kind"] == "vacuum-column":
        R, x0, ends = (0.0, 0.0, 0.0), b, (s["boundary"][0], None)
    else:
        R, x0, ends = tuple(s["right"]), s["x0"], tuple(s["boundary"])
    solver = ExactRiemannSolver(Side(*L, g), Side(*R, g))
    speeds = list(solver.wave_speeds().values())
    lo, hi = -math.inf, math.inf
    ghosts = {"wall": lambda q: (q[0], -q[1], q[2]), "vacuum": lambda q: (0.0, 0.0, 0.0),
              "outflow": lambda q: q}
    if ends[0] is not None:
        ghost = R if ends[0] == "periodic" else ghosts[ends[0]](L)  # KeyError: a new kind
        lo = a + _end_front(ghost, L, g, "right") * t
        if lo >= x0 + min(speeds) * t:
            return None, None, f"waves from the {ends[0]} boundary at x = {a:g} have met the fan"
    if ends[1] is not None:
        ghost = L if ends[1] == "periodic" else ghosts[ends[1]](R)
        hi = b + _end_front(ghost, R, g, "left") * t
        if hi <= x0 + max(speeds) * t:
            return None, None, f"waves from the {ends[1]} boundary at x = {b:g} have met the fan"
    return (lambda x: solver.solution(np.asarray(x, float), t, x0)), (lo, hi), \
        "exact Riemann solution"


# ----------------------------------------------------------------------------- outputs
def _fields(state, eos) -> dict:
    """Snapshot fields: the state (x, V, u, P, m), density and specific internal energy."""
    e = np.asarray(eos.internal_energy(state.P, state.V))
    V = np.asarray(state.V)
    return {"x": np.asarray(state.x), "rho": 1.0 / V, "V": V, "u": np.asarray(state.u),
            "P": np.asarray(state.P), "m": np.asarray(state.m), "e": e}


def _new_run_dir(cfg: dict, restart: bool) -> Path:
    out = cfg["output"]
    base = Path(out["dir"]).expanduser()
    if out["name"] is not None:
        d = base / out["name"]
        if d.exists() and (not d.is_dir() or any(d.glob("snap_*.h5"))):
            raise ValueError(f"run directory {d} already holds snapshots; choose another "
                             "output.name or remove it")
    else:
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        stem = f"{cfg['scene']['name']}{'-restart' if restart else ''}-{stamp}"
        d, i = base / stem, 1
        while d.exists():
            i += 1
            d = base / f"{stem}-{i}"
    d.mkdir(parents=True, exist_ok=True)
    return d


def _restart_state(path, problem: Problem):
    from .state import Particles

    try:
        snap = lpio.read_snapshot(path)
    except OSError as exc:
        if isinstance(exc, FileNotFoundError):
            raise
        raise ValueError(str(exc)) from exc
    missing = [k for k in ("x", "V", "u", "P", "m") if k not in snap.fields]
    if missing:
        raise ValueError(f"restart snapshot {path} lacks field(s) {', '.join(missing)}")
    n = problem.state.n
    shapes = {k: snap.fields[k].shape for k in ("x", "V", "u", "P", "m")}
    if any(sh != (n,) for sh in shapes.values()):
        raise ValueError(f"restart snapshot {path} has fields of shape {shapes}, the case has "
                         f"n = {n} particles (scene.n)")
    dtype = problem.state.x.dtype
    import jax.numpy as jnp

    state = Particles(*(jnp.asarray(snap.fields[k], dtype) for k in ("x", "V", "u", "P", "m")))
    return state, snap


def headline(cfg: Mapping, problem: Problem, result, exact=None) -> dict:
    """The numbers a run is judged by: L1 density error (where an exact solution holds),
    conservation changes, steps and timing.

    ``l1_rho`` is sum_i |rho_i - rho_exact(x_i)| m_i / rho_i over the particles inside
    the interval where the exact solution holds (``l1_mass_fraction`` says how much of
    the mass that is: 1 unless boundary waves have entered the domain); null when no
    exact solution is known at that time.
    """
    cfg = resolve(cfg)
    s = cfg["scene"]
    if exact is None:
        exact = exact_solution(cfg, problem, result.t)
    fn, interval, note = exact
    l1 = frac = None
    if fn is not None:
        lo, hi = interval
        x, rho, m = result.x, result.rho, result.m
        inside = (x > lo) & (x < hi)
        rho_e = np.asarray(fn(x[inside])[0])
        l1 = l1_density_error(rho[inside], rho_e, m[inside])
        frac = float(np.sum(m[inside]) / np.sum(m))
    c = result.conservation
    return {
        "case": s["name"], "n": int(problem.state.n), "t": float(result.t), "l1_rho": l1,
        "mass_rel_change": float(c["mass_rel_change"]),
        "energy_rel_change": float(c["energy_rel_change"]),
        "steps": int(result.steps), "wall_time_s": float(result.wall_time),
        "kind": s["kind"], "method": cfg["numerics"]["method"],
        "momentum_rel_change": float(c["momentum_rel_change"]),
        "momentum_rel_drift": float(c["momentum_rel_drift"]),
        "energy_rel_drift": float(c["energy_rel_drift"]),
        "l1_mass_fraction": frac, "exact": note, "boundary": list(s["boundary"]),
    }


def format_table(h: Mapping) -> str:
    """The headline numbers as a short aligned table."""
    def f(v, spec):
        return "n/a" if v is None else format(v, spec)

    def drift(key):
        v = h.get(key)
        if v is None or v != v:  # absent, or NaN (the pressure form has no end fluxes)
            return ""
        return f"; drift less the ends' input {v:.1e}"

    rows = [
        ("case", f"{h['case']} ({h['kind']}, n = {h['n']})"),
        ("t", f"{h['t']:.6g} after {h['steps']} steps"),
        ("L1 density error", f(h["l1_rho"], ".4e")
         + ("" if h["l1_rho"] is None or h["l1_mass_fraction"] == 1.0
            else f"  (over {100 * h['l1_mass_fraction']:.1f}% of the mass)")),
        ("exact solution", h["exact"]),
        ("mass change", f(h["mass_rel_change"], ".3e")),
        ("momentum change", f(h["momentum_rel_change"], ".3e") + drift("momentum_rel_drift")),
        ("energy change", f(h["energy_rel_change"], ".3e") + drift("energy_rel_drift")),
        ("wall time", f"{h['wall_time_s']:.2f} s (including JIT compile)"),
    ]
    if "run_dir" in h:
        rows.append(("run directory", str(h["run_dir"])))
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{w}}  {v}" for k, v in rows)


def _plot(cfg, problem, result, exact, path: Path) -> None:
    from .plotting import plot_profiles

    fields = {"rho": result.rho, "u": result.u, "P": result.P}
    fn, interval, _ = exact
    ex = None
    if fn is not None:
        x = result.x
        xe = np.linspace(x.min(), x.max(), 2000)
        rho, u, P = (np.asarray(q, float).copy() for q in fn(xe))
        outside = (xe <= interval[0]) | (xe >= interval[1])
        for q in (rho, u, P):
            q[outside] = np.nan
        ex = {"x": xe, "rho": rho, "u": u, "P": P}
    s = cfg["scene"]
    plot_profiles(result.x, fields, ex, path,
                  f"{s['name']} ({s['kind']}), n = {problem.state.n}, t = {result.t:.4g}")


def _run_sph(problem, t_end, nm, output_times, on_output):
    """The SPH baseline (lpjax.sph.run) on the case's problem, with numerics.cfl and the
    options of numerics.sph."""
    from . import sph

    o = dict(nm["sph"])
    o["switch"] = None if o["switch"] == "none" else o["switch"]
    return sph.run(problem, t_end, cfl=nm["cfl"], output_times=output_times, on_output=on_output, **o)


def run_case(cfg: Mapping, restart=None, *, echo: bool = True):
    """Run a case and write its outputs; returns ``(Result, run_dir)``.

    Args:
        cfg: a case (raw or resolved; it is resolved here).
        restart: optional snapshot path; the run continues from its state (x, V, u, P,
            m), time and step, to ``scene.t_end``, in a new run directory. Its snapshots
            keep the numbering of the schedule of ``cfg`` (the restart state is written
            again as the first one), so a restart from ``snap_00005.h5`` of a run with
            the same schedule writes ``snap_00005.h5``, ``snap_00006.h5``, ...
        echo: print the headline table and, last, its JSON line to stdout.

    Raises:
        ConfigError / ValueError for a bad case or restart file,
        :class:`~lpjax.errors.NonFiniteStateError` /
        :class:`~lpjax.errors.NonPhysicalStateError` if the run breaks down (the
        snapshots written until then are kept, with their XDMF file).
    """
    from .solver import run

    w0 = _time.perf_counter()
    cfg = resolve(cfg)
    if restart is not None and cfg["numerics"]["method"] == "sph":
        raise ConfigError("restart is for LP runs; numerics.method sph starts from the scene's state")
    problem = build_problem(cfg)
    t_end = cfg["scene"]["t_end"]
    schedule = output_times(cfg)
    eps = float(np.finfo(np.dtype(problem.state.x.dtype)).eps)
    tol = max(1e-9, 64 * eps) * max(t_end, 1.0)  # run() lands on output times to ~8 eps
    if restart is None:
        state, t0, step0, first = problem.state, 0.0, 0, 0
    else:
        state, snap = _restart_state(restart, problem)
        t0, step0 = snap.time, snap.step
        if not t0 < t_end - tol:
            raise ValueError(f"restart snapshot {restart} is at t = {t0:.6g}, not before "
                             f"scene.t_end = {t_end:.6g}")
        first = max(i for i, ti in enumerate(schedule) if ti <= t0 + tol)
    run_dir = _new_run_dir(cfg, restart is not None)
    (run_dir / "config.yaml").write_text(dump_config(cfg))
    scene = cfg["scene"]
    attrs = {"case": scene["name"], "kind": scene["kind"]}
    if restart is not None:
        attrs["restart_from"] = str(Path(restart).resolve())

    def write(i, st, t, step):
        return lpio.write_snapshot(lpio.snapshot_path(run_dir, i), _fields(st, problem.eos),
                                   time=t, step=step, config=cfg, attrs={**attrs, "index": i})

    write(first, state, t0, step0)
    later = list(range(first + 1, len(schedule)))
    pending = iter(later)

    def on_output(st, t, step):
        i = next(pending)
        if abs(t - schedule[i]) > tol:  # run() calls back once per output time, in order
            raise RuntimeError(f"output at t = {t!r}, expected {schedule[i]!r}")
        return write(i, st, t, step)

    nm = cfg["numerics"]
    try:
        if nm["method"] == "sph":
            result = _run_sph(problem, t_end, nm, [schedule[i] for i in later], on_output)
        else:
            result = run(problem, t_end, order=nm["order"], scheme=nm["scheme"], cfl=nm["cfl"],
                         limiter=nm["limiter"], chunk=nm["chunk"],
                         output_times=[schedule[i] for i in later], on_output=on_output,
                         progress=cfg["output"]["progress"], state=state, t_start=t0,
                         step_start=step0)
    finally:
        lpio.write_xdmf(run_dir)  # also for what was written before a breakdown
    exact = exact_solution(cfg, problem, result.t)
    if cfg["output"]["plot"]:
        _plot(cfg, problem, result, exact, run_dir / "profiles.png")
    h = headline(cfg, problem, result, exact)
    h["run_dir"] = str(run_dir)
    h["total_time_s"] = _time.perf_counter() - w0
    if restart is not None:
        h["restart_from"] = attrs["restart_from"]
    (run_dir / "summary.json").write_text(json.dumps(h, indent=2) + "\n")
    if echo:
        print(format_table(h))
        print(json.dumps(h), flush=True)
    return result, run_dir
