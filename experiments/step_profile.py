"""Where one forward 2D LP step's time goes (issue 3's throughput; docs/performance.md).

    python experiments/step_profile.py [--n 100] [--order 2] [--precision float64] [--chunk 16]

The benchmark's 2D problem (bench_nd.py: the Yee vortex, periodic, n x n particles): one
jitted lpjax.sweep.step (three sweeps and the step's pair set), or with ``--chunk`` the
solver's compiled chunk of that many steps (what bench_nd.py times), is timed, then traced with
jax.profiler, and each XLA op's self time is attributed to the lpjax source line that
emitted it, through the compiled HLO's stack frames (as step_vjp_profile.py does for the
pullback). Writes experiments/results/step_profile_N{N}_o{order}_{precision}[_chunk{C}].json and prints
the top lines and the shares per function.
"""
from __future__ import annotations

import argparse
import collections
import json
import re
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

import lpjax
from lpjax import geometry, neighbours, solver_nd, sweep

from step_vjp_profile import _self_times, _source_line, _tables  # noqa: E402  (same folder)

OUT = Path(__file__).parent / "results"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100, help="particles per side (n^2 in all)")
    ap.add_argument("--order", type=int, default=2)
    ap.add_argument("--precision", default="float64")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--chunk", type=int, default=0,
                    help="profile the solver's compiled chunk of this many steps (solver_nd._chunk_fn: "
                         "the steps with the stable dt, the neighbour update and the checks) instead of "
                         "one lpjax.sweep.step; times are per step")
    args = ap.parse_args()
    lpjax.set_precision(args.precision)
    from lpjax import problems_nd
    prob = problems_nd.yee_vortex(args.n, precision=args.precision)
    st, eos, box = prob.state, prob.eos, tuple(float(b) for b in prob.box)
    nset, K = solver_nd._allocate(st, box)
    cand = neighbours.candidates(nset)
    dt = sweep.stable_dt(st, eos, sweep.step_pairs(st, cand, K, box), 0.4, box)

    steps = max(args.chunk, 1)
    if args.chunk:
        import jax.numpy as jnp
        chunk = solver_nd._chunk_fn(args.order, "extremum", K, box, False, args.chunk, True, geometry.CLOSURE_ITERS)
        dt_ = st.x.dtype
        targs = (st, nset, eos, jnp.asarray(0.0, dt_), jnp.asarray(1e9, dt_), jnp.asarray(0.4, dt_),
                 jnp.asarray(0, jnp.int32))
        fj = chunk.lower(*targs).compile()
    else:
        def f(s, c, dt):
            return sweep.step(s, eos, c, dt, 0, order=args.order, limiter="extremum", K=K, box=box,
                              surfaces=False, closure=geometry.CLOSURE_ITERS)
        targs = (st, cand, dt)
        fj = jax.jit(f).lower(*targs).compile()
    jax.block_until_ready(fj(*targs))
    best = np.inf
    for _ in range(6):
        t0 = time.perf_counter()
        for _ in range(args.reps):
            jax.block_until_ready(fj(*targs))
        best = min(best, (time.perf_counter() - t0) / args.reps / steps)
    txt = fj.as_text()
    locs, frames = _tables(txt)
    inst = {m.group(1): int(m.group(2)) for m in re.finditer(r"%([\w.\-]+) = [^\n]*?stack_frame_id=(\d+)", txt)}
    with tempfile.TemporaryDirectory() as d:
        with jax.profiler.trace(d, create_perfetto_trace=True):
            for _ in range(args.reps):
                jax.block_until_ready(fj(*targs))
        own = _self_times(d)
    lines, funcs, kinds = collections.Counter(), collections.Counter(), collections.Counter()
    for name, t in own.items():
        src = _source_line(inst[name], locs, frames) if name in inst else "(no source: copies, loop buffers)"
        lines[src] += t
        funcs[":".join(src.split(":")[:2])] += t
        kinds[re.sub(r"[.\d]+$", "", name)] += t
    total = sum(lines.values())
    N = int(st.n)

    def table(counter, n):
        return [{"what": k, "ms_per_step": v / args.reps / steps / 1e3, "share": v / total}
                for k, v in counter.most_common(n)]

    res = {"problem": "yee-vortex", "particles": N, "K": K, "order": args.order, "precision": args.precision,
           "step_s": best, "particle_steps_per_s": N / best,
           "profiled": f"solver_nd chunk of {args.chunk} steps" if args.chunk else "one lpjax.sweep.step",
           "op_self_time_ms_per_step_both_threads": total / args.reps / steps / 1e3,
           "top_lines": table(lines, 30), "functions": table(funcs, 20),
           "op_kinds": table(kinds, 15), "date": time.strftime("%Y-%m-%d")}
    OUT.mkdir(exist_ok=True)
    tag = f"_chunk{args.chunk}" if args.chunk else ""
    (OUT / f"step_profile_N{N}_o{args.order}_{args.precision}{tag}.json").write_text(json.dumps(res, indent=1))
    print(f"{N} particles, K = {K}: step {best * 1e3:.1f} ms, {N / best:.3g} particle-steps/s")
    for title, rows in (("functions", res["functions"]), ("lines", res["top_lines"]), ("op kinds", res["op_kinds"])):
        print(f"-- {title}")
        for r in rows:
            print(f"{r['ms_per_step']:8.2f} ms {100 * r['share']:5.1f}%  {r['what']}")


if __name__ == "__main__":
    main()
