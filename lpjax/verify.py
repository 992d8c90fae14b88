"""Verification cases: convergence studies against exact solutions.

Each case runs a resolution study, writes a PNG and returns a dict with at least ``case``,
``passed`` (against the bar written in its docstring) and its figures (``n``, ``errors``,
``order`` for a convergence study). ``lpjax verify NAME`` prints that dict as JSON on its
last line. The tests in tests/test_verification.py call the same functions at smaller
sizes.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from . import precision
from .eos import PolytropicGas, StiffenedGas
from .problems import (riemann_problem, simple_wave, simple_wave_exact, two_material_riemann,
                       vacuum_column)
from .riemann_exact import ExactRiemannSolver, Side
from .solver import run


def fitted_order(n, errors) -> float:
    """Least-squares slope of -log(error) against log(n)."""
    n, e = np.asarray(n, float), np.asarray(errors, float)
    return float(-np.polyfit(np.log(n), np.log(e), 1)[0])


def l1_density_error(rho, exact_rho, m):
    """L1 norm sum_i |rho_i - rho_exact(x_i)| w_i, w_i = m_i / rho_i the cell width."""
    return float(np.sum(np.abs(rho - exact_rho) * m / rho))


def l1_error(result, exact_rho):
    """:func:`l1_density_error` of a run's final state."""
    return l1_density_error(result.rho, exact_rho, result.m)


def _plot(path, title, series, profile=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncols = 2 if profile is not None else 1
    fig, axes = plt.subplots(1, ncols, figsize=(5.5 * ncols, 4.2), squeeze=False)
    ax = axes[0, 0]
    for label, (n, e) in series.items():
        ax.loglog(n, e, "o-", label=label)
    ax.set_xlabel("particles")
    ax.set_ylabel("error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    if profile is not None:
        ax = axes[0, 1]
        x, y, xe, ye, lab = profile
        ax.plot(xe, ye, "k-", lw=1, label="exact")
        ax.plot(x, y, ".", ms=3, label=lab)
        ax.set_xlabel("x")
        ax.legend(fontsize=8)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------- smooth wave
def smooth_wave(ns=(32, 64, 128, 256, 512, 1024), t_end=1.0, amplitude=1e-3, out=None):
    """Finite-amplitude simple wave (exact by characteristics), relative L2 error of u.

    Bar: second order (default scheme) fitted order >= 1.8 and every error ratio per
    doubling >= 3.5; first order fitted order in [0.8, 1.3].
    """
    runs = {"order 2 (conservative)": dict(order=2), "order 1 (conservative)": dict(order=1),
            "order 2 (pressure form)": dict(order=2, scheme="pressure")}
    res, last = {}, None
    for label, kw in runs.items():
        errs = []
        for n in ns:
            p = simple_wave(n, amplitude=amplitude)
            r = run(p, t_end, **kw)
            _, ue, _ = simple_wave_exact(p, r.x, t_end)
            errs.append(float(np.linalg.norm(r.u - ue) / np.linalg.norm(ue)))
            last = (r.x, r.u, r.x, ue, label)
        res[label] = errs
    e2, e1 = np.array(res["order 2 (conservative)"]), np.array(res["order 1 (conservative)"])
    o2, o1 = fitted_order(ns, e2), fitted_order(ns, e1)
    ratios = (e2[:-1] / e2[1:]).tolist()
    passed = bool(o2 >= 1.8 and min(ratios) >= 3.5 and 0.8 <= o1 <= 1.3
                  and fitted_order(ns, res["order 2 (pressure form)"]) >= 1.8)
    if out:
        _plot(out, "smooth wave: relative L2 error of u", {k: (ns, v) for k, v in res.items()}, last)
    return {"case": "smooth-wave", "passed": passed, "n": list(ns), "errors": e2.tolist(),
            "order": o2, "ratios": ratios, "errors_order1": e1.tolist(), "order_order1": o1,
            "errors_pressure_form": res["order 2 (pressure form)"],
            "order_pressure_form": fitted_order(ns, res["order 2 (pressure form)"]),
            "amplitude": amplitude, "t": t_end, "norm": "relative L2 of u"}


# ----------------------------------------------------------------------------- Riemann
SOD = ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.2)


def sod_diagnostics(result, ex: ExactRiemannSolver, t, x0=0.5):
    """Plateau states and overshoots of a Sod-type run (left rarefaction, right shock).

    Particles keep their material (Lagrangian), so left gas is left of the contact.
    overshoot_shock: max (rho_i - rho_4) / rho_4 over the right gas behind the shock front
    (positive: an overshoot). overshoot_contact: the largest |rho_i / rho_plateau - 1| over
    particles in the two plateaus next to the contact (rarefaction tail to shock, less two
    cell widths at the shock), signed.
    """
    s = ex.wave_speeds()
    x_tail, x_c, x_s = (x0 + s[k] * t for k in ("left_tail", "contact", "right_shock"))
    x, rho, u, P = result.x, result.rho, result.u, result.P
    w = result.m / rho
    left_gas = np.asarray(result.problem.state.x) < x0
    r3, r4 = ex.rho_star_left, ex.rho_star_right
    behind = (~left_gas) & (x < x_s + 2 * w)
    osh = float(np.max((rho[behind] - r4) / r4))
    zone3 = left_gas & (x > x_tail + 2 * w)
    zone4 = (~left_gas) & (x < x_s - 2 * w)
    dev = np.concatenate([rho[zone3] / r3 - 1, rho[zone4] / r4 - 1])

    def mid(a, b):
        return (x > a + 0.2 * (b - a)) & (x < b - 0.2 * (b - a))

    plate = {}
    for name, (a, b), ref in (("3", (x_tail, x_c), (r3, ex.u_star, ex.p_star)),
                              ("4", (x_c, x_s), (r4, ex.u_star, ex.p_star))):
        sel = mid(a, b)
        for q, arr, rv in (("rho", rho, ref[0]), ("u", u, ref[1]), ("P", P, ref[2])):
            plate[f"{q}{name}"] = float(np.mean(arr[sel]))
            plate[f"{q}{name}_rel_error"] = float(np.mean(arr[sel]) / rv - 1)
    return {"overshoot_shock": osh, "overshoot_contact": float(max(dev.max(), 0.0)),
            "undershoot_contact": float(min(dev.min(), 0.0)), "plateau": plate}


def riemann_study(left, right, t_end, ns, gamma=1.4, boundary=("wall", "wall"), **kw):
    ex = ExactRiemannSolver(Side(*left, gamma=gamma), Side(*right, gamma=gamma))
    errs, results = [], []
    for n in ns:
        p = riemann_problem(left, right, gamma=gamma, n=n, boundary=boundary)
        r = run(p, t_end, **kw)
        rho_e, _, _ = ex.solution(r.x, t_end, 0.5)
        errs.append(l1_error(r, rho_e))
        results.append(r)
    return ex, errs, results


SOD_VARIANTS = {"default": {}, "vanleer": dict(limiter="vanleer"), "no limiter": dict(limiter="none"),
                "order 1": dict(order=1), "pressure form": dict(scheme="pressure")}


def sod(ns=(100, 200, 400, 800), out=None, variants=tuple(SOD_VARIANTS)):
    """Sod at t = 0.2: L1 density error with and without the limiter, both schemes.

    Bar (default scheme: conservative, order 2, limiter "extremum"): fitted order >= 0.8
    from 100 to 800 particles, plateau states within 1% of exact at the finest n, shock
    and contact overshoot <= 5%. ``variants``: the names of SOD_VARIANTS to run besides
    the default (all of them unless given).
    """
    left, right, t = SOD
    unknown = [v for v in variants if v not in SOD_VARIANTS]
    if unknown:
        raise ValueError(f"unknown Sod variant(s) {unknown}; valid: {', '.join(SOD_VARIANTS)}")
    out_d, keep = {}, None
    for label in dict.fromkeys(("default", *variants)):
        kw = SOD_VARIANTS[label]
        ex, errs, results = riemann_study(left, right, t, ns, **kw)
        try:
            diag = sod_diagnostics(results[-1], ex, t)
        except ValueError:
            diag = {}
        out_d[label] = {"errors": errs, "order": fitted_order(ns, errs), **diag}
        if label == "default":
            keep = results[-1]
    d = out_d["default"]
    worst_plateau = max(abs(v) for k, v in d["plateau"].items() if k.endswith("rel_error"))
    passed = bool(d["order"] >= 0.8 and worst_plateau <= 0.01 and d["overshoot_shock"] <= 0.05
                  and d["overshoot_contact"] <= 0.05)
    if out:
        xe = np.linspace(0, 1, 2001)
        _plot(out, "Sod t=0.2: L1 density error", {k: (ns, v["errors"]) for k, v in out_d.items()},
              (keep.x, keep.rho, xe, ex.solution(xe, t, 0.5)[0], f"default, n={ns[-1]}"))
    return {"case": "sod", "passed": passed, "n": list(ns), "errors": d["errors"], "order": d["order"],
            "overshoot_shock": d["overshoot_shock"], "overshoot_contact": d["overshoot_contact"],
            "undershoot_contact": d["undershoot_contact"],
            "plateau_worst_rel_error": worst_plateau, "variants": out_d,
            "pyclaw_reference": {"n": [100, 200, 400, 800], "errors": [4.1e-3, 2.1e-3, 1.13e-3, 6.4e-4]}}


def _strong(case, left, right, t_end, ns, out):
    ex, errs, results = riemann_study(left, right, t_end, ns, boundary=("outflow", "outflow"))
    finite = all(np.all(np.isfinite(r.P)) and np.all(np.isfinite(r.rho)) for r in results)
    minP = float(min(r.P.min() for r in results))
    minV = float(min((1 / r.rho).min() for r in results))
    o = fitted_order(ns, errs)
    passed = bool(finite and minP >= 0 and minV > 0 and o > 0.5)
    if out:
        r = results[-1]
        xe = np.linspace(0, 1, 2001)
        _plot(out, f"{case}: L1 density error", {"default": (ns, errs)},
              (r.x, r.rho, xe, ex.solution(xe, t_end, 0.5)[0], f"n={ns[-1]}"))
    return {"case": case, "passed": passed, "n": list(ns), "errors": errs, "order": o,
            "min_P": minP, "min_V": minV, "fallback_particle_steps":
            [r.fallback["particle_steps_below_order"] for r in results],
            "energy_rel_change": [r.conservation["energy_rel_change"] for r in results]}


def toro_123(ns=(100, 200, 400, 800), out=None):
    """Toro test 2 (1-2-3, near vacuum), t = 0.15, transmissive ends.

    Bar: finite, P >= 0, V > 0 at every resolution, L1 density error converging (order > 0.5).
    """
    return _strong("toro-123", (1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 0.15, ns, out)


def toro_strong(ns=(100, 200, 400, 800), out=None):
    """Toro test 3 (pressure ratio 1e5), t = 0.012, transmissive ends. Bar as toro-123."""
    return _strong("toro-strong", (1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 0.012, ns, out)


def outer_shell_exact(rho0, P0, gamma, m, t, x_front0):
    """Exact centre of mass and mean velocity of the outermost mass m of a gas at rest
    (rho0, P0) expanding into vacuum, at time t (the fan of Toro sec. 4.6, x_front0 the
    initial surface). A Lagrangian particle of mass m is compared with these: the edge of
    a finite-mass particle cannot reach the front, whose mass is zero, and the velocity
    deficit of the outer shell only falls like m^((gamma-1)/(gamma+1)).
    """
    c0 = np.sqrt(gamma * P0 / rho0)
    xi_max = 2 * c0 / (gamma - 1)
    xi = np.linspace(-c0, xi_max, 200001)
    c = 2 / (gamma + 1) * c0 - (gamma - 1) / (gamma + 1) * xi
    rho = rho0 * np.clip(c / c0, 0, None) ** (2 / (gamma - 1))
    u = 2 / (gamma + 1) * (c0 + xi)
    dm = rho * t * np.gradient(xi)
    outer = np.cumsum(dm[::-1])[::-1]  # mass beyond each point
    sel = outer <= m
    if outer[0] < m:
        raise ValueError("shell mass exceeds the fan's mass")
    mm = np.sum(dm[sel])
    return (float(x_front0 + np.sum(dm[sel] * xi[sel] * t) / mm), float(np.sum(dm[sel] * u[sel]) / mm))


def vacuum_expansion(ns=(100, 200, 400, 800), t_end=0.1, out=None):
    """Gas column (rho = 1, P = 1, gamma = 1.4) expanding into vacuum from x = 0.5.

    Reported: the speed of the outer edge of the last particle against the exact front
    speed 2c/(gamma-1); the last particle's position and velocity against the exact
    centre of mass and mean velocity of the outermost shell of the same mass
    (:func:`outer_shell_exact`); the L1 density error. Bar: mass conserved to round-off,
    energy to 1e-10 (a free end does no work), the outer particle's velocity within 5% of
    the exact shell velocity at the finest n with its error falling, the front-speed error
    falling with every doubling, and the L1 density error converging (order > 0.5).
    """
    g, rho0, P0, L = 1.4, 1.0, 1.0, 0.5
    c = np.sqrt(g * P0 / rho0)
    exact_speed = 2 * c / (g - 1)
    ex = ExactRiemannSolver(Side(rho0, 0.0, P0, gamma=g), Side(0.0, 0.0, 0.0, gamma=g))
    speeds, errs, mass, energy, last, shell_u, shell_x = [], [], [], [], None, [], []
    for n in ns:
        p = vacuum_column(rho0, 0.0, P0, gamma=g, n=n, length=L)
        r = run(p, t_end)
        front = r.x[-1] + 0.5 * r.m[-1] / r.rho[-1]
        speeds.append(float((front - L) / t_end))
        rho_e, _, _ = ex.solution(r.x, t_end, L)
        errs.append(l1_error(r, rho_e))
        mass.append(r.conservation["mass_rel_change"])
        energy.append(r.conservation["energy_rel_change"])
        xs, us = outer_shell_exact(rho0, P0, g, float(r.m[-1]), t_end, L)
        shell_u.append(float(r.u[-1] / us - 1))
        shell_x.append(float((r.x[-1] - xs) / (exact_speed * t_end)))
        last = r
    serr = [abs(s / exact_speed - 1) for s in speeds]
    falling = lambda v: all(abs(a) > abs(b) for a, b in zip(v, v[1:]))  # noqa: E731
    passed = bool(all(abs(m) < 1e-13 for m in mass) and all(abs(e) < 1e-10 for e in energy)
                  and falling(serr) and abs(shell_u[-1]) < 0.05 and falling(shell_u)
                  and fitted_order(ns, errs) > 0.5)
    if out:
        xe = np.linspace(0.0, L + 1.1 * exact_speed * t_end, 2001)
        _plot(out, "vacuum expansion", {"L1 density": (ns, errs), "front speed rel. error": (ns, serr),
                                        "outer particle u vs exact shell": (ns, np.abs(shell_u))},
              (last.x, last.rho, xe, ex.solution(xe, t_end, L)[0], f"n={ns[-1]}"))
    return {"case": "vacuum-expansion", "passed": passed, "n": list(ns), "errors": errs,
            "order": fitted_order(ns, errs), "front_speed": speeds, "front_speed_exact": exact_speed,
            "front_speed_rel_error": serr, "outer_particle_u_rel_error": shell_u,
            "outer_particle_x_error_over_front_distance": shell_x,
            "mass_rel_change": mass, "energy_rel_change": energy}


# ----------------------------------------------------------------------------- two materials
# Water (stiffened gas) against air (ideal gas): the water-air shock tube of R. Saurel and
# R. Abgrall, J. Comput. Phys. 150 (1999) 425, with the jump at x = 0.7 m and t = 229 us as
# it is usually run; SI units.
WATER_AIR = dict(left=(1000.0, 0.0, 1e9), right=(50.0, 0.0, 1e5), water=(4.4, 6e8), gamma_air=1.4,
                 x0=0.7, t=229e-6)


def two_material(ns=(200, 400, 800, 1600), out=None):
    """Water-air shock tube (stiffened gas gamma = 4.4, p_inf = 6e8 against an ideal gas
    gamma = 1.4), per-particle EOS, against the exact solution (Toro ch. 4 with a different
    stiffened gas each side, :class:`lpjax.riemann_exact.ExactRiemannSolver`).

    The interface is the edge between the last water and the first air particle (particles
    never mix). Reported: the L1 density error and its fitted order; the interface position
    error, also in widths of the narrower of its two particles; the largest relative
    deviation |P / p* - 1| over the ten particles each side of the interface (a spurious
    pressure oscillation at a material interface would show here) and, for information,
    over the whole star region less three particle widths at the rarefaction tail and the
    shock (where the corner of the fan and the shock's own ringing dominate it); mass and
    energy conservation. Bar: fitted order > 0.5, interface within 2 particle widths at
    every resolution, pressure deviation next to the interface <= 1e-2 at every resolution
    and <= 1e-3 at the finest, energy conserved to 1e-12 (no wave reaches the walls), no
    fallback to lower order needed.
    """
    c = WATER_AIR
    t, x0 = c["t"], c["x0"]
    ex = ExactRiemannSolver(Side(*c["left"], *c["water"]), Side(*c["right"], c["gamma_air"]))
    s = ex.wave_speeds()
    x_tail, x_shock, x_iface = (x0 + s[k] * t for k in ("left_tail", "right_shock", "contact"))
    errs, iface, iface_w, dev_if, dev_star, energy, fallback, last = [], [], [], [], [], [], [], None
    for n in ns:
        p = two_material_riemann(c["left"], c["right"], StiffenedGas(*c["water"]),
                                 PolytropicGas(c["gamma_air"]), n=n, x0=x0)
        r = run(p, t)
        nl = p.meta["n_left"]
        w = r.m / r.rho
        rho_e, _, _ = ex.solution(r.x, t, x0)
        errs.append(l1_error(r, rho_e))
        d = float(r.x[nl - 1] + 0.5 * w[nl - 1] - x_iface)
        iface.append(d)
        iface_w.append(abs(d) / float(min(w[nl - 1], w[nl])))
        dev = np.abs(r.P / ex.p_star - 1)
        dev_if.append(float(dev[nl - 10:nl + 10].max()))
        star = (r.x > x_tail + 3 * w) & (r.x < x_shock - 3 * w)
        dev_star.append(float(dev[star].max()))
        energy.append(r.conservation["energy_rel_change"])
        fallback.append(r.fallback["particle_steps_below_order"])
        last = r
    # plateau means at the finest n, over the middle 60% of each side of the star region
    x, water = last.x, np.arange(last.x.size) < nl
    plateau = {}
    for name, sel, ref in (("water", water, ex.rho_star_left), ("air", ~water, ex.rho_star_right)):
        a, b = (x_tail, x_iface) if name == "water" else (x_iface, x_shock)
        mid = sel & (x > a + 0.2 * (b - a)) & (x < b - 0.2 * (b - a))
        plateau[f"rho_{name}"] = float(np.mean(last.rho[mid]) / ref - 1)
        plateau[f"u_{name}"] = float(np.mean(last.u[mid]) / ex.u_star - 1)
    o = fitted_order(ns, errs)
    passed = bool(o > 0.5 and max(iface_w) <= 2.0 and max(dev_if) <= 1e-2 and dev_if[-1] <= 1e-3
                  and max(abs(e) for e in energy) < 1e-12 and not any(fallback))
    if out:
        xe = np.linspace(0, 1, 4001)
        _plot(out, "water-air shock tube: L1 density error", {"default": (ns, errs)},
              (last.x, last.rho, xe, ex.solution(xe, t, x0)[0], f"n={ns[-1]}"))
    return {"case": "two-material", "passed": passed, "n": list(ns), "errors": errs, "order": o,
            "interface_error": iface, "interface_error_in_widths": iface_w,
            "pressure_dev_interface": dev_if, "pressure_dev_star_region": dev_star,
            "energy_rel_change": energy, "fallback_particle_steps": fallback,
            "plateau_rel_error": plateau,
            "exact": {"p_star": ex.p_star, "u_star": ex.u_star, "rho_star_water": ex.rho_star_left,
                      "rho_star_air": ex.rho_star_right, "interface": x_iface},
            "t": t, "norm": "L1 of density (kg/m^2)"}


CASES = {"smooth-wave": smooth_wave, "sod": sod, "vacuum-expansion": vacuum_expansion,
         "toro-123": toro_123, "toro-strong": toro_strong, "two-material": two_material}
QUICK = {"smooth-wave": dict(ns=(32, 64, 128, 256, 512)), "sod": dict(ns=(100, 200, 400)),
         "vacuum-expansion": dict(ns=(100, 200, 400)), "toro-123": dict(ns=(100, 200, 400)),
         "toro-strong": dict(ns=(100, 200, 400)), "two-material": dict(ns=(100, 200, 400))}


def run_case(name: str, output_dir="runs/verify", quick: bool = False, options: dict | None = None) -> dict:
    """Run a case, write ``<output_dir>/<name>.png`` and ``.json``, print the JSON last.

    ``options``: keyword arguments of :func:`lpjax.solver_nd.run` (such as
    ``shock_volume``) for the 2D/3D cases that pass them on (``SOLVER_OPTION_CASES``);
    the result records them under ``solver_options``."""
    if name not in CASES:
        raise ValueError(f"unknown verification case {name!r}; valid: {', '.join(CASES)}")
    options = dict(options or {})
    if options and name not in SOLVER_OPTION_CASES:
        raise ValueError(f"verification case {name!r} takes no solver options (given: {', '.join(options)}); "
                         f"the cases that do: {', '.join(SOLVER_OPTION_CASES)}")
    precision.set_precision("float64")
    os.makedirs(output_dir, exist_ok=True)
    kw = dict(QUICK[name]) if quick else {}
    res = CASES[name](out=os.path.join(output_dir, f"{name}.png"), **kw, **options)
    if options and isinstance(res, dict):
        res["solver_options"] = options
    Path(output_dir, f"{name}.json").write_text(json.dumps(res, indent=1))
    print(json.dumps(res))
    return res


from .verify_nd import CASES_ND, QUICK_ND, SOLVER_OPTION_CASES  # noqa: E402  (2D/3D cases, same form)

CASES.update(CASES_ND)
QUICK.update(QUICK_ND)

from .apcloud.verify import CASES_AP, QUICK_AP  # noqa: E402  (AP-Cloud and PIC, same form)

CASES.update(CASES_AP)
QUICK.update(QUICK_AP)
