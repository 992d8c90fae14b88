"""The volume equation with exactly closed areas (solver_nd.run(volume_closure=k)) against
the default, on the 2D shock cases: the stream collision's star state and total volume,
where Noh's volumes go, and Yee, Sod-2D and Sedov at their quick sizes.

    python experiments/volume_closure.py [--k 50] [--out experiments/results/volume_closure.json]

About 25 minutes on the project's 2-core machine. The table and findings are in
docs/verification.md ("The volume equation closed exactly")."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import lpjax
from lpjax import problems_nd, solver_nd, verify_nd
from lpjax.errors import LPError


def collision(k, n=40, rows=10):
    prob = problems_nd.stream_collision(n, rows=rows)
    box = 2.0 * rows / n
    res = solver_nd.run(prob, 0.15, volume_closure=k)
    x, rho, P = (np.asarray(a) for a in (res.state.x[:, 0], res.state.rho, res.state.P))
    sel = np.abs(x - 1.0) < 0.15
    return {"n": n, "rows": rows, "star_rho": float(np.median(rho[sel])), "star_P": float(np.median(P[sel])),
            "exact": [1.5759, 5.7337], "volume_over_box": float(np.sum(np.asarray(res.state.volume))) / box,
            "wall_s": res.wall_time}


def noh_budget(k, n=24):
    """Mass per area (the configuration's density) against sum m V per area (the volumes')."""
    res = solver_nd.run(problems_nd.noh(n), 0.6, volume_closure=k)
    s = res.state
    x = np.asarray(s.x)
    r = np.linalg.norm(x, axis=1)
    ur = np.sum(np.asarray(s.u) * x, 1) / np.where(r > 0, r, 1)
    m, vol, P = np.asarray(s.m), np.asarray(s.volume), np.asarray(s.P)
    bins = []
    for lo, hi in ((0.0, 0.1), (0.1, 0.2), (0.2, 0.25), (0.25, 0.35)):
        sel = (r >= lo) & (r < hi)
        area = np.pi * (hi ** 2 - lo ** 2)
        bins.append({"r": [lo, hi], "particles": int(sel.sum()), "mass_per_area": float(m[sel].sum() / area),
                     "volume_per_area": float(vol[sel].sum() / area), "mean_u_r": float(ur[sel].mean()),
                     "mean_P": float(P[sel].mean())})
    return {"n": n, "post_shock_density": verify_nd.noh_post_shock_density(s),
            "centre_density": float(np.asarray(s.rho)[r < 0.04].mean()), "max_pairs": res.diagnostics["max_pairs"],
            "bins": bins, "exact": {"density": 16.0, "P": 16.0 / 3.0}, "wall_s": res.wall_time}


def quick_case(name, k):
    solver_nd.run.__kwdefaults__["volume_closure"] = k  # the verify cases call run() plainly
    try:
        res = verify_nd.CASES_ND[name](**verify_nd.QUICK_ND[name])
        res.pop("diagnostics", None)
        return res
    except LPError as exc:
        return {"case": name, "stopped": str(exc)}
    finally:
        solver_nd.run.__kwdefaults__["volume_closure"] = 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k", type=int, default=50, help="conjugate-gradient iterations of the option")
    ap.add_argument("--out", default="experiments/results/volume_closure.json")
    args = ap.parse_args(argv)
    lpjax.set_precision("float64")
    out = {"date": time.strftime("%Y-%m-%d"), "k": args.k, "rows": {}}
    for label, k in (("default", 0), (f"volume_closure={args.k}", args.k)):
        row = out["rows"][label] = {}
        row["collision"] = collision(k)
        row["noh"] = noh_budget(k)
        for name in ("yee", "sod-2d", "sedov"):
            row[name] = quick_case(name, k)
        print(label, json.dumps(row)[:2000], file=sys.stderr, flush=True)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
