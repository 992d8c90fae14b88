"""Speed/accuracy trade study (issue 6): error against wall time for LP and SPH settings.

A study is a list of settings per case. Each setting (method, particle count, CFL,
precision, SPH neighbour count via eta, LP's via its search radius kappa in 2D, ...) is
run **twice, identically**: the first run's wall time includes JIT compilation, the second
hits the compile cache, so it is the run time without compilation; compile time = first -
second. Error is measured on the second run's final state (the two are bit-identical).

Cases (:data:`CASES`): ``smooth-wave`` (1D simple wave, relative L2 of u against the
characteristics solution), ``sod`` (1D, L1 density against :mod:`lpjax.riemann_exact`),
``gresho`` (2D, mean |v_phi - exact|), ``sedov`` (2D, relative shock-radius error against
the self-similar R(t)), ``powder`` (the quick powder trough; relative splash-velocity
error against a finer LP run made in the same study; SPH, with mirror walls, stops on it:
docs/sph.md).

Outputs (:func:`write_outputs`): ``CASE.json`` (every row), ``CASE.png`` (error against
wall time, log-log, one marker per method, the Pareto front drawn) and ``CASE.md`` (for
target errors, the cheapest setting of each method reaching it). ``lpjax tradeoff CASE
[--quick] [--output-dir DIR]`` runs a study and writes them; ``lpjax tradeoff all``.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import precision as _precision
from .caches import clear_caches

__all__ = ["CASES", "Case", "setting", "pareto_front", "cheapest_table", "run_setting", "run_study",
           "write_outputs", "run_case", "markdown_table"]

# ----------------------------------------------------------------------------- analysis


def pareto_front(times, errors) -> np.ndarray:
    """Indices of the non-dominated points of (time, error), both to be minimised.

    A point is dominated when another is no worse in both and better in one. Points with a
    non-finite coordinate are never on the front. Returned sorted by time (then error).
    """
    t, e = np.asarray(times, float), np.asarray(errors, float)
    if t.shape != e.shape:
        raise ValueError(f"times and errors differ in shape: {t.shape} and {e.shape}")
    ok = np.flatnonzero(np.isfinite(t) & np.isfinite(e))
    order = ok[np.lexsort((e[ok], t[ok]))]
    front, best = [], math.inf
    i = 0
    while i < len(order):  # one group of equal times at a time
        j = i
        while j < len(order) and t[order[j]] == t[order[i]]:
            j += 1
        group = order[i:j]
        gmin = e[group].min()
        if gmin < best:
            front.extend(int(k) for k in group if e[k] == gmin)
            best = gmin
        i = j
    return np.asarray(front, int)


def _ok(row) -> bool:
    return row.get("status") == "ok" and np.isfinite(row.get("error", np.nan))


def cheapest_table(rows, targets, time_key="wall_s") -> dict:
    """{target: {method: row}}: the row of each method with error <= target and the least
    ``time_key`` (ties: the smaller error). A method that reaches no target is absent."""
    out = {}
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for tgt in targets:
        pick = {}
        for m in methods:
            cand = [r for r in rows if r["method"] == m and _ok(r) and r["error"] <= tgt]
            if cand:
                pick[m] = min(cand, key=lambda r: (r[time_key], r["error"]))
        out[float(tgt)] = pick
    return out


def default_targets(rows) -> list:
    """Targets 1, 2 and 5 per decade between the smallest and the largest error measured."""
    errs = [r["error"] for r in rows if _ok(r)]
    if not errs:
        return []
    lo, hi = min(errs), max(errs)
    out = []
    for k in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1):
        for c in (1.0, 2.0, 5.0):
            v = c * 10.0 ** k
            if lo <= v <= hi * 1.0000001:
                out.append(v)
    return sorted(out, reverse=True)


def _describe(row) -> str:
    bits = [f"n={row['n']}" + (f" ({row['particles']})" if row["particles"] != row["n"] else ""),
            f"cfl={row['cfl']:g}"]
    if row["precision"] != "float64":
        bits.append(row["precision"])
    for k, v in row.get("options", {}).items():
        if k in ("kernel", "momentum", "order", "limiter", "switch"):
            continue  # part of the method's name
        bits.append(f"{k}={v}")
    return ", ".join(bits)


def markdown_table(rows, targets=None, case="") -> str:
    """The cheapest setting of each method for each target error (markdown)."""
    targets = default_targets(rows) if targets is None else targets
    methods = list(dict.fromkeys(r["method"] for r in rows))
    tab = cheapest_table(rows, targets)
    lines = ["| target error | " + " | ".join(methods) + " |",
             "| --- | " + " | ".join("---" for _ in methods) + " |"]
    for tgt in targets:
        cells = []
        for m in methods:
            r = tab[float(tgt)].get(m)
            cells.append("—" if r is None else
                         f"{_describe(r)}: err {r['error']:.2g}, {r['wall_s']:.2g} s "
                         f"({r['wall_first_s']:.2g} s with compile)")
        lines.append(f"| {tgt:.0e} | " + " | ".join(cells) + " |")
    failed = [r for r in rows if not _ok(r)]
    if failed:
        lines.append("")
        lines.append("Failed settings: " + "; ".join(f"{r['method']} {_describe(r)}: {r['status']}"
                                                      for r in failed))
    return "\n".join(lines) + "\n"


def rows_table(rows) -> str:
    """Every row as a markdown table."""
    lines = ["| method | setting | particles | neighbours | error | run (s) | with compile (s) | steps |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        err = f"{r['error']:.3g}" if _ok(r) else r["status"]
        ngb = "-" if r.get("neighbours") is None else f"{r['neighbours']:.3g}"
        lines.append(f"| {r['method']} | {_describe(r)} | {r['particles']} | {ngb} | {err} | "
                     f"{r['wall_s']:.3g} | {r['wall_first_s']:.3g} | {r['steps']} |")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- settings

def setting(method: str, n: int, *, cfl: float | None = None, precision: str = "float64", **options) -> dict:
    """One point of a study. ``method``: "lp1" (LP first order), "lp2" (LP second order,
    limiter "extremum" unless ``limiter=`` says otherwise) or "sph" (``kernel``,
    ``momentum``, ``eta``, ``switch``, ``alpha``, ``beta`` as :func:`lpjax.sph.run`)."""
    if method not in ("lp1", "lp2", "sph"):
        raise ValueError(f"unknown method {method!r}; valid: lp1, lp2, sph")
    _precision.check(precision)
    if method == "sph":
        options.setdefault("kernel", "m4")
        options.setdefault("momentum", "symmetric")
    return {"solver": method, "n": int(n), "cfl": cfl, "precision": precision, "options": dict(options)}


def method_label(s) -> str:
    o = s["options"]
    if s["solver"] == "lp1":
        return "LP order 1"
    if s["solver"] == "lp2":
        lim = o.get("limiter", "extremum")
        return "LP order 2" + ("" if lim == "extremum" else f" ({lim})")
    lab = f"SPH {o['kernel']}/{o['momentum']}"
    if o.get("switch"):
        lab += f"+{o['switch']}"
    return lab


def _neighbours(s, dim) -> float | None:
    """Mean neighbour count, a lattice estimate: within the SPH kernel support, or LP's
    pairs within its search radius kappa local spacings (2D/3D: pi kappa^2 - 1,
    4 pi kappa^3 / 3 - 1); None for LP in 1D (its stencil is the nearest neighbours)."""
    if s["solver"] != "sph":
        if dim == 1:
            return None
        from .pairs import KAPPA
        k = s["options"].get("kappa") or KAPPA[dim]
        return float(math.pi * k * k - 1 if dim == 2 else 4 / 3 * math.pi * k ** 3 - 1)
    from .sph import kernels
    ker = kernels.get(s["options"]["kernel"])
    eta = s["options"].get("eta", ker.eta)
    R = ker.support * eta
    return float(2 * R if dim == 1 else math.pi * R * R if dim == 2 else 4 / 3 * math.pi * R ** 3)


@dataclass
class Case:
    name: str
    dim: int
    t_end: float
    build: Callable  # (n, precision) -> problem
    error: Callable  # (result, problem, study_context) -> float
    error_name: str
    quick: Callable  # () -> list of settings
    full: Callable
    lp_cfl: float
    note: str = ""
    reference: Callable | None = None  # (case, quick) -> dict, stored in the context
    t_end_quick: float | None = None
    meta: dict = field(default_factory=dict)


# ----------------------------------------------------------------------------- cases

def _smooth_build(n, prec):
    from .problems import simple_wave
    return simple_wave(n, amplitude=1e-3, precision=prec)


def _smooth_error(res, prob, ctx):
    from .problems import simple_wave_exact
    x, u = np.asarray(res.state.x, float), np.asarray(res.state.u, float)
    _, ue, _ = simple_wave_exact(prob, x, ctx["t_end"])
    return float(np.linalg.norm(u - ue) / np.linalg.norm(ue))


def _lp_sph_grid(lp_ns, sph_ns, cfl_lp, extra=()):
    out = [setting("lp1", n, cfl=cfl_lp) for n in lp_ns]
    out += [setting("lp2", n, cfl=cfl_lp) for n in lp_ns]
    out += [setting("sph", n, cfl=0.3) for n in sph_ns]
    return out + list(extra)


def _smooth_quick():
    return _lp_sph_grid((32, 64, 128, 256), (64, 128, 256), 0.5, [
        setting("lp2", 128, cfl=0.25), setting("lp2", 128, cfl=0.9),
        setting("lp2", 128, cfl=0.5, precision="float32"), setting("lp2", 256, cfl=0.5, precision="float32"),
        setting("sph", 128, cfl=0.3, kernel="quintic"), setting("sph", 256, cfl=0.3, kernel="quintic"),
        setting("sph", 128, cfl=0.3, eta=1.6), setting("sph", 128, cfl=0.15),
        *(setting("sph", n, cfl=0.3, alpha=0.1, beta=0.2) for n in (64, 128, 256)),
        setting("sph", 128, cfl=0.3, alpha=0.0, beta=0.0),
    ])


def _smooth_full():
    return _lp_sph_grid((32, 64, 128, 256, 512, 1024), (64, 128, 256, 512), 0.5, [
        *(setting("lp2", 256, cfl=c) for c in (0.1, 0.25, 0.9)),
        *(setting("lp2", n, cfl=0.5, precision="float32") for n in (128, 256, 512)),
        *(setting("sph", n, cfl=0.3, kernel=k) for n in (128, 256, 512) for k in ("quintic", "wendland_c4")),
        *(setting("sph", 256, cfl=0.3, eta=e) for e in (1.0, 1.6, 2.0)),
        *(setting("sph", n, cfl=0.3, alpha=0.1, beta=0.2) for n in (128, 256, 512)),
        setting("sph", 256, cfl=0.15), setting("sph", 256, cfl=0.3, precision="float32"),
    ])


SOD_STATES = ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1))


def _sod_build(n, prec, solver="lp"):
    from .problems import riemann_problem
    layout = "equal-mass" if solver == "sph" else "uniform"
    return riemann_problem(*SOD_STATES, n=n, layout=layout, precision=prec)


def _sod_error(res, prob, ctx):
    from .riemann_exact import ExactRiemannSolver, Side
    from .verify import l1_density_error
    ex = ExactRiemannSolver(Side(*SOD_STATES[0], gamma=1.4), Side(*SOD_STATES[1], gamma=1.4))
    x, rho, m = (np.asarray(a, float) for a in (res.state.x, res.state.rho, res.state.m))
    return l1_density_error(rho, ex.solution(x, ctx["t_end"], 0.5)[0], m)


def _sod_quick():
    return _lp_sph_grid((100, 200, 400, 800), (100, 200, 400), 0.5, [
        setting("lp2", 400, cfl=0.25), setting("lp2", 400, cfl=0.9),
        setting("lp2", 400, cfl=0.5, limiter="vanleer"),
        setting("lp2", 400, cfl=0.5, precision="float32"),
        setting("sph", 200, cfl=0.3, kernel="quintic"),
        setting("sph", 200, cfl=0.3, momentum="pair_sum"),
        setting("sph", 200, cfl=0.3, eta=1.6),
    ])


def _sod_full():
    return _lp_sph_grid((100, 200, 400, 800, 1600, 3200), (100, 200, 400, 800), 0.5, [
        *(setting("lp2", 800, cfl=c) for c in (0.25, 0.9)),
        *(setting("lp2", n, cfl=0.5, limiter="vanleer") for n in (200, 800)),
        *(setting("lp2", n, cfl=0.5, precision="float32") for n in (400, 1600)),
        *(setting("sph", n, cfl=0.3, kernel=k) for n in (200, 400, 800) for k in ("quintic", "wendland_c4")),
        *(setting("sph", n, cfl=0.3, momentum="pair_sum") for n in (200, 400, 800)),
        *(setting("sph", 400, cfl=0.3, eta=e) for e in (1.0, 1.6)),
        setting("sph", 400, cfl=0.3, precision="float32"),
    ])


def _gresho_build(n, prec):
    from .problems_nd import gresho_vortex
    return gresho_vortex(n, precision=prec)


def _gresho_error(res, prob, ctx):
    from .verify_nd import gresho_error
    return gresho_error(res.state)


def _gresho_quick():
    # 2D compilation costs about 40 s per distinct (n, method, precision) on 2 cores; CFL
    # variants reuse a compiled step, so the quick list is kept to 7 compilations.
    return [setting("lp2", 16, cfl=0.4), setting("lp2", 32, cfl=0.4), setting("lp1", 32, cfl=0.4),
            setting("lp2", 32, cfl=0.8), setting("lp2", 32, cfl=0.4, precision="float32"),
            setting("sph", 16, cfl=0.3, switch="balsara"), setting("sph", 32, cfl=0.3, switch="balsara"),
            setting("sph", 32, cfl=0.3)]


def _gresho_full():
    return [setting(m, n, cfl=0.4) for m in ("lp1", "lp2") for n in (16, 32, 64, 128)] + [
        setting("lp2", 64, cfl=c) for c in (0.2, 0.8)] + [
        setting("lp2", 64, cfl=0.4, kappa=k) for k in (2.0, 3.0)] + [
        setting("lp2", n, cfl=0.4, precision="float32") for n in (32, 64)] + [
        setting("sph", n, cfl=0.3, switch=s) for n in (16, 32, 64) for s in (None, "balsara")] + [
        setting("sph", 32, cfl=0.3, kernel="quintic", switch="balsara"),
        setting("sph", 32, cfl=0.3, eta=1.6, switch="balsara")]


def _sedov_build(n, prec):
    from .problems_nd import sedov
    return sedov(n, precision=prec)


def sedov_radii(x, rho, t, width, L=1.2):
    """(R_half, R_peak, R_exact) of a 2D Sedov state (rho0 = 1, E = 1, gamma 1.4). The
    density is averaged over annuli ``width`` wide (the lattice spacing: finer annuli hold
    too few particles of a lattice and give a noisy profile); R_half is the outer edge of the
    front at half height (the centre of the outermost annulus whose mean exceeds
    1 + (max - 1) / 2), R_peak the annulus of the peak (lpjax.verify_nd.sedov's measure,
    there with 0.01-wide bins), R_exact the self-similar radius."""
    from .exact_nd import sedov_shock_radius
    from .verify_nd import annulus_means
    r = np.linalg.norm(np.asarray(x, float) - L, axis=1)
    edges = np.arange(0.0, L + 0.5 * width, width)
    prof = annulus_means(r, rho, edges, empty=1.0)
    centres = 0.5 * (edges[1:] + edges[:-1])
    above = np.flatnonzero(prof > 1.0 + 0.5 * (prof.max() - 1.0))
    return float(centres[above[-1]]), float(centres[np.argmax(prof)]), \
        float(sedov_shock_radius(t, 1.0, 1.0, 1.4, 2))


def _sedov_error(res, prob, ctx):
    """|R_half - R_exact| / R_exact (:func:`sedov_radii`, annuli one lattice spacing wide,
    so the error resolves about half a spacing: 5% of R at n = 31, t = 0.5)."""
    dx = 2 * 1.2 / round(np.sqrt(prob.state.n))
    R, R_peak, R_ex = sedov_radii(res.state.x, res.state.rho, ctx["t_end"], dx)
    return abs(R - R_ex) / R_ex, {"R_half": R, "R_peak": R_peak, "R_exact": R_ex, "annulus": dx,
                                  "rel_error_peak": abs(R_peak - R_ex) / R_ex}


def _sedov_quick():
    return [setting("lp2", n, cfl=0.4) for n in (21, 31)] + [
        setting("lp1", 31, cfl=0.4), setting("lp2", 31, cfl=0.8),
        setting("lp2", 31, cfl=0.4, precision="float32"),
        setting("sph", 21, cfl=0.3), setting("sph", 31, cfl=0.3)]


def _sedov_full():
    return [setting(m, n, cfl=0.4) for m in ("lp1", "lp2") for n in (31, 41, 61, 81)] + [
        setting("lp2", 61, cfl=c) for c in (0.2, 0.8)] + [
        setting("lp2", 61, cfl=0.4, kappa=k) for k in (2.0, 3.0)] + [
        setting("lp2", 61, cfl=0.4, precision="float32")] + [
        setting("sph", n, cfl=0.3, switch=s) for n in (31, 41, 61) for s in (None, "balsara")] + [
        setting("sph", 41, cfl=0.3, kernel="quintic")]


def _powder_build(n, prec):
    from .problems_nd import powder_trough
    return powder_trough(n, precision=prec)


def _powder_error(res, prob, ctx):
    v = float(np.asarray(res.state.u, float)[:, 1].max())
    ref = ctx["reference"]["splash_velocity"]
    return abs(v - ref) / ref


def _powder_reference(case, quick):
    n = 20 if quick else 40
    s = setting("lp2", n, cfl=0.4)
    t0 = time.perf_counter()
    res = _run_once(case, s, case.build(n, "float64"), t_end=_t_end(case, quick))
    return {"setting": s, "n": n, "particles": int(res.state.n),
            "splash_velocity": float(np.asarray(res.state.u)[:, 1].max()),
            "wall_first_s": time.perf_counter() - t0, "steps": int(res.steps)}


def _powder_quick():
    return [setting(m, n, cfl=0.4) for m in ("lp1", "lp2") for n in (8, 10, 12)] + [
        setting("lp2", 8, cfl=0.2), setting("lp2", 8, cfl=0.8),
        setting("lp2", 8, cfl=0.4, precision="float32"), setting("sph", 10, cfl=0.3)]


def _powder_full():
    return [setting(m, n, cfl=0.4) for m in ("lp1", "lp2") for n in (10, 14, 20, 28)] + [
        setting("lp2", 14, cfl=c) for c in (0.2, 0.8)] + [
        setting("lp2", 14, cfl=0.4, kappa=k) for k in (2.0, 3.0)] + [
        setting("lp2", 14, cfl=0.4, precision="float32"), setting("sph", 14, cfl=0.3)]


CASES = {
    "smooth-wave": Case("smooth-wave", 1, 1.0, _smooth_build, _smooth_error, "relative L2 error of u",
                        _smooth_quick, _smooth_full, 0.5,
                        "simple wave, amplitude 1e-3, periodic, t = 1 (exact by characteristics)"),
    "sod": Case("sod", 1, 0.2, _sod_build, _sod_error, "L1 density error", _sod_quick, _sod_full, 0.5,
                "Sod, walls, t = 0.2; LP uniform particles, SPH equal-mass (docs/sph.md)"),
    "gresho": Case("gresho", 2, 1.0, _gresho_build, _gresho_error, "mean |v_phi - exact|",
                   _gresho_quick, _gresho_full, 0.4,
                   "Gresho-Chan vortex, periodic unit square, gamma 5/3", t_end_quick=0.5),
    "sedov": Case("sedov", 2, 0.5, _sedov_build, _sedov_error, "relative shock-radius error (half height)",
                  _sedov_quick, _sedov_full, 0.4,
                  "Sedov blast 2D, E = 1, periodic box [0, 2.4)^2, t = 0.5"),
    "powder": Case("powder", 2, 1e-3, _powder_build, _powder_error,
                   "relative splash-velocity error against a finer LP run",
                   _powder_quick, _powder_full, 0.4,
                   "quick powder trough (SPH with mirror walls stops on it, docs/sph.md)",
                   reference=_powder_reference, t_end_quick=2e-4),
}


# ----------------------------------------------------------------------------- running

def get_case(name: str) -> Case:
    if name not in CASES:
        raise ValueError(f"unknown trade-study case {name!r}; valid: {', '.join(CASES)}, all")
    return CASES[name]


def _t_end(case: Case, quick: bool) -> float:
    return case.t_end_quick if (quick and case.t_end_quick is not None) else case.t_end


def run_method(method: str, prob, t_end, *, cfl, max_steps=200_000, **options):
    """Run ``prob`` with "lp1", "lp2" (lpjax.solver.run for a 1D Problem, solver_nd.run
    otherwise) or "sph" (lpjax.sph.run)."""
    if method == "sph":
        from . import sph
        return sph.run(prob, t_end, cfl=cfl, max_steps=max_steps, **options)
    from .problems import Problem
    if isinstance(prob, Problem):
        from .solver import run
    else:
        from .solver_nd import run
    return run(prob, t_end, order=1 if method == "lp1" else 2, cfl=cfl, max_steps=max_steps, **options)


def _run_once(case: Case, s, prob, t_end, max_steps=200_000):
    cfl = s["cfl"] if s["cfl"] is not None else (0.3 if s["solver"] == "sph" else case.lp_cfl)
    return run_method(s["solver"], prob, t_end, cfl=cfl, max_steps=max_steps, **s["options"])


def run_setting(case: Case | str, s, *, quick=True, context=None, repeat: bool = True,
                cold: bool = True) -> dict:
    """Run one setting (twice when ``repeat``) and return its row. ``cold``: clear the
    compile caches first, so the first run's time includes a full compilation."""
    case = get_case(case) if isinstance(case, str) else case
    t_end = _t_end(case, quick)
    ctx = {"t_end": t_end, **(context or {})}
    row = {"case": case.name, "method": method_label(s), "solver": s["solver"], "n": s["n"],
           "cfl": s["cfl"] if s["cfl"] is not None else (0.3 if s["solver"] == "sph" else case.lp_cfl),
           "precision": s["precision"], "options": s["options"], "t_end": t_end,
           "neighbours": _neighbours(s, case.dim), "particles": None, "steps": None,
           "error": float("nan"), "wall_first_s": float("nan"), "wall_s": float("nan"),
           "compile_s": float("nan"), "status": "ok"}
    try:
        _precision.set_precision("float64")  # x64 on; float32 runs build float32 arrays
        build = (lambda: _sod_build(s["n"], s["precision"], "sph" if s["solver"] == "sph" else "lp")) \
            if case.name == "sod" else (lambda: case.build(s["n"], s["precision"]))
        prob = build()
        row["particles"] = int(prob.state.n)
        if cold:
            clear_caches()
        t0 = time.perf_counter()
        res = _run_once(case, s, prob, t_end)
        row["wall_first_s"] = time.perf_counter() - t0
        if repeat:
            t0 = time.perf_counter()
            res = _run_once(case, s, prob, t_end)
            row["wall_s"] = time.perf_counter() - t0
            row["compile_s"] = max(row["wall_first_s"] - row["wall_s"], 0.0)
        else:
            row["wall_s"] = row["wall_first_s"]
        row["steps"] = int(res.steps)
        err = case.error(res, prob, ctx)
        if isinstance(err, tuple):  # (error, extra diagnostics for the row)
            err, extra = err
            row["diagnostics"] = extra
        err = float(err)
        row["error"] = err
        if not np.isfinite(err):
            row["status"] = "failed: non-finite error"
    except Exception as exc:  # noqa: BLE001 - a failed setting is recorded, not hidden
        row["status"] = f"failed: {type(exc).__name__}: {str(exc).splitlines()[0][:160]}"
    return row


def run_study(name: str, *, quick: bool = True, settings=None, echo: bool = False) -> dict:
    """Run the study of case ``name`` (its quick or full settings, or ``settings``)."""
    case = get_case(name)
    settings = (case.quick() if quick else case.full()) if settings is None else list(settings)
    w0 = time.perf_counter()
    ctx = {}
    if case.reference is not None:
        _precision.set_precision("float64")
        ctx["reference"] = case.reference(case, quick)
        if echo:
            print(json.dumps({"reference": ctx["reference"]}), flush=True)
    rows = []
    for s in settings:
        row = run_setting(case, s, quick=quick, context=ctx)
        rows.append(row)
        if echo:
            print(f"  {row['method']:<26} {_describe(row):<40} err {row['error']:.3g}  "
                  f"{row['wall_s']:.3g} s ({row['wall_first_s']:.3g} s with compile)  {row['status']}",
                  flush=True)
    front = pareto_front([r["wall_s"] for r in rows], [r["error"] if _ok(r) else np.nan for r in rows])
    for i, r in enumerate(rows):
        r["pareto"] = bool(i in set(front.tolist()))
    return {"case": name, "quick": quick, "t_end": _t_end(case, quick), "error_name": case.error_name,
            "note": case.note, "reference": ctx.get("reference"), "rows": rows,
            "pareto": front.tolist(), "study_wall_s": time.perf_counter() - w0,
            "timing": "wall_s: second identical run (compile cached); wall_first_s: first run after "
                      "clearing the compile caches, compilation included; compile_s = difference"}


MARKERS = {"LP order 1": "s", "LP order 2": "o", "LP order 2 (vanleer)": "D"}


def plot_study(study, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in study["rows"] if _ok(r)]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), sharey=True)
    sph_markers = iter("^v<>px*h")
    marks, colours = {}, {}
    for ax, key, title in ((axes[0], "wall_s", "run time (compile cached)"),
                           (axes[1], "wall_first_s", "wall time with compilation")):
        for m in dict.fromkeys(r["method"] for r in rows):
            if m not in marks:
                marks[m] = MARKERS.get(m) or next(sph_markers, "o")
                colours[m] = f"C{len(colours) % 10}"
            sel = [r for r in rows if r["method"] == m]
            for prec, fill in (("float64", True), ("float32", False)):
                ss = [r for r in sel if r["precision"] == prec]
                if not ss:
                    continue
                lab = m + (" (float32)" if prec == "float32" else "")
                ax.loglog([r[key] for r in ss], [r["error"] for r in ss], marks[m], ls="none",
                          label=lab, color=colours[m], mfc=colours[m] if fill else "none", ms=7)
        t = np.array([r[key] for r in rows])
        e = np.array([r["error"] for r in rows])
        f = pareto_front(t, e)
        ax.step(t[f], e[f], "k-", where="post", lw=1, alpha=0.7, label="Pareto front")
        ax.set_xlabel(f"{title} (s)")
        ax.set_title(f"{study['case']}: {title}", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel(study["error_name"])
    axes[1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_outputs(study, output_dir) -> dict:
    """CASE.json, CASE.png and CASE.md in ``output_dir``; returns their paths."""
    d = Path(output_dir)
    d.mkdir(parents=True, exist_ok=True)
    name = study["case"]
    paths = {"json": d / f"{name}.json", "png": d / f"{name}.png", "md": d / f"{name}.md"}
    paths["json"].write_text(json.dumps(study, indent=1, default=float))
    plot_study(study, paths["png"])
    mode = "quick" if study["quick"] else "full"
    ref = study.get("reference")
    head = [f"### {name} ({mode} mode): {study['note']}", "",
            f"Error: {study['error_name']} at t = {study['t_end']:g}."
            + (f" Reference: LP order 2, n = {ref['n']} ({ref['particles']} particles), "
               f"splash velocity {ref['splash_velocity']:.4f} m/s." if ref else ""),
            "Time: run time of a second identical run (compile cached); in brackets the first "
            "run, compilation included.", "",
            "Cheapest setting of each method reaching the target (least run time, compile cached):",
            "", ""]
    body = markdown_table(study["rows"], case=name)
    paths["md"].write_text("\n".join(head) + body + "\nAll runs:\n\n" + rows_table(study["rows"])
                           + f"\nStudy wall time {study['study_wall_s']:.0f} s.\n")
    return {k: str(v) for k, v in paths.items()}


def regenerate(output_dir) -> dict:
    """Rewrite the PNG and markdown of every CASE.json in ``output_dir`` (no runs)."""
    out = {}
    for p in sorted(Path(output_dir).glob("*.json")):
        study = json.loads(p.read_text())
        if isinstance(study, dict) and "rows" in study and "case" in study:
            out[study["case"]] = write_outputs(study, output_dir)
    return out


def run_case(name: str, *, quick: bool = True, output_dir="runs/tradeoff", echo: bool = True) -> dict:
    """Run a case's study ("all": every case) and write its outputs."""
    names = list(CASES) if name == "all" else [get_case(name).name]
    out = {}
    for nm in names:
        if echo:
            print(f"tradeoff {nm} ({'quick' if quick else 'full'})", flush=True)
        study = run_study(nm, quick=quick, echo=echo)
        paths = write_outputs(study, output_dir)
        out[nm] = {"paths": paths, "study_wall_s": study["study_wall_s"],
                   "failed": sum(not _ok(r) for r in study["rows"]), "runs": len(study["rows"])}
    if echo:
        print(json.dumps(out))
    return out
