"""Sedov 2D with the default scheme at growing resolution: the verify case's measures, and
where the particles' volumes sit against the area they occupy (docs/verification.md,
"Sedov under refinement").

    python experiments/sedov_convergence.py                  # 41^2, 61^2, 81^2, 101^2 (about 10 minutes)
    python experiments/sedov_convergence.py --n 81 101 --tag _fine
    python experiments/sedov_convergence.py --n 81 101 --volume-closure 50 --tag _vc50

For each n it runs ``solver_nd.run(problems_nd.sedov(n), 0.5)`` (with ``--volume-closure``
the opt-in exact closure of the volume equation's areas, ``volume_closure=ITERS``), takes
``verify_nd.sedov_measures`` of the final state (the numbers ``lpjax verify sedov`` prints)
and, in annuli r / R = 0-0.5, 0.5-0.8, 0.8-0.9, 0.9-1.0, 1.0-1.1 about the blast's centre,
the particles' volumes sum m V and masses sum m over the annulus' area. A consistent
partition holds the volume ratio at 1; the exact blast's mass over area is its mean
density there. Also the particles whose volume m V has grown to ten times the initial
cell or more: their count, their volumes' sum over the box and their r / R. Writes
experiments/results/sedov_convergence{tag}.json.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import lpjax
from lpjax import problems_nd, solver_nd, verify_nd

OUT = Path(__file__).parent / "results"
BANDS = (0.0, 0.5, 0.8, 0.9, 1.0, 1.1)  # in units of R(t)
KEYS = ("rel_error", "rel_error_half_height", "front_rel_min_median_max", "peak_density", "energy_share_beyond",
        "volume_over_box", "thrown_ahead", "l1_density_exact")


def row(n: int, t_end: float = 0.5, **options) -> dict:
    prob = problems_nd.sedov(n, dim=2)
    t0 = time.perf_counter()
    res = solver_nd.run(prob, t_end, **options)
    wall = time.perf_counter() - t0
    s = res.state
    box = float(np.prod(prob.box))
    m = verify_nd.sedov_measures(s, t_end, 2, spacing=2 * 1.2 / n, box_volume=box)
    R = m["exact_radius"]
    r = np.linalg.norm(np.asarray(s.x, float) - 1.2, axis=1)
    mass = np.asarray(s.m, float)
    vol = mass * np.asarray(s.V, float)
    bands = []
    for a, b in zip(BANDS[:-1], BANDS[1:]):
        sel = (r >= a * R) & (r < b * R)
        area = np.pi * R * R * (b * b - a * a)
        bands.append({"r_over_R": [a, b], "particles": int(sel.sum()), "volume_over_area": float(vol[sel].sum() / area),
                      "mass_over_area": float(mass[sel].sum() / area)})
    big = vol > 10.0 * box / prob.state.n  # ten times the initial cell or more
    outliers = {"count": int(big.sum()), "volume_over_box": float(vol[big].sum() / box),
                "r_over_R": sorted(np.round(r[big] / R, 2).tolist())}
    return {"n": n, "particles": int(prob.state.n), "steps": res.steps, "wall_s": wall,
            **{k: m[k] for k in KEYS}, "bands": bands, "outliers": outliers}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, nargs="*", default=[41, 61, 81, 101])
    ap.add_argument("--tag", default="")
    ap.add_argument("--volume-closure", type=int, default=0, help="CG iterations (0: off, the default scheme)")
    args = ap.parse_args()
    options = {"volume_closure": args.volume_closure} if args.volume_closure else {}
    lpjax.set_precision("float64")
    rows = []
    for n in args.n:
        rows.append(row(n, **options))
        print(json.dumps(rows[-1]), flush=True)
    OUT.mkdir(exist_ok=True)
    path = OUT / f"sedov_convergence{args.tag}.json"
    path.write_text(json.dumps({"command": "python experiments/sedov_convergence.py "
                                + " ".join(["--n", *map(str, args.n)]
                                           + (["--volume-closure", str(args.volume_closure)] if options else [])
                                           + (["--tag", args.tag] if args.tag else [])),
                                "precision": "float64", "t_end": 0.5, "options": options, "rows": rows}, indent=1))
    print("wrote", path)


if __name__ == "__main__":
    main()
