"""Mercury jet: disruption velocities along the two transverse axes against pulse
intensity, at the quick and finer resolutions (docs/applications.md).

    python experiments/jet_study.py        # writes experiments/results/jet_study.json and .png
    python experiments/jet_study.py --convergence [--ns 16 32 48 64 96]
        # 1e13 protons only, against resolution: experiments/results/jet_convergence.json
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import lpjax
from lpjax import scene_jet, scene_nd, solver_nd
from lpjax.scene1d import CONFIG_DIR

OUT = Path(__file__).parent / "results"
INTENSITIES = (2.5e12, 5e12, 1e13, 2e13, 3e13)


def one(n, protons, t_end=4e-5):
    cfg = scene_nd.load_case(CONFIG_DIR / "mercury-jet.yaml",
                             [f"scene.n={n}", f"beam.protons_per_pulse={protons}"])
    prob = scene_nd.build_problem(cfg)
    t0 = time.perf_counter()
    res = solver_nd.run(prob, t_end)
    d = scene_jet.disruption(res.state)
    return {"n": n, "particles": int(prob.state.n), "protons_per_pulse": protons,
            "peak_deposition_J_per_g": prob.meta["peak_deposition_J_per_g"],
            "v_x": d["v_x"], "v_y": d["v_y"], "steps": res.steps, "wall_s": time.perf_counter() - t0,
            "energy_rel_drift": res.conservation["energy_rel_drift"]}


def convergence(ns):
    """v_x, v_y at 1e13 protons and 40 us against particles across the diameter."""
    rows = []
    for n in ns:
        rows.append(one(n, 1e13))
        print(json.dumps(rows[-1]), flush=True)
    OUT.mkdir(exist_ok=True)
    (OUT / "jet_convergence.json").write_text(json.dumps(rows, indent=1))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--convergence", action="store_true", help="1e13 protons against resolution only")
    ap.add_argument("--ns", type=int, nargs="+", default=[16, 32, 48, 64, 96])
    args = ap.parse_args()
    lpjax.set_precision("float64")
    if args.convergence:
        return convergence(args.ns)
    rows = []
    for n in (16, 32):
        for p in INTENSITIES:
            rows.append(one(n, p))
            print(json.dumps(rows[-1]), flush=True)
    rows.append(one(48, 1e13))
    print(json.dumps(rows[-1]), flush=True)
    OUT.mkdir(exist_ok=True)
    (OUT / "jet_study.json").write_text(json.dumps(rows, indent=1))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for n, mk in ((16, "o"), (32, "s")):
        r = [x for x in rows if x["n"] == n]
        I = [x["protons_per_pulse"] for x in r]
        ax.plot(I, [x["v_x"] for x in r], mk + "-", color="tab:blue", label=f"v_x, n = {n}")
        ax.plot(I, [x["v_y"] for x in r], mk + "--", color="tab:red", label=f"v_y, n = {n}")
    ax.axhspan(10, 50, color="0.92", label="MERIT 10-50 m/s")
    ax.set_xlabel("protons per pulse")
    ax.set_ylabel("disruption velocity at 40 us (m/s)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "jet_study.png", dpi=120)


if __name__ == "__main__":
    main()
