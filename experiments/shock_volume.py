"""Noh, 2D Sod and Sedov with the volume projected onto the configuration at pressure
jumps (lpjax.shock_volume; docs/verification.md, "The volume at a shock").

    python experiments/shock_volume.py                 # ratios off, 1.5, 3, 10 at the quick sizes
    python experiments/shock_volume.py --ratios 3 --full   # also Noh n = 40 and Sedov 61^2, 81^2, 21^3

Runs lpjax.verify_nd.noh, sod_2d and sedov with ``shock_volume=ratio`` (None: the default
scheme) one after the other, prints each row and writes
experiments/results/shock_volume.json (shock_volume_full.json with --full).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import lpjax
from lpjax import verify_nd

OUT = Path(__file__).parent / "results"
KEYS = ("post_shock_density", "centre_density", "x", "diagonal", "rel_error", "rel_error_half_height",
        "energy_share_beyond", "volume_over_box", "peak_density", "front_rel_min_median_max", "thrown_ahead",
        "energy_rel_drift", "steps", "wall_s")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ratios", nargs="*", default=["off", "1.5", "3", "10"])
    ap.add_argument("--full", action="store_true")
    args = ap.parse_args()
    lpjax.set_precision("float64")
    cases = [("noh", {"n": 24}), ("sod_2d", {"n": 50}), ("sedov", {"n": 41})]
    if args.full:
        cases += [("noh", {"n": 40}), ("sedov", {"n": 61}), ("sedov", {"n": 81}), ("sedov", {"n": 21, "dim": 3})]
    rows = []
    for ratio in args.ratios:
        sv = None if ratio == "off" else float(ratio)
        for case, kw in cases:
            t0 = time.perf_counter()
            try:
                res = getattr(verify_nd, case)(**kw, shock_volume=sv)
                row = {k: res[k] for k in KEYS if k in res}
            except lpjax.errors.LPError as e:  # a run that stops says where
                row = {"stopped": str(e)}
            rows.append({"case": case, **kw, "shock_volume": sv, **row, "total_s": time.perf_counter() - t0})
            print(json.dumps(rows[-1], default=float), flush=True)
    OUT.mkdir(exist_ok=True)
    name = "shock_volume_full.json" if args.full else "shock_volume.json"
    (OUT / name).write_text(json.dumps({"date": time.strftime("%Y-%m-%d"), "rows": rows}, indent=1, default=float))


if __name__ == "__main__":
    main()
