"""The first-order Sedov stop at 41^2 (docs/stability.md, "What goes wrong"): the centre's
neighbour on the y axis (particle 839) passes through the shell. Prints its track and its
outer neighbours' (y, V, u_y), its search radius, its distance to 838 against their
pair reach, and the y
component of their pair face A_839,838 against the sum of |A| over 839's row.

    python experiments/sedov_crossing.py [--order 1]

Writes experiments/results/sedov_crossing_order{ORDER}.json.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import lpjax
from lpjax import neighbours, problems_nd, solver_nd, sweep
from lpjax.geometry import build, pair_area
from lpjax.pairs import STEP_SLACK, search_radius

TIMES = (0.01, 0.02, 0.03, 0.04, 0.045, 0.05, 0.06, 0.1, 0.2, 0.3)
ROW, NEXT = 839, 838  # the centre (840)'s neighbour below it, and that one's


def snapshot(st, t, box):
    x, V, u = np.asarray(st.x) - 1.2, np.asarray(st.V), np.asarray(st.u)
    r = np.asarray(search_radius(st.volume, 2, None, box=box))
    nset, K = solver_nd._allocate(st, box)
    pairs = sweep.step_pairs(st, neighbours.candidates(nset), K, box, None)
    geo = build(pairs, st.volume, search_radius(st.volume, 2, None, box=box), False, st.x, None)
    geo = geo._replace(E=st.volume[:, None, None] * geo.Ginv)
    A = np.asarray(pair_area(pairs, geo, 1)) * np.asarray(pairs.mask)
    slot = np.flatnonzero((np.asarray(pairs.j)[ROW] == NEXT) & np.asarray(pairs.mask)[ROW])
    return {"t": float(t), "track": {str(k): {"y": float(x[k, 1]), "V": float(V[k]), "u_y": float(u[k, 1])}
                                     for k in (837, 838, 839, 840)},
            "distance": float(np.linalg.norm(x[ROW] - x[NEXT])),
            "radius": float(r[ROW]), "pair_reach": float(STEP_SLACK * min(r[ROW], r[NEXT])),
            "face_y": float(A[ROW, slot[0]]) if slot.size else None,
            "faces_abs_sum": float(np.abs(A[ROW]).sum())}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--order", type=int, default=1, choices=(1, 2))
    args = ap.parse_args()
    lpjax.set_precision("float64")
    prob = problems_nd.sedov(41)
    res = solver_nd.run(prob, TIMES[-1], order=args.order, output_times=TIMES,
                        on_output=lambda st, t, k: snapshot(st, t, prob.box))
    for s in res.snapshots:
        tr = " ".join(f"{k}: y={v['y']:.3f} V={v['V']:.3g} u_y={v['u_y']:.3f}" for k, v in s["track"].items())
        face = "no pair" if s["face_y"] is None else f"{s['face_y']:.3e}"
        print(f"t {s['t']:.3f}  {tr}  d={s['distance']:.4f} r={s['radius']:.3f} reach={s['pair_reach']:.3f} "
              f"A_y={face} sum|A|={s['faces_abs_sum']:.3f}")
    out = Path(__file__).parent / "results" / f"sedov_crossing_order{args.order}.json"
    out.write_text(json.dumps(res.snapshots, indent=1))


if __name__ == "__main__":
    main()
