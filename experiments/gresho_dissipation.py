"""What brakes the Gresho vortex: the pair Riemann problem's dissipation and the closure
(and the Yee vortex over a longer run, ``--yee``).

Runs the Gresho-Chan vortex (gamma 5/3, P0 = 5, periodic unit square; lpjax.problems_nd)
with LP order 2 under variants of ``solver_nd.run``: the default (``dissipation="axis"``,
20 closure sweeps), ``dissipation="normal"`` (lpjax.sweep.normal_jump), and each with the
closure off. For each it records the L1 error of v_phi over the particles
(lpjax.verify_nd.gresho_error), the total angular momentum about the centre against its
initial value (the exact flow keeps it; pressure forces of an axisymmetric flow exert no
torque), the binned v_phi profile, the relative spread of the volumes (the exact density
is uniform) and the wall time. Diagnostic runs (short times, other P0 and CFL, central
fluxes) come from ``--probe``.

    python experiments/gresho_dissipation.py                 # the table (about 8 min, one core)
    python experiments/gresho_dissipation.py --probe         # P0, CFL and central-flux probes
    python experiments/gresho_dissipation.py --yee           # the Yee vortex to t = 5 (about 2 min)
    python experiments/gresho_dissipation.py --best128       # normal, closure off at 128^2, t = 1 (11 min)
    python experiments/gresho_dissipation.py --shocks        # 2D Sod (n = 50), Sedov 41^2, Noh 24, normal (8 min)

Results: experiments/results/gresho_dissipation.json (docs/verification.md, **gresho**).
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

import lpjax
from lpjax import exact_nd, problems_nd, solver_nd
from lpjax.verify_nd import gresho_angular_momentum, gresho_error, gresho_vphi, yee_errors

VARIANTS = {"default": {}, "normal": {"dissipation": "normal"}, "closure-off": {"closure": 0},
            "normal, closure-off": {"dissipation": "normal", "closure": 0}}


def one(n, t, P0=5.0, **kw):
    prob = problems_nd.gresho_vortex(n, P0=P0)
    w0 = time.perf_counter()
    res = solver_nd.run(prob, t, **kw)
    s = res.state
    r, vphi = gresho_vphi(s)
    exact, _ = exact_nd.gresho_state(r)
    k = np.digitize(r, np.arange(0.0, 0.55, 0.05))
    V = np.asarray(s.volume, float)
    return {"n": n, "t": t, "P0": P0, "options": {k_: v for k_, v in kw.items()},
            "l1_vphi": float(gresho_error(s)), "steps": int(res.steps),
            "angular_momentum_ratio": gresho_angular_momentum(s) / gresho_angular_momentum(prob.state),
            "volume_spread": float(V.std() / V.mean()), "total_volume": float(V.sum()),
            "energy_rel_drift": float(res.conservation["energy_rel_drift"]),
            "profile_r": [round(0.05 * b - 0.025, 3) for b in range(1, 11)],
            "profile_vphi": [float(vphi[k == b].mean()) for b in range(1, 11)],
            "profile_exact": [float(exact[k == b].mean()) for b in range(1, 11)],
            "wall_s": time.perf_counter() - w0}


def yee(n, t, **kw):
    """L1 density and velocity errors of the Yee vortex (lpjax.verify_nd.yee's norms)."""
    w0 = time.perf_counter()
    res = solver_nd.run(problems_nd.yee_vortex(n), t, **kw)
    e_rho, e_u = yee_errors(res.state)
    return {"case": "yee", "n": n, "t": t, "options": dict(kw), "steps": int(res.steps),
            "l1_density": e_rho, "l1_velocity": e_u, "wall_s": time.perf_counter() - w0}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--probe", action="store_true", help="P0, CFL and central-flux probes at t = 0.05")
    ap.add_argument("--shocks", action="store_true",
                    help="the quick 2D Sod, Sedov and Noh verification cases with dissipation='normal'")
    ap.add_argument("--best128", action="store_true", help="normal dissipation, closure off, 128^2, t = 1")
    ap.add_argument("--yee", action="store_true", help="the Yee vortex to t = 5 under the same variants")
    ap.add_argument("--out", default="experiments/results/gresho_dissipation.json")
    a = ap.parse_args()
    lpjax.set_precision("float64")
    path = Path(a.out)
    data = json.loads(path.read_text()) if path.exists() else {}
    rows = []
    if a.shocks:
        from lpjax import verify_nd
        for case in (verify_nd.sod_2d(n=50, dissipation="normal"), verify_nd.sedov(n=41, dissipation="normal"),
                     verify_nd.noh(n=24, dissipation="normal")):
            case.pop("diagnostics", None)
            rows.append(case)
            print(json.dumps(case, default=str), flush=True)
        data["shocks_normal"] = {"rows": rows, "machine": platform.machine(), "date": time.strftime("%Y-%m-%d %H:%M")}
        path.write_text(json.dumps(data, indent=1, default=str))
        return
    if a.best128:
        r = {"variant": "normal, closure-off", **one(128, 1.0, dissipation="normal", closure=0)}
        print(json.dumps({k: r[k] for k in ("n", "t", "options", "l1_vphi", "angular_momentum_ratio")}), flush=True)
        data["best_128"] = {"rows": [r], "machine": platform.machine(), "date": time.strftime("%Y-%m-%d %H:%M")}
        path.write_text(json.dumps(data, indent=1))
        return
    if a.yee:
        for name, kw in VARIANTS.items():
            for n in (32, 64):
                rows.append({"variant": name, **yee(n, 5.0, **kw)})
        for r in rows:
            print(json.dumps(r), flush=True)
        data["yee"] = {"rows": rows, "machine": platform.machine(), "date": time.strftime("%Y-%m-%d %H:%M")}
        path.write_text(json.dumps(data, indent=1))
        return
    if a.probe:
        for n in (16, 32, 64):
            for P0 in (5.0, 50.0):
                rows.append(one(n, 0.05, P0))
        for cfl in (0.1, 0.2, 0.8):
            rows.append(one(32, 0.05, cfl=cfl))
        rows.append(one(32, 0.05, upwind=False))
        rows.append(one(32, 0.05, dissipation="normal"))
    else:
        for n, t in ((32, 0.5), (32, 1.0), (64, 1.0)):
            for name, kw in VARIANTS.items():
                rows.append({"variant": name, **one(n, t, **kw)})
    for r in rows:
        print(json.dumps({k: r[k] for k in ("variant", "n", "t", "P0", "options", "l1_vphi", "angular_momentum_ratio",
                                            "volume_spread", "steps") if k in r}), flush=True)
    data["probe" if a.probe else "table"] = {"rows": rows, "machine": platform.machine(),
                                              "date": time.strftime("%Y-%m-%d %H:%M")}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1))


if __name__ == "__main__":
    main()
