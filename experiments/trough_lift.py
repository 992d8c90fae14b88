"""The powder trough over the experiment's time scale (issue 4): lift height against time
to 100 ms, for a flat and two perturbed initial surfaces, and a resolution check.

    python experiments/trough_lift.py [--t 0.1] [--t-fine 0.03]

Runs configs/powder-trough.yaml (the quick scene's beam and powder) at 10 particles across
the depth to ``--t`` for a flat bed, a cosine of wavelength 5 mm and a random surface
(amplitude 1 mm, seed 1), and at 20 across (the quick scene) flat to ``--t-fine``, long
enough for the rise to end. From 50 snapshots per run it records the lift height (the rise
of the highest particle above the initial highest), the rise of the bed's centre of mass,
the lowest particle (does the bed leave the floor?) and the splash velocity. About 25
minutes on the project's 2-core machine. Writes experiments/results/trough_lift.json and
experiments/results/trough_lift.png; the table is in docs/applications.md.
"""
import argparse
import json
import pathlib
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lpjax import scene_nd  # noqa: E402
from lpjax.io import list_snapshots, read_snapshot  # noqa: E402
from lpjax.scene1d import CONFIG_DIR  # noqa: E402

OUT = pathlib.Path(__file__).parent / "results"


def _profile(run_dir):
    """Per snapshot: t, highest and lowest particle, mass-weighted mean height."""
    rows = []
    for path in list_snapshots(run_dir):
        s = read_snapshot(path)
        y, m = np.asarray(s.fields["x"])[:, 1], np.asarray(s.fields["m"])
        rows.append({"t": float(s.time), "y_max": float(y.max()), "y_min": float(y.min()),
                     "y_centre": float(np.sum(m * y) / np.sum(m))})
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t", type=float, default=0.1, help="end time of the 10-across runs (s)")
    ap.add_argument("--t-fine", type=float, default=0.03, help="end time of the 20-across run (s)")
    args = ap.parse_args()
    a = 1e-3
    variants = [("flat, 10 across", 10, args.t, []),
                ("cosine 5 mm, 10 across", 10, args.t, [f"scene.amplitude={a}", "scene.wavelength=0.005"]),
                ("random seed 1, 10 across", 10, args.t, [f"scene.amplitude={a}", "scene.seed=1"]),
                ("flat, 20 across", 20, args.t_fine, [])]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, n, t_end, over in variants:
            cfg = scene_nd.load_case(CONFIG_DIR / "powder-trough.yaml",
                                     over + [f"scene.n={n}", f"scene.t_end={t_end}", f"output.dir={tmp}",
                                             "output.snapshots=50", "output.plot=false", "output.progress=false"])
            _, run_dir = scene_nd.run_case(cfg, echo=False)
            h = json.loads((run_dir / "summary.json").read_text())
            prof = _profile(run_dir)
            y0 = prof[0]
            for p, e in zip(prof, h["history"]):
                p.update(lift_height=p["y_max"] - y0["y_max"], centre_rise=p["y_centre"] - y0["y_centre"],
                         splash_velocity=e["splash_velocity"])
            peak = max(prof, key=lambda p: p["lift_height"])
            row = {"variant": label, "n": n, "overrides": over, "particles": h["particles"], "t_end": t_end,
                   "steps": h["steps"], "wall_s": round(h["wall_time_s"], 1),
                   "energy_rel_drift": h["energy_rel_drift"], "mass_rel_change": h["mass_rel_change"],
                   "max_splash_velocity": max(p["splash_velocity"] for p in prof),
                   "peak_lift": peak["lift_height"], "t_peak_lift": peak["t"],
                   "final_lift": prof[-1]["lift_height"], "final_centre_rise": prof[-1]["centre_rise"],
                   "lowest_particle_rise": max(p["y_min"] for p in prof) - y0["y_min"], "history": prof}
            print(json.dumps({k: v for k, v in row.items() if k != "history"}), flush=True)
            rows.append(row)
    (OUT / "trough_lift.json").write_text(json.dumps({"rows": rows}, indent=1) + "\n")
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for r in rows:
        t = [1e3 * p["t"] for p in r["history"]]
        ax[0].plot(t, [1e3 * p["lift_height"] for p in r["history"]], label=r["variant"])
        ax[1].plot(t, [1e3 * p["centre_rise"] for p in r["history"]], label=r["variant"])
    ax[0].set(xlabel="t (ms)", ylabel="lift height (mm)", title="highest particle")
    ax[1].set(xlabel="t (ms)", ylabel="rise (mm)", title="centre of mass of the bed")
    ax[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "trough_lift.png", dpi=110)


if __name__ == "__main__":
    main()
