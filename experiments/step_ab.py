"""A/B of the 2D/3D forward step's throughput in one process, against another checkout of
lpjax (docs/performance.md, "2D and 3D throughput").

    cp -r <worktree of the other commit>/lpjax /tmp/lpb/lpjax_before
    PYTHONPATH=/tmp/lpb python experiments/step_ab.py lpjax_before [--dim 2] [--n 10000]
        [--order 2] [--precision float64] [--chunk 16] [--rounds 5]

This machine's speed drifts by up to 2x within a minute (docs/calibration.md, "Cost and
memory"), so throughputs measured in separate processes minutes apart do not compare.
Here both packages (this checkout's ``lpjax`` and the other one, imported under another
name; its modules import each other relatively) build bench_nd.py's problem and compile
the solver's chunk (``solver_nd._chunk_fn``: the steps with the stable dt, the neighbour
update and the checks), and counts the steps that rebuilt the neighbour list (the same
steps one at a time). The rounds then alternate A, B, A, B, ...; each makes one untimed
call of the chunk, then times three from the same initial state and keeps their median
(bench_nd._median_time), and the process CPU time of those three calls (both threads; the
VM's other tenants slow the wall clock more than the CPU time). Both run the same steps,
the same rebuilds among them. The speed-up is reported on the rounds' medians and on their
fastest: the machine's noise only ever slows a round. Writes
experiments/results/step_ab_{dim}d_N{N}_o{order}_{precision}{tag}.json.
"""
from __future__ import annotations

import argparse
import importlib
import json
import statistics
import time
from pathlib import Path

import jax
import jax.numpy as jnp

from bench_nd import _median_time, _problem  # noqa: E402 (this directory is on sys.path)

OUT = Path(__file__).parent / "results"


def build(pkg, dim, N, order, precision, chunk):
    lp = importlib.import_module(pkg)
    for m in ("geometry", "solver_nd", "neighbours", "problems_nd"):
        importlib.import_module(f"{pkg}.{m}")
    lp.set_precision(precision)
    prob = _problem(dim, N, precision, pkg)
    st, eos = prob.state, prob.eos
    box = tuple(float(b) for b in prob.box)
    nset, K = lp.solver_nd._allocate(st, box)
    fn = lp.solver_nd._chunk_fn(order, "extremum", K, box, False, chunk, True, lp.geometry.CLOSURE_ITERS)
    dt_ = st.x.dtype
    args = (st, nset, eos, jnp.asarray(0.0, dt_), jnp.asarray(1e9, dt_), jnp.asarray(0.4, dt_),
            jnp.asarray(0, jnp.int32))
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    if int(out[3]) != 0:
        raise RuntimeError(f"{pkg}: chunk stopped with status {int(out[3])}")
    steps = int(out[7])
    x = out[0].x
    # rebuilds among those steps: the same steps one at a time, the list's reference
    # positions compared after each
    one = lp.solver_nd._chunk_fn(order, "extremum", K, box, False, 1, True, lp.geometry.CLOSURE_ITERS)
    s, ns, t, par, rebuilds = st, nset, args[3], args[6], 0
    for _ in range(steps):
        o = one(s, ns, eos, t, args[4], args[5], par)
        rebuilds += int(bool(jnp.any(o[1].nbrs.reference_position != ns.nbrs.reference_position)))
        s, ns, t, par = o[0], o[1], o[2], o[13]
    return {"rebuilds": rebuilds, "call": lambda: jax.block_until_ready(fn(*args)), "compile_and_run_s": first, "steps": steps,
            "K": K, "M": int(nset.nbrs.idx.shape[1]), "x": x, "n": int(st.n)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other")
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--order", type=int, default=2)
    ap.add_argument("--precision", default="float64")
    ap.add_argument("--chunk", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--tag", default="", help="suffix of the JSON file's name")
    a = ap.parse_args()
    pk = {"now": "lpjax", "other": a.other}
    b = {k: build(p, a.dim, a.n, a.order, a.precision, a.chunk) for k, p in pk.items()}
    dx = float(jnp.max(jnp.abs(b["now"]["x"] - b["other"]["x"])))
    times = {k: [] for k in pk}
    cpu = {k: [] for k in pk}
    for r in range(a.rounds):
        for k in pk:
            c0 = time.process_time()
            times[k].append(_median_time(b[k]["call"], n=3))
            cpu[k].append((time.process_time() - c0) / 4)  # the untimed call and the three timed
        print(f"round {r}: " + ", ".join(f"{k} {times[k][-1]:.3f} s (cpu {cpu[k][-1]:.3f} s)" for k in pk),
              flush=True)
    res = {"problem": f"bench_nd {a.dim}D", "N": b["now"]["n"], "order": a.order, "precision": a.precision,
           "chunk": a.chunk, "other": a.other, "max_position_difference_after_chunk": dx,
           "date": time.strftime("%Y-%m-%d")}
    for k in pk:
        med = statistics.median(times[k])
        res[k] = {"chunk_s_rounds": times[k], "chunk_s_median": med, "chunk_s_min": min(times[k]),
                  "cpu_s_per_call_rounds": cpu[k], "cpu_s_per_call_median": statistics.median(cpu[k]),
                  "steps": b[k]["steps"],
                  "particle_steps_per_s": b[k]["n"] * b[k]["steps"] / med, "K": b[k]["K"], "M": b[k]["M"],
                  "compile_and_run_s": b[k]["compile_and_run_s"], "rebuilds_in_the_steps": b[k]["rebuilds"]}
        print(f"{k}: {res[k]['particle_steps_per_s']:.3g} particle-steps/s (median chunk {med:.3f} s, "
              f"{b[k]['steps']} steps, {b[k]['rebuilds']} rebuilds, K {b[k]['K']}, M {b[k]['M']})")
    res["speed_up_median"] = res["other"]["chunk_s_median"] / res["now"]["chunk_s_median"]
    res["speed_up_min"] = res["other"]["chunk_s_min"] / res["now"]["chunk_s_min"]
    res["cpu_ratio_median"] = res["other"]["cpu_s_per_call_median"] / res["now"]["cpu_s_per_call_median"]
    print(f"speed-up now/other: {res['speed_up_median']:.3f}x on the medians, {res['speed_up_min']:.3f}x on the "
          f"fastest rounds, {res['cpu_ratio_median']:.3f}x in CPU time; positions after the chunk differ by {dx:.2e}")
    OUT.mkdir(exist_ok=True)
    f = OUT / f"step_ab_{a.dim}d_N{b['now']['n']}_o{a.order}_{a.precision}{a.tag}.json"
    f.write_text(json.dumps(res, indent=1))
    print("wrote", f)


if __name__ == "__main__":
    main()
