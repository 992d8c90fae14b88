"""The pair radius R_ij: min(r_i, r_j) (the default until 2026-12-24) against max(r_i, r_j)
and the larger capped at c times the smaller (c = 2 the default since,
``solver_nd.run(pair_radius="min", "max" or c)``; docs/verification.md, "The pair radius
at a shock").

    python experiments/pair_radius.py            # Noh 24, Sod 2D 50, the stream collision, Yee 32/64,
                                                 # Sedov 41 and 61 (periodic), min and max
    python experiments/pair_radius.py --full     # also Noh 40 and Sod 2D 100
    python experiments/pair_radius.py --rules 2 3 --out pair_radius_caps.json   # caps 2 and 3
    python experiments/pair_radius.py --cases sedov --rules min 2 --out pair_radius_sedov.json

Runs each case with each rule one after the other, prints each row and writes
experiments/results/pair_radius.json (pair_radius_full.json with --full; --out names
another) after every row. A run that stops or is refused records the message. Under "max"
a Sedov blast's hot centre pairs with every particle within its radius (K of several
hundred): the periodic 41^2 blast ran 30 minutes on 2026-12-24 and was stopped.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np

import lpjax
from lpjax import problems_nd, solver_nd, verify_nd

OUT = Path(__file__).parent / "results"
KEYS = ("post_shock_density", "centre_density", "x", "diagonal", "l1_density", "l1_velocity", "order_density",
        "order_velocity", "rel_error", "rel_error_half_height", "peak_density", "energy_share_beyond", "volume_over_box",
        "front_rel_min_median_max", "thrown_ahead", "energy_rel_drift", "steps", "K", "max_wide", "wall_s")
STAR = 1.5759  # the exact star density of problems_nd.stream_collision (tests/test_sweep.py)


def collision(pair_radius, n=20, rows=16, t_end=0.15):
    """Two streams colliding in a periodic strip (16 rows: with 8, as in tests/test_sweep.py,
    the strip is under three cells of the larger radius high): the star density (median over
    |x - 1| < 0.15) against the exact 1.5759, and the particles' volumes over the box's."""
    prob = problems_nd.stream_collision(n, rows=rows)
    res = solver_nd.run(prob, t_end, pair_radius=pair_radius)
    x = np.asarray(res.state.x[:, 0])
    star = float(np.median(np.asarray(res.state.rho)[np.abs(x - 1.0) < 0.15]))
    return {"star_density": star, "exact": STAR, "rel_error": star / STAR - 1,
            "volume_over_box": float(jnp.sum(res.state.volume)) / (2.0 * rows / n), "steps": res.steps,
            "energy_rel_drift": res.conservation["energy_rel_drift"], "wall_s": res.wall_time}


def sedov_free(pair_radius, n=41, t_end=0.5):
    """Sedov's blast of :func:`lpjax.verify_nd.sedov` with the periodic box taken away: the
    same lattice in free space, a free surface outside (cold gas, P0 = 1e-6, at rest: it
    has not moved by t = 0.5). A larger radius can be refused in the periodic box (the centre
    outgrows a third of it), not here. Volumes over the lattice's box."""
    per = problems_nd.sedov(n)
    prob = solver_nd.ProblemND(per.state, per.eos, None, "sedov-free", surfaces=True, meta=per.meta)
    res = solver_nd.run(prob, t_end, pair_radius=pair_radius)
    m = verify_nd.sedov_measures(res.state, t_end, 2, spacing=2 * 1.2 / n, box_volume=float(np.prod(per.box)))
    return {**m, "steps": res.steps, "energy_rel_drift": res.conservation["energy_rel_drift"],
            "wall_s": res.wall_time, "K": res.diagnostics["K"], "max_wide": res.diagnostics["max_wide"]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rules", nargs="*", default=["min", "max"])
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--out", help="the JSON's name in experiments/results")
    ap.add_argument("--cases", nargs="*", help="only these cases (noh, sod_2d, collision, yee, sedov, sedov_free)")
    args = ap.parse_args()
    rules = [r if r in ("min", "max") else float(r) for r in args.rules]
    lpjax.set_precision("float64")
    cases = [("noh", {"n": 24}), ("sod_2d", {"n": 50}), ("collision", {}), ("yee", {"ns": (32, 64)}),
             ("sedov", {"n": 41}), ("sedov", {"n": 61})]
    if args.full:
        cases += [("noh", {"n": 40}), ("sod_2d", {"n": 100})]
    if args.cases:  # sedov_free runs only when asked for
        cases = [c for c in cases + [("sedov_free", {"n": 41})] if c[0] in args.cases]
    OUT.mkdir(exist_ok=True)
    path = OUT / (args.out or ("pair_radius_full.json" if args.full else "pair_radius.json"))
    rows = []
    for case, kw in cases:
        for rule in rules:
            t0 = time.perf_counter()
            fn = {"collision": collision, "sedov_free": sedov_free}.get(case) or getattr(verify_nd, case)
            try:
                res = fn(**kw, pair_radius=rule)
                row = {k: res[k] for k in KEYS if k in res} | ({"star_density": res["star_density"]}
                                                               if case == "collision" else {})
                if "diagnostics" in res:
                    row |= {"K": res["diagnostics"]["K"], "max_wide": res["diagnostics"]["max_wide"]}
            except (lpjax.errors.LPError, ValueError) as e:  # a run that stops or is refused says why
                row = {"stopped": str(e)}
            rows.append({"case": case, **kw, "pair_radius": rule, **row, "total_s": time.perf_counter() - t0})
            print(json.dumps(rows[-1], default=float), flush=True)
            path.write_text(json.dumps({"date": time.strftime("%Y-%m-%d"), "rows": rows}, indent=1, default=float))


if __name__ == "__main__":
    main()
