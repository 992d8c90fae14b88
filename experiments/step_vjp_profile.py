"""Where one differentiated LP step's time goes (docs/calibration.md, "Cost and memory").

    python experiments/step_vjp_profile.py            # quick powder scene, 800 particles
    python experiments/step_vjp_profile.py --xla-defaults   # compiled with XLA's default options
    python experiments/step_vjp_profile.py --rollout        # the whole gradient of a 51-step run

Times one step of the differentiated run (lpjax.adjoint.LPSolver.step on the scene's first
state) forward and as forward plus pullback (jax.vjp, all-ones cotangent), then traces
five pullbacks with jax.profiler (perfetto trace) and attributes each XLA op's self time
to the lpjax source line that emitted it (the compiled HLO's stack frames). Both programs
are compiled with lpjax's compiler options (lpjax.compiler), or with XLA's defaults under
``--xla-defaults``. Writes experiments/results/step_vjp_profile.json
(step_vjp_profile_xla_defaults.json) and prints the top lines.

One step called on its own is not one step of a rollout: each call is a new execution
whose temporaries (about 58 MB) glibc's malloc maps fresh and returns to the system, so
every call page-faults them in again (with ``MALLOC_MMAP_THRESHOLD_=1073741824`` the same
forward plus pullback took 24 ms against 55 ms). Inside a rollout the loop reuses its
buffers. ``--rollout`` therefore profiles what a gradient spends: jax.grad of the splash
velocity of the quick scene cut to t_end = 1e-4 s (51 steps, every step stored), the
whole program traced once and attributed the same way
(step_vjp_profile_rollout.json).
"""
from __future__ import annotations

import collections
import glob
import gzip
import json
import re
import sys
import tempfile
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import lpjax
from lpjax import adjoint, calibrate, neighbours, sweep
from lpjax.scene_nd import load_case

OUT = Path(__file__).parent / "results"
LPJAX_FILES = {p.name for p in Path(lpjax.__file__).parent.glob("*.py")}


def _tables(txt):
    """FileNames, FunctionNames, FileLocations and StackFrames of an HLO module's text."""
    def table(name):
        block = txt.split("\n" + name + "\n", 1)[1].split("\n\n", 1)[0]
        return {int(m.group(1)): m.group(2) for m in (re.match(r"(\d+) (.*)", ln) for ln in block.splitlines()) if m}
    files = {k: v.strip('"').split("/")[-1] for k, v in table("FileNames").items()}
    funcs = {k: v.strip('"') for k, v in table("FunctionNames").items()}
    locs = {}
    for k, v in table("FileLocations").items():
        d = dict(re.findall(r"(\w+)=(\d+)", v))
        locs[k] = (files[int(d["file_name_id"])], funcs[int(d["function_name_id"])], int(d["line"]))
    frames = {}
    for k, v in table("StackFrames").items():
        d = dict(re.findall(r"(\w+)=(\d+)", v))
        frames[k] = (int(d["file_location_id"]), int(d["parent_frame_id"]))
    return locs, frames


def _source_line(fid, locs, frames):
    """The innermost lpjax frame of a stack frame id, as 'file:function:line'."""
    seen = set()
    while fid in frames and fid not in seen:
        seen.add(fid)
        loc, fid_parent = frames[fid]
        f, fn, ln = locs[loc]
        if f in LPJAX_FILES:
            return f"{f}:{fn}:{ln}"
        fid = fid_parent
    return "(outside lpjax)"


def _self_times(trace_dir):
    """Self time (us) per XLA op name from a perfetto trace (nested events subtracted)."""
    path = glob.glob(f"{trace_dir}/**/*perfetto_trace.json.gz", recursive=True)[0]
    ev = json.load(gzip.open(path))
    ev = ev["traceEvents"] if isinstance(ev, dict) else ev
    skip = ("$", "Thunk", "Pjit", "PjRt", "SlinkyThreadPool", "CommonPjRt")
    ev = [e for e in ev if e.get("ph") == "X" and not any(s in e["name"] for s in skip)]
    by = collections.defaultdict(list)
    for e in ev:
        by[(e["pid"], e["tid"])].append(e)
    out = collections.Counter()
    for es in by.values():
        es.sort(key=lambda e: (e["ts"], -e["dur"]))
        stack, own = [], {}
        for e in es:
            while stack and stack[-1]["ts"] + stack[-1]["dur"] <= e["ts"]:
                stack.pop()
            if stack:
                own[id(stack[-1])] = own.get(id(stack[-1]), 0) - e["dur"]
            own[id(e)] = own.get(id(e), 0) + e["dur"]
            stack.append(e)
        for e in es:
            out[e["name"]] += own[id(e)]
    return out


def main(config="configs/powder-trough.yaml", reps=5):
    model = calibrate.SplashModel(load_case(config))
    th, intensity = model.theta0, model.intensity0
    plan, fwd = model.make_plan(th, [intensity])
    prob = model.problem_at(th, intensity)
    st, eos = prob.state, prob.eos
    solver = adjoint.LPSolver(plan)
    y0 = adjoint.LPState(st, sweep.stable_dt(st, eos, sweep.step_pairs(st, neighbours.candidates(plan.nset), plan.K), plan.cfl))
    ss = solver.init(None, 0.0, 1.0, y0, (eos, plan.nset))

    def f(y, e):
        return solver.step(None, jnp.asarray(0.0), y.dt_next, y, (e, plan.nset), ss, False)[0]

    def pullback(y, e):
        out, pull = jax.vjp(f, y, e)
        return pull(jax.tree.map(jnp.ones_like, out))

    fj = lpjax.compiler.jit(f).lower(y0, eos).compile()
    vj = lpjax.compiler.jit(pullback).lower(y0, eos).compile()
    best = {}
    for name, g in (("forward", fj), ("forward_and_pullback", vj)):
        jax.block_until_ready(g(y0, eos))
        t = np.inf
        for _ in range(8):
            t0 = time.perf_counter()
            for _ in range(5):
                jax.block_until_ready(g(y0, eos))
            t = min(t, (time.perf_counter() - t0) / 5)
        best[name] = t
    total, top = _attribute(vj, lambda: vj(y0, eos), reps)
    return {"config": config, "particles": int(st.n), "K": plan.K, "forward_step_s": best["forward"],
            "forward_and_pullback_s": best["forward_and_pullback"],
            "ratio": best["forward_and_pullback"] / best["forward"],
            "op_self_time_ms_per_pullback_both_threads": total, "top_lines": top}


def _attribute(compiled, run, reps):
    """Self time per lpjax source line of ``reps`` traced calls of ``run`` (ms per call)."""
    txt = compiled.as_text()
    locs, frames = _tables(txt)
    inst = {m.group(1): int(m.group(2)) for m in re.finditer(r"%([\w.\-]+) = [^\n]*?stack_frame_id=(\d+)", txt)}
    with tempfile.TemporaryDirectory() as d:
        with jax.profiler.trace(d, create_perfetto_trace=True):
            for _ in range(reps):
                jax.block_until_ready(run())
        own = _self_times(d)
    lines = collections.Counter()
    for name, t in own.items():
        lines[_source_line(inst[name], locs, frames) if name in inst else "(no source: copies, loop buffers)"] += t
    total = sum(lines.values())
    return total / reps / 1e3, [{"source": k, "ms_per_pullback": v / reps / 1e3, "share": v / total}
                                for k, v in lines.most_common(25)]


def rollout(config="configs/powder-trough.yaml", t_end=1e-4):
    """jax.grad of a short rollout's splash velocity, profiled as one program."""
    model = calibrate.SplashModel(load_case(config, [f"scene.t_end={t_end}"]))
    th, intensity = model.theta0, model.intensity0
    plan, fwd = model.make_plan(th, [intensity])
    prob = model.problem_at(th, intensity)
    st, eos = prob.state, prob.eos

    def v(P, eos):
        s = lpjax.state.Particles(st.x, st.V, st.u, P, st.m)
        return jnp.max(adjoint.rollout(s, eos, plan)[0].u[:, 1])

    times = {}
    for name, f in (("forward", v), ("gradient", jax.grad(v, argnums=(0, 1)))):
        g = lpjax.compiler.jit(f).lower(st.P, eos).compile()
        jax.block_until_ready(g(st.P, eos))
        t0 = time.perf_counter()
        jax.block_until_ready(g(st.P, eos))
        times[name] = time.perf_counter() - t0
    total, top = _attribute(g, lambda: g(st.P, eos), 1)
    return {"config": config, "t_end": t_end, "steps": int(fwd.steps), "particles": int(st.n),
            "forward_s": times["forward"], "gradient_s": times["gradient"],
            "ratio": times["gradient"] / times["forward"], "op_self_time_ms_both_threads": total,
            "top_lines": top}


if __name__ == "__main__":
    lpjax.set_precision("float64")
    if "--rollout" in sys.argv[1:]:
        res = rollout()
        OUT.mkdir(exist_ok=True)
        (OUT / "step_vjp_profile_rollout.json").write_text(json.dumps(res, indent=1))
        print(f"{res['steps']} steps: forward {res['forward_s']:.2f} s, gradient {res['gradient_s']:.2f} s "
              f"({res['ratio']:.2f}x)")
        for r in res["top_lines"]:
            print(f"{r['ms_per_pullback']:8.1f} ms {100 * r['share']:5.1f}%  {r['source']}")
        sys.exit()
    args = [a for a in sys.argv[1:] if a != "--xla-defaults"]
    suffix = "_xla_defaults" if len(args) < len(sys.argv[1:]) else ""
    if suffix:
        lpjax.compiler.CPU_OPTIONS.clear()
    res = main(*args[:1])
    res["compiler_options"] = "xla defaults" if suffix else "lpjax.compiler.CPU_OPTIONS"
    OUT.mkdir(exist_ok=True)
    (OUT / f"step_vjp_profile{suffix}.json").write_text(json.dumps(res, indent=1))
    print(f"step forward {res['forward_step_s'] * 1e3:.1f} ms, forward + pullback "
          f"{res['forward_and_pullback_s'] * 1e3:.1f} ms ({res['ratio']:.2f}x)")
    for r in res["top_lines"]:
        print(f"{r['ms_per_pullback']:8.2f} ms {100 * r['share']:5.1f}%  {r['source']}")
