"""Differentiable runs and calibration, measured (docs/calibration.md).

    python experiments/calibration_bench.py gradient   # quick powder scene: grad vs FD, timings
    python experiments/calibration_bench.py memory     # gradient memory vs steps, +- checkpointing
    python experiments/calibration_bench.py calibrate  # the shipped example, start to end
    python experiments/calibration_bench.py ratio      # gradient / forward time, two checkpoint schedules, interleaved [--rounds=N]
    python experiments/calibration_bench.py fdsteps    # central differences in gamma at five steps
    python experiments/calibration_bench.py rows       # three rows: vmapped against one by one

Each part writes experiments/results/calibration_<part>.json and prints it. Programs are
compiled with lpjax's compiler options (lpjax.compiler); ``--xla-defaults`` after the part
compiles them with XLA's defaults instead (the JSON then ends in ``_xla_defaults``);
``--tag=NAME`` adds ``_NAME`` to the JSON's name (an A/B run of another checkout, for
example ``PYTHONPATH=<worktree> python experiments/calibration_bench.py ratio --tag=before``).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import lpjax
from lpjax import adjoint, calibrate
from lpjax.scene_nd import load_case

OUT = Path(__file__).parent / "results"


def _timed(f, *a, repeat=2):
    """(first call incl. compile, best later call) in seconds, and the result."""
    t0 = time.perf_counter()
    r = jax.block_until_ready(f(*a))
    first = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = jax.block_until_ready(f(*a))
        best = min(best, time.perf_counter() - t0)
    return first, best, r


def gradient(config="configs/powder-trough.yaml", overrides=()):
    """d v / d theta of the quick powder scene (the README's) against central differences,
    and one gradient's time against one forward run's."""
    cfg = load_case(config, list(overrides))
    model = calibrate.SplashModel(cfg)
    theta = model.theta0
    I = model.intensity0
    t0 = time.perf_counter()
    plan, fwd = model.make_plan(theta, [I])
    t_plan = time.perf_counter() - t0
    st = model.problem_at(theta, I)
    f_fwd = lpjax.compiler.jit(lambda s, e: adjoint.rollout(s, e, plan))
    c_fwd, t_fwd, (s1, status) = _timed(f_fwd, st.state, st.eos)
    adjoint.check(status)
    c_jac, t_jac, _ = _timed(lambda: calibrate.row_jacobian(model, theta, I), repeat=1)
    y, J, status = calibrate.row_jacobian(model, theta, I)
    rows = []
    for k, rel in (("gamma", 1e-5), ("n", 1e-5), ("c0", 1e-4), ("gruneisen", 1e-5)):
        h = rel * theta[k]
        vp = float(f_fwd(*_at(model, {**theta, k: theta[k] + h}, I))[0].u[:, 1].max())
        vm = float(f_fwd(*_at(model, {**theta, k: theta[k] - h}, I))[0].u[:, 1].max())
        fd = (vp - vm) / (2 * h)
        rows.append({"parameter": k, "value": theta[k], "step": h, "adjoint": float(J[k][0]),
                     "central_difference": fd, "relative_error": abs(float(J[k][0]) - fd) / abs(fd)})
    return {"config": config, "overrides": list(overrides), "particles": int(st.state.n),
            "steps": int(status.steps), "forward_run_steps": fwd.steps, "splash_velocity": float(y[0]),
            "plan_s": t_plan, "forward_compile_and_run_s": c_fwd, "forward_s": t_fwd,
            "gradient_compile_and_run_s": c_jac, "gradient_s": t_jac,
            "gradient_over_forward": t_jac / t_fwd, "rows": rows}


def ratio(config="configs/powder-trough.yaml", overrides=(), rounds=3):
    """One gradient's time over one forward run's on the quick scene, for diffrax's
    default checkpoint schedule (checkpoints=None) and lpjax's "auto" (every step stored
    when it fits in adjoint.CHECKPOINT_MEMORY).

    This machine's speed drifts by up to 2x within a minute (the same forward run took
    2.85 s and 5.98 s half a minute apart), so the runs interleave: each round
    times forward, gradient "auto", forward, gradient None, forward, and each gradient is
    divided by the mean of the two forward runs around it. The ratio reported is the
    median over ``rounds`` rounds; every time is kept in the JSON."""
    cfg = load_case(config, list(overrides))
    model = calibrate.SplashModel(cfg)
    theta, I = model.theta0, model.intensity0
    plan, _ = model.make_plan(theta, [I])
    st = model.problem_at(theta, I)
    f_fwd = lpjax.compiler.jit(lambda s, e: adjoint.rollout(s, e, plan))
    c_fwd, _, (s1, status) = _timed(f_fwd, st.state, st.eos, repeat=0)
    grads, compile_s = {}, {}
    for ck in ("auto", None):
        def v(P, eos, ck=ck):
            s = lpjax.state.Particles(st.state.x, st.state.V, st.state.u, P, st.state.m)
            out, _ = adjoint.rollout(s, eos, plan, checkpoints=ck)
            return jnp.max(out.u[:, 1])
        grads[ck] = lpjax.compiler.jit(jax.grad(v, argnums=(0, 1)))
        compile_s[ck] = _timed(grads[ck], st.state.P, st.eos, repeat=0)[0]

    def once(f, *a):
        return _timed(f, *a, repeat=0)[0]

    log = []
    for r in range(rounds):
        f0 = once(f_fwd, st.state, st.eos)
        ga = once(grads["auto"], st.state.P, st.eos)
        f1 = once(f_fwd, st.state, st.eos)
        gn = once(grads[None], st.state.P, st.eos)
        f2 = once(f_fwd, st.state, st.eos)
        log.append({"forward_s": [f0, f1, f2], "gradient_auto_s": ga, "gradient_none_s": gn,
                    "ratio_auto": ga / (0.5 * (f0 + f1)), "ratio_none": gn / (0.5 * (f1 + f2))})
        print(json.dumps(log[-1]), flush=True)
    fwd = [t for row in log for t in row["forward_s"]]
    rows = []
    for ck, key in (("auto", "auto"), (None, "none")):
        rows.append({"checkpoints": ck, "checkpoints_used": None if ck is None else adjoint.auto_checkpoints(st.state, plan),
                     "gradient_s_median": float(np.median([row[f"gradient_{key}_s"] for row in log])),
                     "gradient_s_min": float(np.min([row[f"gradient_{key}_s"] for row in log])),
                     "gradient_compile_and_run_s": compile_s[ck],
                     "gradient_over_forward_median": float(np.median([row[f"ratio_{key}"] for row in log]))})
    return {"config": config, "particles": int(st.state.n), "steps": int(status.steps),
            "max_steps": plan.max_steps, "rounds": rounds, "forward_s_median": float(np.median(fwd)),
            "forward_s_min": float(np.min(fwd)), "forward_compile_and_run_s": c_fwd, "rows": rows,
            "log": log}


def fd_steps(config="configs/powder-trough.yaml", name="gamma", rels=(1e-2, 1e-3, 1e-4, 1e-5, 1e-6)):
    """Central differences of v in one coefficient at several relative steps, on the quick
    scene: where a step flips a limiter or upwind switch somewhere in the run, the
    difference measures that jump (docs/calibration.md)."""
    model = calibrate.SplashModel(load_case(config))
    th, I = model.theta0, model.intensity0
    plan, _ = model.make_plan(th, [I])
    f = lpjax.compiler.jit(lambda s, e: adjoint.rollout(s, e, plan))
    rows = []
    for rel in rels:
        h = rel * th[name]
        vs = []
        for sgn in (1, -1):
            s, status = f(*_at(model, {**th, name: th[name] + sgn * h}, I))
            adjoint.check(status)
            vs.append(float(s.u[:, 1].max()))
        rows.append({"relative_step": rel, "central_difference": (vs[0] - vs[1]) / (2 * h)})
        print(json.dumps(rows[-1]), flush=True)
    return {"config": config, "parameter": name, "rows": rows}


def rows(config="configs/powder-trough.yaml", overrides=("scene.n=8", "scene.t_end=3e-4"),
         intensities=(1e11, 2e11, 4e11)):
    """The Jacobian rows of a calibration at three intensities (the test scene): one vmapped
    batch (calibrate.rows_jacobian) against the rows one by one (calibrate.row_jacobian),
    compile included in the first call, then the best of two later calls."""
    model = calibrate.SplashModel(load_case(config, list(overrides)))
    theta = {**model.theta0, "gruneisen": 1.2}
    model.make_plan(theta, np.asarray(intensities))
    seq = lambda: [calibrate.row_jacobian(model, theta, I)[1]["gruneisen"] for I in intensities]  # noqa: E731
    vm = lambda: calibrate.rows_jacobian(model, theta, np.asarray(intensities))[1]["gruneisen"]  # noqa: E731
    c_seq, t_seq, j_seq = _timed(seq)
    c_vm, t_vm, j_vm = _timed(vm)
    diff = float(np.max(np.abs(np.ravel(j_vm) - np.ravel(j_seq)) / np.abs(np.ravel(j_seq))))
    return {"config": config, "overrides": list(overrides), "particles": int(model.arrays.x.shape[0]),
            "rows": len(intensities), "sequential_compile_and_run_s": c_seq, "sequential_s": t_seq,
            "vmapped_compile_and_run_s": c_vm, "vmapped_s": t_vm, "vmapped_over_sequential": t_vm / t_seq,
            "max_relative_difference_dv_dgruneisen": diff}


def _at(model, theta, I):
    p = model.problem_at(theta, I)
    return p.state, p.eos


def memory(config="configs/powder-trough.yaml", overrides=("scene.n=8", "scene.t_end=3e-4"),
           max_steps=(32, 128, 512)):
    """Temporary memory of the compiled gradient (XLA's memory analysis) against the
    number of steps it can take, with diffrax's online checkpointing (default number of
    checkpoints) and with a checkpoint at every step (no recomputation)."""
    cfg = load_case(config, list(overrides))
    model = calibrate.SplashModel(cfg)
    theta = model.theta0
    plan, _ = model.make_plan(theta, [model.intensity0])
    st = model.problem_at(theta, model.intensity0)
    state_bytes = sum(a.size * a.dtype.itemsize for a in jax.tree.leaves(st.state))
    rows = []
    for n in max_steps:
        p = adjoint.Plan(plan.nset, plan.K, int(n), plan.t_end, plan.order, plan.cfl, plan.limiter,
                         plan.closure, plan.box, plan.surfaces, plan.walls, plan.gravity, plan.forward_steps)
        for mode, ck in (("online checkpointing (diffrax default)", None), ("every step stored", int(n))):
            def loss(P, eos, p=p, ck=ck):
                s = lpjax.state.Particles(st.state.x, st.state.V, st.state.u, P, st.state.m)
                out, _ = adjoint.rollout(s, eos, p, checkpoints=ck)
                return jnp.max(out.u[:, 1])
            t0 = time.perf_counter()
            comp = lpjax.compiler.jit(jax.grad(loss, argnums=(0, 1))).lower(st.state.P, st.eos).compile()
            mem = comp.memory_analysis()
            rows.append({"max_steps": int(n), "mode": mode, "checkpoints": ck,
                         "temp_bytes": int(mem.temp_size_in_bytes),
                         "argument_bytes": int(mem.argument_size_in_bytes),
                         "compile_s": time.perf_counter() - t0})
            print(json.dumps(rows[-1]), flush=True)
    return {"config": config, "overrides": list(overrides), "particles": int(st.state.n),
            "state_bytes": int(state_bytes), "rows": rows}


def calibrate_example(config="configs/powder-calibration.yaml", data="data/powder-splash-band.csv"):
    """The shipped example from start to end (what ``lpjax calibrate`` runs)."""
    model = calibrate.SplashModel(load_case(config))
    meas = calibrate.read_measurements(data)
    t0 = time.perf_counter()
    res = calibrate.fit(model, meas, ["gruneisen"], iterations=20, progress=False)
    total = time.perf_counter() - t0
    s = res.summary()
    return {"config": config, "data": data, "particles": int(model.arrays.x.shape[0]),
            "total_s_incl_plan_and_compile": total, **{k: s[k] for k in (
                "fitted", "sigma", "start", "chi2", "dof", "iterations", "evaluations",
                "wall_time_s", "loss_history", "rows")}}


if __name__ == "__main__":
    lpjax.set_precision("float64")
    part = sys.argv[1] if len(sys.argv) > 1 else "gradient"
    suffix = ""
    for arg in sys.argv[2:]:
        if arg.startswith("--tag="):  # e.g. --tag=before: calibration_ratio_before.json
            suffix += "_" + arg.split("=", 1)[1]
    if "--xla-defaults" in sys.argv[2:]:
        lpjax.compiler.CPU_OPTIONS.clear()
        suffix += "_xla_defaults"
    fn = {"gradient": gradient, "memory": memory, "calibrate": calibrate_example, "ratio": ratio,
          "fdsteps": fd_steps, "rows": rows}[part]
    kw = {}
    for arg in sys.argv[2:]:
        if arg.startswith("--rounds="):  # ratio: the number of interleaved rounds (default 3)
            kw["rounds"] = int(arg.split("=", 1)[1])
    res = fn(**kw)
    OUT.mkdir(exist_ok=True)
    (OUT / f"calibration_{part}{suffix}.json").write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))
