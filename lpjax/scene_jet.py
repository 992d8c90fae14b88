"""The mercury jet scene: a 1 cm mercury jet's cross-section hit by a proton pulse.

A scene file (``scene.kind: mercury-jet``, configs/mercury-jet.yaml)::

    scene:      kind, name, n (particles across the diameter), radius, t_end
    material:   lpjax.materials.Mercury: gamma, rho0, c0, p_cavitation, p_vapour
    beam:       sigma_x, sigma_y, x0, y0 (a Gaussian) or table (a CSV deposition in the
                section's coordinates, as lpjax.scene_nd's), protons_per_pulse,
                energy_per_proton (null: from the table), length, gruneisen, pulse_length
                (s; 0: instantaneous), longitudinal_table and section_z (as
                lpjax.scene_nd's; the uniform profile is over length)
    numerics:   order, cfl, limiter, precision, chunk, closure, kappa, dissipation,
                jump_ratio, pair_radius, reference_pressure (as lpjax.scene_nd's)
    output:     dir, name, snapshots, plot, progress

The scene declares a liquid under tension with a free surface all round and nothing
else: its step has vacuum ghosts and the cavitation model (lpjax.materials.Mercury), and
no walls and no gravity term (a free-falling frame; the jet's axial 20 m/s is normal to
the section). Unknown keys are refused.

Headline diagnostic: the disruption velocities along the two transverse axes, the
largest outward particle velocity along +-x and +-y (``v_x``, ``v_y``: the larger of the
two signs), against time; MERIT saw 10-50 m/s, and the seminar quotes ~110 and ~40 m/s
along the two axes in the muon collider regime. Outputs as the powder scene
(:mod:`lpjax.scene_nd`): HDF5 snapshots with an XDMF series, PNG frames, ``disruption.png``
and ``summary.json``.
"""
from __future__ import annotations

import time as _time
from pathlib import Path
from typing import Mapping

import numpy as np

from .config import Choice, ConfigError, Required, validate
from .scene1d import _count, _number
from .scene_nd import SCHEMA as SCHEMA_ND
from .scene_nd import TABLE_KEYS, beam_longitudinal, beam_table, check_beam_source, check_numerics_and_output

DEFAULT_ENERGY_PER_PROTON = 1.0e-10  # J in the jet per proton over the beam length, when no table gives it

KIND = "mercury-jet"

SCHEMA = {
    "scene": {
        "kind": Choice(KIND, doc="what is simulated"),
        "name": None,
        "n": 16,  # particles across the diameter
        "radius": 0.005,  # m (a 1 cm jet, as MERIT's)
        "t_end": Required(float, doc="final time (s)"),
    },
    "material": {  # lpjax.materials.Mercury
        "gamma": 8.8,
        "rho0": 13534.0,
        "c0": 1451.4,
        "p_cavitation": -1.0e5,
        "p_vapour": 0.0,
    },
    "beam": {
        "sigma_x": 0.0015,  # m
        "sigma_y": 0.0008,
        "x0": 0.0,
        "y0": 0.0,
        **TABLE_KEYS,
        "protons_per_pulse": 1.0e13,
        "energy_per_proton": None,  # J in the jet per proton over `length`; default 1e-10, or from a table
        "length": 0.3,  # m of jet the beam deposits along (uniform)
        "gruneisen": 2.7,
    },
    "numerics": SCHEMA_ND["numerics"],  # the same numerics and output as every 2D scene
    "output": SCHEMA_ND["output"],
}


def resolve(cfg: Mapping) -> dict:
    """Validate a jet scene, fill in defaults; raises ConfigError naming the key."""
    out = validate(cfg, SCHEMA)
    s = out["scene"]
    s["name"] = s["name"] or s["kind"]
    _count("scene.n (particles across the diameter)", s["n"])
    if s["n"] < 8:
        raise ConfigError(f"scene.n must be >= 8 particles across the diameter; got {s['n']}")
    for key in ("radius", "t_end"):
        if not _number(f"scene.{key}", s[key]) > 0:
            raise ConfigError(f"scene.{key} must be > 0; got {s[key]!r}")
    m = out["material"]
    for key in ("rho0", "c0"):
        if not _number(f"material.{key}", m[key]) > 0:
            raise ConfigError(f"material.{key} must be > 0; got {m[key]!r}")
    if not _number("material.gamma", m["gamma"]) > 1:
        raise ConfigError(f"material.gamma must be > 1; got {m['gamma']!r}")
    if not _number("material.p_cavitation", m["p_cavitation"]) < 0:
        raise ConfigError(f"material.p_cavitation must be < 0 (a tension); got {m['p_cavitation']!r}")
    if not _number("material.p_vapour", m["p_vapour"]) >= 0:
        raise ConfigError(f"material.p_vapour must be >= 0; got {m['p_vapour']!r}")
    b = out["beam"]
    for key in ("sigma_x", "sigma_y", "length", "gruneisen"):
        if not _number(f"beam.{key}", b[key]) > 0:
            raise ConfigError(f"beam.{key} must be > 0; got {b[key]!r}")
    if not _number("beam.protons_per_pulse", b["protons_per_pulse"]) >= 0:
        raise ConfigError(f"beam.protons_per_pulse must be >= 0; got {b['protons_per_pulse']!r}")
    check_beam_source(cfg, b, DEFAULT_ENERGY_PER_PROTON)
    for key in ("x0", "y0"):
        _number(f"beam.{key}", b[key])
    check_numerics_and_output(out)
    return out


def build_problem(cfg: Mapping):
    """The :class:`~lpjax.solver_nd.ProblemND` of a jet scene (sets the precision)."""
    from . import problems_nd
    from .materials import Mercury
    from .precision import set_precision

    cfg = resolve(cfg)
    s, m, b, prec = cfg["scene"], cfg["material"], cfg["beam"], cfg["numerics"]["precision"]
    set_precision(prec)
    try:
        eos = Mercury(gamma=m["gamma"], p_cavitation=m["p_cavitation"], p_vapour=m["p_vapour"],
                      rho0=m["rho0"], c0=m["c0"])
    except ValueError as exc:
        raise ConfigError(f"material: {exc}") from None
    prob = problems_nd.mercury_jet(
        s["n"], radius=s["radius"], sigma_x=b["sigma_x"], sigma_y=b["sigma_y"], x0=b["x0"], y0=b["y0"],
        protons_per_pulse=b["protons_per_pulse"], energy_per_proton=b["energy_per_proton"],
        length=b["length"], gruneisen=b["gruneisen"], eos=eos, transverse=beam_table(b),
        longitudinal=beam_longitudinal(b, b["length"]), section_z=b["section_z"],
        pulse_length=b["pulse_length"], precision=prec)
    prob.name = s["name"]
    return prob


def disruption(state) -> dict:
    """Disruption velocities (m/s): the largest outward velocity along x and along y, each
    the larger of the two directions (``v_x``, ``v_y``), and the four one-sided values."""
    u = np.asarray(state.u)
    d = {"v_x+": float(u[:, 0].max()), "v_x-": float(-u[:, 0].min()),
         "v_y+": float(u[:, 1].max()), "v_y-": float(-u[:, 1].min())}
    return {"v_x": max(d["v_x+"], d["v_x-"]), "v_y": max(d["v_y+"], d["v_y-"]), **d}


def _frame(path: Path, state, t: float, title: str, radius: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, u = np.asarray(state.x), np.asarray(state.u)
    fig, ax = plt.subplots(figsize=(4.8, 4.2))
    sc = ax.scatter(1e3 * x[:, 0], 1e3 * x[:, 1], c=np.hypot(u[:, 0], u[:, 1]), s=8, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="|u| (m/s)")
    th = np.linspace(0, 2 * np.pi, 200)
    ax.plot(1e3 * radius * np.cos(th), 1e3 * radius * np.sin(th), "k--", lw=0.8, label="jet at t = 0")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"{title}, t = {1e6 * t:.2f} us", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _history_plot(path: Path, hist: list, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = 1e6 * np.array([h["t"] for h in hist])
    fig, ax = plt.subplots(figsize=(5.2, 3.6))
    ax.plot(t, [h["v_x"] for h in hist], "o-", label="v_x")
    ax.plot(t, [h["v_y"] for h in hist], "s-", label="v_y")
    ax.set_xlabel("t (us)")
    ax.set_ylabel("disruption velocity (m/s)")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_case(cfg: Mapping, *, echo: bool = True):
    """Run a jet scene and write its outputs (module docstring); returns (ResultND, run_dir)."""
    from .scene_nd import run_scene

    w0 = _time.perf_counter()
    cfg = resolve(cfg)
    problem = build_problem(cfg)
    s = cfg["scene"]
    headline = {"protons_per_pulse": cfg["beam"]["protons_per_pulse"],
                "peak_pressure_rise": problem.meta["peak_dP"],
                "peak_deposition_J_per_g": problem.meta["peak_deposition_J_per_g"]}

    def rows(h, result):
        return [("disruption velocity", f"v_x {h['v_x']:.2f} m/s, v_y {h['v_y']:.2f} m/s "
                                        "(MERIT: 10-50 m/s)"),
                ("peak deposition", f"{h['peak_deposition_J_per_g']:.3g} J/g, "
                                    f"dP {1e-9 * h['peak_pressure_rise']:.3g} GPa"),
                ("energy drift", f"{h['energy_rel_drift']:.3e} (released tension adds energy, "
                                 "lpjax.materials)")]

    return run_scene(cfg, problem, diagnostic=disruption,
                     frame=lambda path, st, t: _frame(path, st, t, s["name"], s["radius"]),
                     history_plot=_history_plot, history_name="disruption.png", headline=headline,
                     rows=rows, echo=echo, w0=w0)
