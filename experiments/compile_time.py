"""Compile time of solver_nd.run on a 2D and a 3D problem (docs/performance.md, "One
trace for both Strang orders"): the first call minus a second, identical one.

    python experiments/compile_time.py

Writes experiments/results/compile_time.json and prints it.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import lpjax
from lpjax import problems_nd, solver_nd
from lpjax.scene_nd import build_problem, load_case, resolve

CASES = {
    "trough-2d (walls, gravity)": (lambda: build_problem(resolve(load_case("configs/powder-trough.yaml", ["scene.n=8"]))), 2e-5),
    "sedov-3d (periodic)": (lambda: problems_nd.sedov(9, dim=3), 1e-3),
}


def main():
    out = {}
    for name, (make, t_end) in CASES.items():
        prob = make()
        walls = []
        for _ in range(2):
            t0 = time.perf_counter()
            res = solver_nd.run(prob, t_end, order=2)
            walls.append(time.perf_counter() - t0)
        out[name] = {"first_s": walls[0], "second_s": walls[1], "compile_s": walls[0] - walls[1], "steps": res.steps}
        print(name, json.dumps(out[name]), flush=True)
    return out


if __name__ == "__main__":
    lpjax.set_precision("float64")
    res = main()
    (Path(__file__).parent / "results" / "compile_time.json").write_text(json.dumps(res, indent=1))
