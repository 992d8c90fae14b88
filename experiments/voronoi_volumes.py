"""The particles' volumes m V against the areas of their Voronoi cells, for Noh and
Sedov in 2D (docs/verification.md, "The volumes against the particles' Voronoi cells").

    python experiments/voronoi_volumes.py                      # Noh n = 24, Sedov 81^2 (about 8 minutes)
    python experiments/voronoi_volumes.py --noh 24 40 --sedov 41 81 --tag _more

The 2D volume equation moves V with the pair faces (lpjax.sweep), and nothing ties V to
where the particles are. The Voronoi cells of the particles' positions tile the plane
(the periodic box, for Sedov: its cells are taken from the positions tiled 3 x 3), so a
cell's area is the room a particle occupies, and m / area its density from the
positions alone. Each case runs with the default scheme and with the opt-in
``volume_closure=50``; the bars' densities read 1 / V.

Noh (t = 0.6, exact post-shock density 16): on the bar's annulus 0.08 < r < 0.16, the
median of 1 / V (the bar's measure), the median of m / area, the sum of m V over the sum
of the areas, and the annulus' mass over its area. Only the cells of particles at r < 0.3
are built (the gas ends at r = 0.4 by then, and the outermost cells are unbounded).

Sedov (t = 0.5): in annuli of r / R, sum m V over the sum of the areas and the median of
their ratio; the sum of the areas over the box (1 by construction) against sum m V over
the box; and the particles whose m V is ten times the initial cell or more: m V and
area summed over the box. Writes experiments/results/voronoi_volumes{tag}.json.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, Voronoi

import lpjax
from lpjax import exact_nd, problems_nd, solver_nd, verify_nd

OUT = Path(__file__).parent / "results"
OPTIONS = {"default": {}, "volume_closure=50": {"volume_closure": 50}}
SEDOV_BANDS = (0.0, 0.5, 0.8, 0.9, 1.0, 1.1, 2.0)  # in units of R(t)


def cell_areas(points, which):
    """Areas of the Voronoi cells of ``points`` (M, 2) with indices ``which``."""
    vor = Voronoi(points)
    out = np.empty(len(which))
    for k, i in enumerate(which):
        region = vor.regions[vor.point_region[i]]
        if -1 in region or not region:
            raise ValueError(f"the Voronoi cell of point {i} is unbounded")
        out[k] = ConvexHull(vor.vertices[region]).volume
    return out


def noh(n: int, options: dict) -> dict:
    prob = problems_nd.noh(n)
    t0 = time.perf_counter()
    res = solver_nd.run(prob, 0.6, **options)
    st = res.state
    x, V, m = np.asarray(st.x, float), np.asarray(st.V, float), np.asarray(st.m, float)
    r = np.linalg.norm(x, axis=1)
    inner = np.flatnonzero(r < 0.3)  # the gas ends at r = 0.4 at t = 0.6: the outermost cells are unbounded
    area = cell_areas(x, inner)
    ri, Vi, mi = r[inner], V[inner], m[inner]
    lo, hi = verify_nd.NOH_PLATEAU  # the bar's annulus
    band = (ri > lo) & (ri < hi)
    return {"n": n, "options": options, "steps": res.steps, "wall_s": time.perf_counter() - t0,
            "median_inverse_V": float(np.median(1.0 / Vi[band])),
            "median_m_over_area": float(np.median(mi[band] / area[band])),
            "sum_mV_over_sum_area": float(np.sum(mi[band] * Vi[band]) / np.sum(area[band])),
            "mass_over_annulus_area": float(np.sum(mi[band]) / (np.pi * (hi ** 2 - lo ** 2)))}


def sedov(n: int, options: dict) -> dict:
    prob = problems_nd.sedov(n, dim=2)
    L = float(prob.box[0])
    t0 = time.perf_counter()
    res = solver_nd.run(prob, 0.5, **options)
    st = res.state
    x, V, m = np.asarray(st.x, float), np.asarray(st.V, float), np.asarray(st.m, float)
    N = len(x)
    shifts = np.array([[i, j] for i in (-1, 0, 1) for j in (-1, 0, 1)], float) * L
    tiled = np.concatenate([x + s for s in shifts])
    area = cell_areas(tiled, 4 * N + np.arange(N))  # the copy at shift (0, 0)
    vol = m * V
    R = float(exact_nd.sedov_shock_radius(0.5, 1.0, 1.0, 1.4, 2))
    r = np.linalg.norm(x - L / 2, axis=1) / R
    bands = []
    for lo, hi in zip(SEDOV_BANDS[:-1], SEDOV_BANDS[1:]):
        s = (r >= lo) & (r < hi)
        bands.append({"r_over_R": [lo, hi], "particles": int(s.sum()),
                      "sum_mV_over_sum_area": float(vol[s].sum() / area[s].sum()),
                      "median_mV_over_area": float(np.median(vol[s] / area[s]))})
    big = vol >= 10.0 * (L / n) ** 2
    return {"n": n, "options": options, "steps": res.steps, "wall_s": time.perf_counter() - t0,
            "sum_area_over_box": float(area.sum() / L ** 2), "sum_mV_over_box": float(vol.sum() / L ** 2),
            "bands": bands, "outliers": {"count": int(big.sum()), "mV_over_box": float(vol[big].sum() / L ** 2),
                                         "area_over_box": float(area[big].sum() / L ** 2)}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noh", type=int, nargs="*", default=[24], help="Noh sizes (particles per unit length)")
    ap.add_argument("--sedov", type=int, nargs="*", default=[81], help="Sedov sizes (odd n, n^2 particles)")
    ap.add_argument("--precision", default="float64")
    ap.add_argument("--tag", default="")
    args = ap.parse_args()
    lpjax.set_precision(args.precision)
    rows = []
    for n in args.noh:
        for name, opts in OPTIONS.items():
            rows.append({"case": "noh", "scheme": name, **noh(n, opts)})
            print(json.dumps(rows[-1]), flush=True)
    for n in args.sedov:
        for name, opts in OPTIONS.items():
            rows.append({"case": "sedov", "scheme": name, **sedov(n, opts)})
            print(json.dumps(rows[-1]), flush=True)
    OUT.mkdir(exist_ok=True)
    path = OUT / f"voronoi_volumes{args.tag}.json"
    path.write_text(json.dumps({"command": "python experiments/voronoi_volumes.py " + " ".join(
        [f"--noh {' '.join(map(str, args.noh))}", f"--sedov {' '.join(map(str, args.sedov))}"]
        + ([f"--tag {args.tag}"] if args.tag else [])), "precision": args.precision,
        "date": time.strftime("%Y-%m-%d"), "rows": rows}, indent=1))
    print("wrote", path)


if __name__ == "__main__":
    main()
