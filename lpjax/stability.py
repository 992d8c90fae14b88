"""Stability at the extremes (issue 6): each run stays within its stated error or stops
with a diagnostic that names the step, time and particle; none returns NaN.

A case is a problem, an end time, an error measure against an exact answer and a stated
bar; it runs with one or more methods (LP order 1, LP order 2 with the default limiter,
standard SPH: M4 kernel, the symmetric momentum form, Monaghan's viscosity alpha = 1,
beta = 2). A row's outcome is one of

- ``ok``: the run finished, every field finite, error <= bar;
- ``inaccurate``: it finished, finite, but error > bar (reported, never hidden);
- ``stopped``: the run stopped itself with :class:`lpjax.errors.LPError` (non-finite or
  non-physical state at a named step, time and particle);
- ``refused``: the input was refused before the run (``ValueError`` with the reason);
- ``nan``: it returned non-finite values. This is a defect; the tests fail on it.
- ``error``: any other exception (a ``ValueError`` raised below lpjax's own checks
  included). Also a defect.

``lpjax stability [--quick] --output-dir DIR`` runs every case and writes
``stability.json`` and ``stability.md`` (the table of docs/stability.md).
"""
from __future__ import annotations

import json
import os
import time as _time
import traceback
from dataclasses import dataclass, field
from typing import Callable

import jax.numpy as jnp
import numpy as np

from . import precision as _precision
from .boundary import Boundary
from .eos import PolytropicGas
from .errors import LPError
from .materials import Mercury
from .problems import Problem, riemann_problem, two_material_riemann, vacuum_column
from .problems_nd import MERCURY_AIR  # mercury at 1e9 Pa | air at 1e5 Pa
from .riemann_exact import ExactRiemannSolver, Side
from .state import Particles
from .verify import l1_density_error

OUTCOMES = ("ok", "inaccurate", "stopped", "refused", "nan", "error")
METHODS = {"lp1": "LP order 1", "lp2": "LP order 2", "sph": "SPH m4/symmetric"}


@dataclass(frozen=True)
class Extreme:
    """One extreme case.

    ``build(n, precision, method)`` makes the problem; ``error(result, problem)`` the
    error against the exact answer (``measure`` says which); ``bar`` the stated error (None:
    the outcome and conservation are the test). The 1D shock and vacuum cases' bars are
    twice LP order 1's error at the quick resolution, rounded up (docs/stability.md): LP
    order 2 must stay within them at both resolutions, at any precision;
    ``expect`` the outcome of the LP rows: "ok", "refused" or "stopped" (the tests require
    it), or "inaccurate" (a known defect, stated in ``why``).
    """

    name: str
    title: str
    build: Callable
    t_end: float
    error: Callable
    measure: str
    bar: float | None
    methods: tuple = ("lp1", "lp2", "sph")
    n: int = 200
    n_quick: int | None = None
    cfl: float | None = None
    precision: str = "float64"
    dim: int = 1
    expect: str = "ok"
    why: str = ""
    options: dict = field(default_factory=dict)


# ----------------------------------------------------------------------------- errors
def _rel_l1_density(exact: ExactRiemannSolver, x0: float, window=(-np.inf, np.inf)):
    """sum |rho - rho_exact| w / sum rho_exact w over particles with x in ``window``
    (w = m / rho, the particle's width): the relative L1 density error."""
    def err(res, prob):
        x, rho, m = (np.asarray(a, float) for a in (res.state.x, res.state.rho, res.state.m))
        sel = (x >= window[0]) & (x <= window[1])
        rho_e = exact.solution(x[sel], res.t, x0)[0]
        return l1_density_error(rho[sel], rho_e, m[sel]) / float(np.sum(rho_e * m[sel] / rho[sel]))
    return err


def _rel_density_per_material(exact: ExactRiemannSolver, x0: float):
    """The larger of the two materials' relative L1 density errors, each
    sum |rho - rho_exact| w / sum rho_exact w over its own particles: fair to both sides
    of a 1e4 density ratio (one L1 norm of rho would see only the heavy side)."""
    def err(res, prob):
        x, rho, m = (np.asarray(a, float) for a in (res.state.x, res.state.rho, res.state.m))
        rho_e = exact.solution(x, res.t, x0)[0]
        nl = prob.meta["n_left"]
        return max(l1_density_error(rho[s], rho_e[s], m[s]) / float(np.sum(rho_e[s] * m[s] / rho[s]))
                   for s in (slice(0, nl), slice(nl, None)))
    return err


def _tube(left, right, *, gamma=1.4, domain=(0.0, 1.0), x0=0.5, boundary=("wall", "wall")):
    """Build function and exact solution of a one-material shock tube."""
    def build(n, precision, solver):
        length = domain[1] - domain[0]
        return riemann_problem(left, right, gamma=gamma, n=int(round(n * length)), x0=x0, domain=domain,
                               boundary=boundary, precision=precision,
                               layout="equal-mass" if solver == "sph" and left[0] != right[0] else "uniform")
    return build, ExactRiemannSolver(Side(*left, gamma=gamma), Side(*right, gamma=gamma))


def _uniform_flow_error(u0, P0):
    """max over particles of |u - u0| / |u0| and |P / P0 - 1|: a uniform state must stay
    uniform."""
    def err(res, prob):
        du = np.abs(np.asarray(res.state.u, float) - np.asarray(u0)).max() / np.linalg.norm(u0)
        dp = np.abs(np.asarray(res.state.P, float) / P0 - 1).max()
        return float(max(du, dp))
    return err


# ----------------------------------------------------------------------------- 1D cases
SOD = ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1))
RATIO_1E6 = ((1.0, 0.0, 1000.0), (1.0, 0.0, 1e-3))
TORO_123 = ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4))
NOH_1D = ((1.0, 1.0, 1e-6), (1.0, -1.0, 1e-6))


def _cases_1d() -> list:
    out = []
    b, ex = _tube(*RATIO_1E6)
    err = _rel_l1_density(ex, 0.5)
    kw = dict(build=b, t_end=0.01, error=err, measure="relative L1 density error", n=400, n_quick=200)
    out.append(Extreme("pressure-1e6", "shock tube, pressure ratio 1e6 (1000 : 1e-3), t = 0.01", bar=0.05,
                       why="the thin shell behind the shock is smeared over a few particles", **kw))
    out.append(Extreme("pressure-1e6-f32", "the same in float32", bar=0.05, precision="float32",
                       why="float32 must not change the answer at this resolution", **kw))
    # Toro's 1-2-3 on a periodic [-1, 2]: the waves of the periodic seam never reach [0, 1]
    b, ex = _tube(*TORO_123, domain=(-1.0, 2.0), boundary=("periodic", "periodic"))
    kw = dict(build=b, t_end=0.15, error=_rel_l1_density(ex, 0.5, (0.0, 1.0)),
              measure="relative L1 density error on [0, 1]", n=200, n_quick=100)
    out.append(Extreme("toro-123", "Toro's 1-2-3 (near vacuum at the centre), t = 0.15", bar=0.1,
                       why="the near-vacuum trough is where Godunov-type schemes are least accurate "
                           "(Toro sec. 6.4)", **kw))
    out.append(Extreme("toro-123-f32", "the same in float32", bar=0.1, precision="float32", **kw))
    # periodic [-1, 2]: the streams part at the seam, whose vacuum stays 0.6 away from [0.1, 0.9]
    b, ex = _tube(*NOH_1D, gamma=5.0 / 3.0, domain=(-1.0, 2.0), boundary=("periodic", "periodic"))
    out.append(Extreme("noh-1d", "planar Noh: two cold streams collide (density 1 -> 4), t = 0.6",
                       build=b, t_end=0.6, error=_rel_l1_density(ex, 0.5, (0.1, 0.9)),
                       measure="relative L1 density error on [0.1, 0.9]", bar=0.04, n=200, n_quick=100,
                       why="strong compression: the wall-heating dip at the centre and the shock's width "
                           "are the error"))

    def vac_build(n, precision, solver):
        return vacuum_column(1.0, 0.0, 1.0, gamma=1.4, n=n, length=0.5, precision=precision)
    ex = ExactRiemannSolver(Side(1.0, 0.0, 1.0, gamma=1.4), Side(0.0, 0.0, 0.0, gamma=1.4))
    out.append(Extreme("vacuum-1d", "gas column expanding into vacuum, t = 0.1", build=vac_build, t_end=0.1,
                       error=_rel_l1_density(ex, 0.5), measure="relative L1 density error", bar=0.03, n=200,
                       n_quick=100, why="the fan is smooth; its foot (rho -> 0) is under-resolved by any "
                                        "particle method of finite mass"))
    merc, air = Mercury(), PolytropicGas(1.4)
    liq = merc.liquid

    def ma_build(n, precision, solver):
        return two_material_riemann(MERCURY_AIR[0], MERCURY_AIR[1], liq, air, n=n, x0=0.5, precision=precision)
    ex = ExactRiemannSolver(Side(*MERCURY_AIR[0], float(liq.gamma), float(liq.p_inf)),
                            Side(*MERCURY_AIR[1], 1.4))
    out.append(Extreme("mercury-air", "mercury (1e9 Pa) against air (1e5 Pa): density ratio 1.1e4, "
                       "t = 0.2 ms", build=ma_build, t_end=2e-4, error=_rel_density_per_material(ex, 0.5),
                       measure="relative L1 density error, the worse material", bar=0.008, methods=("lp1", "lp2"),
                       n=400, n_quick=200,
                       why="each material's own EOS at the interface (docs/method.md); the shock in air "
                           "smeared over a few particles. The SPH baseline has one EOS per run"))
    b, ex = _tube(*SOD)
    sod_err = _rel_l1_density(ex, 0.5)
    for cfl, bar, why in ((0.9, 0.02, "CFL 0.9: no worse than a first-order scheme at n = 200 (2%)"),
                          (1.0, 0.02, "CFL 1, the largest accepted: the same bar"),
                          (1.5, None, "CFL above 1 is refused before the run")):
        out.append(Extreme(f"sod-cfl-{cfl:g}", f"Sod at CFL {cfl:g}, t = 0.2", build=b, t_end=0.2,
                           error=sod_err, measure="relative L1 density error", bar=bar, cfl=cfl, n=200,
                           expect="refused" if cfl > 1 else "ok", why=why))
    out.append(Extreme("sod-10", "Sod with 10 particles, t = 0.2", build=b, t_end=0.2, error=sod_err,
                       measure="relative L1 density error", bar=0.25, n=10,
                       why="ten particles: stable, positive and conservative, the waves two cells wide "
                           "(25%)"))

    def one_build(n, precision, solver):
        dt = _precision.dtype(precision)
        one = jnp.ones(1, dt)
        st = Particles(0.5 * one, one, 0.0 * one, one, one)
        return Problem(st, PolytropicGas(1.4), Boundary("vacuum", "vacuum", 0.0, 1.0).validate(),
                       "isolated-particle", {})
    out.append(Extreme("isolated-1d", "one particle between two vacua, t = 0.1", build=one_build, t_end=0.1,
                       error=lambda res, prob: float("nan"), measure="outcome only", bar=None,
                       methods=("lp1", "lp2"), n=1,
                       why="nothing to difference against: the run expands the particle or stops, "
                           "it must not return NaN"))
    return out


CASES = {c.name: c for c in _cases_1d()}


# ----------------------------------------------------------------------------- 2D cases
def _noh_error(res, prob):
    """|post-shock density / 16 - 1| (lpjax.verify_nd.noh's plateau)."""
    from .verify_nd import noh_post_shock_density
    return abs(noh_post_shock_density(res.state) / 16.0 - 1)


def _gresho_error(res, prob):
    """Mean over particles of |v_phi - exact| (the norm of ``lpjax verify gresho``)."""
    from .verify_nd import gresho_error
    return gresho_error(res.state)


def _vacuum_disk_error(res, prob):
    """1 - (fastest particle / escape speed 2 c0 / (gamma - 1)): how far the front is from
    the zero-mass limit (it falls with resolution, docs/verification.md)."""
    from .exact_nd import vacuum_front_speed
    sp = np.linalg.norm(np.asarray(res.state.u, float), axis=1).max()
    return float(1 - sp / vacuum_front_speed(np.sqrt(1.4), 1.4))


U_RANDOM = (1.0, 0.5)


def periodic_voronoi_volumes(x, box=(1.0, 1.0)):
    """Areas of the Voronoi cells of the points x (N, 2) in a periodic box (scipy's
    Voronoi of the 3 x 3 periodic images; the centre copy's cells)."""
    from scipy.spatial import ConvexHull, Voronoi
    x = np.asarray(x, float)
    L = np.asarray(box, float)
    shifts = [np.array([i, j]) * L for i in (-1, 0, 1) for j in (-1, 0, 1)]
    vor = Voronoi(np.concatenate([x + s for s in shifts]))
    centre = 4 * len(x)  # the (0, 0) shift
    return np.array([ConvexHull(vor.vertices[vor.regions[vor.point_region[centre + k]]]).volume
                     for k in range(len(x))])


def disordered_build(jitter):
    """n * n particles of a uniform flow (rho = P = 1, u = U_RANDOM) in the periodic unit
    square: a lattice with every point moved by up to ``jitter`` spacings per axis
    (seed 0), or, for ``jitter=None``, uniformly random points. Each particle's volume
    is its Voronoi cell's, so volumes and positions agree."""
    def build(n, precision, solver):
        from .problems_nd import lattice, make_state
        from .solver_nd import ProblemND
        rng = np.random.default_rng(0)
        if jitter is None:
            x = rng.uniform(0.0, 1.0, (n * n, 2))
        else:
            x, h = lattice((n, n), (0.0, 0.0), (1.0, 1.0))
            x = (x + rng.uniform(-jitter, jitter, x.shape) * h) % 1.0
        eos = PolytropicGas(1.4)
        one = np.ones(n * n)
        st = make_state(x, one, np.tile(U_RANDOM, (n * n, 1)), one, periodic_voronoi_volumes(x), precision, eos)
        return ProblemND(st, eos, (1.0, 1.0), "disordered-uniform-flow", surfaces=False)
    return build


def _points_build(x):
    """Gas at rest (rho = P = 1) at the points ``x`` in free space, unit volumes."""
    def build(n, precision, solver):
        from .problems_nd import make_state
        from .solver_nd import ProblemND
        eos = PolytropicGas(1.4)
        one = np.ones(len(x))
        st = make_state(np.asarray(x, float), one, np.zeros((len(x), 2)), one, 0.01, precision, eos)
        return ProblemND(st, eos, None, "points", surfaces=True)
    return build


def _acoustic_error(res, prob):
    """Mean over particles of |u_n / (c0 a) - sin(k (x_n - c0 t))|: the wave's error in
    units of its amplitude (x_n, u_n along the wave)."""
    k, e, c0, a = (prob.meta[q] for q in ("k", "direction", "c0", "amplitude"))
    xs = np.asarray(res.state.x, float) @ np.asarray(e)
    un = np.asarray(res.state.u, float) @ np.asarray(e) / (c0 * a)
    return float(np.mean(np.abs(un - np.sin(k * (xs - c0 * res.t)))))


def _cases_nd() -> list:
    from . import problems_nd
    out = []
    period = 1.0 / np.sqrt(1.4)  # of the unit-wavelength wave, c0 = sqrt(1.4)
    # Central: thirty periods. It blows up in the eighteenth (t = 15.0) since the closure
    # keeps the expanding particles at a jump (2026-12-25; t = 4.7 with pairs within the
    # smaller radius, 5.8 to 6.4 with the cap of 2 before that). Its error passes 900 times
    # the bar by the twelfth, but it is stopped only later, at a time that varies with the
    # compilation's rounding; the run ends there (docs/stability.md).
    for label, upwind, periods in (("acoustic-2d", True, 8), ("central-2d", False, 30)):
        out.append(Extreme(label, "acoustic wave (amplitude 1e-3), 16^2 periodic, "
                           + ("eight periods" if upwind else "thirty periods, central GFD fluxes without upwinding"),
                           build=lambda n, p, s: problems_nd.acoustic_wave_2d(n, amplitude=1e-3, precision=p),
                           t_end=periods * period, error=_acoustic_error, measure="mean |u_n / (c0 a) - exact|",
                           bar=0.3, methods=("lp2",), dim=2, n=16, options={} if upwind else {"upwind": False},
                           expect="ok" if upwind else "stopped",
                           why="the seminar: an accurate central GFD scheme without upwinding blows up; "
                               "the LP upwind scheme stays stable. The blow-up must be stopped, not returned"))
    out.append(Extreme("noh-2d", "Noh 2D: a cold disk imploding at unit speed (density 1 -> 16), t = 0.6",
                       build=lambda n, p, s: problems_nd.noh(n, dim=2, precision=p), t_end=0.6,
                       error=_noh_error, measure="|post-shock density / 16 - 1|", bar=0.05,
                       methods=("lp2",), dim=2, n=24, expect="inaccurate",
                       why="lpjax verify noh's bar. Known defect (issue 3): the post-shock density is 9 "
                           "where it should be 16; n = 24 takes minutes here"))
    for prec in ("float64", "float32"):
        out.append(Extreme("vacuum-disk" + ("-f32" if prec == "float32" else ""),
                           f"gas disk expanding into vacuum ({prec}), t = 0.1",
                           build=lambda n, p, s: problems_nd.vacuum_ball(n, dim=2, precision=p), t_end=0.1,
                           error=_vacuum_disk_error, measure="1 - front speed / escape speed", bar=None,
                           methods=("lp2",), dim=2, n=32, n_quick=16, precision=prec,
                           why="outcome, mass (exact) and energy; the front's deficit falls with resolution"))
    for name, t_long in (("gresho-long", 3.0), ("gresho-long-10", 10.0)):
        out.append(Extreme(name, f"Gresho vortex to t = {t_long:g} (long run)",
                           build=lambda n, p, s: problems_nd.gresho_vortex(n, precision=p), t_end=t_long,
                           error=_gresho_error, measure="mean |v_phi - exact|", bar=None, methods=("lp2",),
                           dim=2, n=32, n_quick=16,
                           why=f"stability and drift over ~{round(100 * t_long / 3, -1):.0f} vortex-edge "
                               "crossings of a cell; the error is the known Gresho defect of issue 3"))
    for label, jitter in (("jitter-20", 0.2), ("jitter-50", 0.5), ("random", None)):
        what = "uniformly random points" if jitter is None else f"a lattice jittered by {jitter:.0%}"
        out.append(Extreme(f"{label}-2d", f"uniform flow on {what} (periodic, Voronoi volumes), t = 0.2",
                           build=disordered_build(jitter), t_end=0.2, error=_uniform_flow_error(U_RANDOM, 1.0),
                           measure="max |u - u0| / |u0|, |P / P0 - 1|", bar=0.01, methods=("lp1", "lp2", "sph"),
                           dim=2, n=16,
                           why="a uniform flow must stay uniform; 1% spurious motion at t = 0.2 is the bar. "
                               "LP's pair areas close only as well as the points are ordered "
                               "(lpjax.geometry.close); the reference pressure (lpjax.sweep."
                               "reference_pressure_of) takes the uniform pressure's force off that residual, "
                               "and what is left grows with disorder"))
    out.append(Extreme("isolated-2d", "one particle in free space, t = 0.05", build=_points_build([[0.0, 0.0]]),
                       t_end=0.05, error=lambda res, prob: float("nan"), measure="outcome only", bar=None,
                       methods=("lp2",), dim=2, n=1,
                       why="no neighbour in any sector: all-vacuum ghosts, or a stop; never NaN"))
    out.append(Extreme("collinear-2d", "ten particles on a line in 2D free space, t = 0.05",
                       build=_points_build(np.stack([0.1 * np.arange(10), np.zeros(10)], 1)), t_end=0.05,
                       error=lambda res, prob: float("nan"), measure="outcome only", bar=None,
                       methods=("lp2",), dim=2, n=10,
                       why="the y-stencils are empty and every 2D fit is rank deficient"))
    return out


CASES.update({c.name: c for c in _cases_nd()})


# ----------------------------------------------------------------------------- running
def _finite(res) -> bool:
    s = res.state
    return all(bool(np.all(np.isfinite(np.asarray(a)))) for a in (s.x, s.u, s.P, s.V))


def _run(case: Extreme, method: str, prob):
    from .tradeoff import run_method
    default = 0.3 if method == "sph" else (0.5 if case.dim == 1 else 0.4)  # each solver's default CFL
    return run_method(method, prob, case.t_end, cfl=default if case.cfl is None else case.cfl, **case.options)


def run_row(case: Extreme | str, method: str, *, quick: bool = False) -> dict:
    """Run one case with one method and classify the outcome (module docstring)."""
    case = CASES[case] if isinstance(case, str) else case
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    _precision.set_precision("float64")  # x64 on; the float32 cases build float32 arrays
    n = case.n_quick if (quick and case.n_quick) else case.n
    row = {"case": case.name, "title": case.title, "method": method, "label": METHODS[method], "n": n,
           "precision": case.precision, "cfl": case.cfl, "measure": case.measure, "bar": case.bar,
           "why": case.why, "error": None, "diagnostic": "", "steps": None, "t": None,
           "mass_rel_drift": None, "energy_rel_drift": None}
    w0 = _time.perf_counter()
    try:
        prob = case.build(n, case.precision, method)
        res = _run(case, method, prob)
    except LPError as e:
        row.update(outcome="stopped", diagnostic=str(e))
    except ValueError as e:  # a refusal is lpjax's own check; a ValueError from deeper down is a defect
        tb = traceback.extract_tb(e.__traceback__)
        ours = bool(tb) and os.path.dirname(os.path.abspath(__file__)) in os.path.abspath(tb[-1].filename)
        row.update(outcome="refused" if ours else "error", diagnostic=str(e) if ours else _describe(e))
    except Exception as e:  # noqa: BLE001 - recorded as a defect, never hidden
        row.update(outcome="error", diagnostic=_describe(e))
    else:
        c = res.conservation
        row.update(steps=int(res.steps), t=float(res.t), mass_rel_drift=float(c["mass_rel_drift"]),
                   energy_rel_drift=float(c["energy_rel_drift"]))
        if not _finite(res):
            row.update(outcome="nan", diagnostic="the run returned non-finite values")
        else:
            e = case.error(res, prob)
            row["error"] = None if not np.isfinite(e) else float(e)
            ok = case.bar is None or (row["error"] is not None and row["error"] <= case.bar)
            row["outcome"] = "ok" if ok else "inaccurate"
    row["wall_s"] = _time.perf_counter() - w0
    return row


def _describe(e: Exception) -> str:
    return f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"


def run_all(*, quick: bool = False, cases=None, echo: bool = False) -> list:
    from .caches import clear_caches

    rows = []
    for name in (cases or CASES):
        clear_caches()  # compiled steps pile up over ~40 runs (memory mappings, lpjax.caches)
        case = CASES[name]
        for method in case.methods:
            r = run_row(case, method, quick=quick)
            rows.append(r)
            if echo:
                print(f"{r['case']:18s} {r['method']:4s} {r['outcome']:10s} "
                      f"error {_fmt(r['error'])} (bar {_fmt(r['bar'])}) {r['wall_s']:.1f} s "
                      f"{r['diagnostic'][:90]}", flush=True)
    return rows


def _fmt(v) -> str:
    if v is None:
        return "—"
    return f"{v:.2g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.1e}"


def markdown_table(rows) -> str:
    lines = ["| case | method | n | outcome | error | bar | mass drift | energy drift | diagnostic |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        diag = r["diagnostic"].replace("|", "/")
        lines.append(f"| {r['case']} | {r['label']} | {r['n']} | **{r['outcome']}** | {_fmt(r['error'])} | "
                     f"{_fmt(r['bar'])} | {_fmt(r['mass_rel_drift'])} | {_fmt(r['energy_rel_drift'])} | "
                     f"{diag} |")
    return "\n".join(lines) + "\n"


def write_outputs(rows, output_dir) -> dict:
    os.makedirs(output_dir, exist_ok=True)
    paths = {"json": os.path.join(output_dir, "stability.json"), "md": os.path.join(output_dir, "stability.md")}
    with open(paths["json"], "w") as f:
        json.dump(rows, f, indent=1)
    with open(paths["md"], "w") as f:
        f.write(markdown_table(rows))
    return paths


def regenerate(output_dir) -> dict:
    """Rewrite stability.md (and the JSON) from stability.json, each row's bar and
    ok/inaccurate outcome taken again from the case as it is now defined."""
    with open(os.path.join(output_dir, "stability.json")) as f:
        rows = json.load(f)
    for r in rows:
        case = CASES.get(r["case"])
        if case is None or r["outcome"] not in ("ok", "inaccurate"):
            continue
        r["bar"] = case.bar
        ok = case.bar is None or (r["error"] is not None and r["error"] <= case.bar)
        r["outcome"] = "ok" if ok else "inaccurate"
    return write_outputs(rows, output_dir)
