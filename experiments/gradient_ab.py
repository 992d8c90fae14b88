"""A/B of the gradient's cost in one process, against another checkout of lpjax
(docs/calibration.md, "Cost and memory").

    cp -r <worktree of the other commit>/lpjax /tmp/lpb/lpjax_before
    PYTHONPATH=/tmp/lpb python experiments/gradient_ab.py lpjax_before

This machine's speed drifts by up to 2x within a minute, so runs in separate processes,
minutes apart, do not compare. Here both packages (this checkout's ``lpjax`` and the
other one, imported under another name; its modules import each other relatively) build
the quick powder scene's plan, forward rollout and gradient (jax.grad of the splash
velocity in P and the material, checkpoints "auto"). The rounds then alternate: forward
A, gradient A, forward A, forward B, gradient B, forward B. Each gradient is divided by
the mean of the forward runs on either side of it. Writes
experiments/results/gradient_ab.json (other package ``lpjax_before``) or
gradient_ab_{other}.json.
"""
from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from calibration_bench import _timed  # noqa: E402 (this directory is on sys.path)

OUT = Path(__file__).parent / "results"


def build(pkg, config="configs/powder-trough.yaml"):
    lp = importlib.import_module(pkg)
    for m in ("adjoint", "calibrate", "scene_nd", "state", "compiler"):
        importlib.import_module(f"{pkg}.{m}")
    lp.set_precision("float64")
    model = lp.calibrate.SplashModel(lp.scene_nd.load_case(config))
    th, I = model.theta0, model.intensity0
    plan, _ = model.make_plan(th, [I])
    st = model.problem_at(th, I)
    s0, eos = st.state, st.eos

    def v(P, e):
        s = lp.state.Particles(s0.x, s0.V, s0.u, P, s0.m)
        return jnp.max(lp.adjoint.rollout(s, e, plan)[0].u[:, 1])

    fwd = lp.compiler.jit(v)
    grad = lp.compiler.jit(jax.grad(v, argnums=(0, 1)))
    c_fwd, _, value = _timed(fwd, s0.P, eos, repeat=0)
    c_grad, _, g = _timed(grad, s0.P, eos, repeat=0)
    return {"fwd": lambda: fwd(s0.P, eos), "grad": lambda: grad(s0.P, eos), "value": float(value),
            "dv_dP_sum": float(jnp.sum(g[0])), "forward_compile_and_run_s": c_fwd,
            "gradient_compile_and_run_s": c_grad}


def once(f):
    return _timed(f, repeat=0)[0]


def main(other, rounds=4):
    progs = {"lpjax": build("lpjax"), other: build(other)}
    log = []
    for r in range(rounds):
        row = {}
        for name, p in progs.items():
            f0, g, f1 = once(p["fwd"]), once(p["grad"]), once(p["fwd"])
            row[name] = {"forward_s": [f0, f1], "gradient_s": g, "ratio": g / (0.5 * (f0 + f1))}
        log.append(row)
        print(json.dumps(row), flush=True)
    summary = {}
    for name, p in progs.items():
        summary[name] = {
            "splash_velocity": p["value"], "sum_dv_dP": p["dv_dP_sum"],
            "forward_compile_and_run_s": p["forward_compile_and_run_s"],
            "gradient_compile_and_run_s": p["gradient_compile_and_run_s"],
            "forward_s_median": float(np.median([t for row in log for t in row[name]["forward_s"]])),
            "gradient_s_median": float(np.median([row[name]["gradient_s"] for row in log])),
            "ratio_median": float(np.median([row[name]["ratio"] for row in log]))}
    return {"rounds": rounds, "summary": summary, "log": log}


if __name__ == "__main__":
    other = sys.argv[1] if len(sys.argv) > 1 else "lpjax_before"
    res = main(other)
    OUT.mkdir(exist_ok=True)
    (OUT / ("gradient_ab.json" if other == "lpjax_before" else f"gradient_ab_{other}.json")).write_text(
        json.dumps(res, indent=1))
    print(json.dumps(res["summary"], indent=1))
