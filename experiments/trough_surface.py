"""Uniform against perturbed initial surface in the quick powder trough
(configs/powder-trough.yaml, 20 particles across the depth, t = 1 ms): splash velocity and
lift height against time for a flat bed, two cosines and a random surface.

    python experiments/trough_surface.py [--amplitude 1e-3]

About 4 minutes on the project's 2-core machine. Writes
experiments/results/trough_surface.json; the table is in docs/applications.md."""
import argparse
import json
import pathlib
import tempfile

from lpjax import scene_nd
from lpjax.scene1d import CONFIG_DIR


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--amplitude", type=float, default=1e-3, help="surface amplitude (m)")
    args = ap.parse_args()
    a = args.amplitude
    variants = {"flat": [], "cosine, wavelength 20 mm": [f"scene.amplitude={a}"],
                "cosine, wavelength 5 mm": [f"scene.amplitude={a}", "scene.wavelength=0.005"],
                "random, seed 1": [f"scene.amplitude={a}", "scene.seed=1"]}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, over in variants.items():
            cfg = scene_nd.load_case(CONFIG_DIR / "powder-trough.yaml",
                                     over + [f"output.dir={tmp}", "output.plot=false", "output.progress=false"])
            res, run_dir = scene_nd.run_case(cfg, echo=False)
            h = json.loads((run_dir / "summary.json").read_text())
            row = {"variant": label, "overrides": over, "particles": h["particles"], "steps": h["steps"],
                   "splash_velocity": h["splash_velocity"], "lift_height": h["lift_height"],
                   "peak_pressure_rise": h["peak_pressure_rise"], "wall_s": round(h["wall_time_s"], 1),
                   "history": [{k: e[k] for k in ("t", "splash_velocity", "lift_height")} for e in h["history"]]}
            print(json.dumps({k: v for k, v in row.items() if k != "history"}), flush=True)
            rows.append(row)
    out = pathlib.Path(__file__).parent / "results" / "trough_surface.json"
    out.write_text(json.dumps({"amplitude": a, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
