"""Does sharding the particles over two CPU devices use this machine's two cores better?
(issue 3's throughput; docs/performance.md, "Two cores, cone weights, blocks, pair slots").

    python experiments/host_devices.py [--n 100] [--rounds 30]

The bench's 2D problem (bench_nd.py: the Yee vortex, periodic, n x n particles, order 2,
float64) and one jitted lpjax.sweep.step (the step's pair set and its three sweeps),
compiled twice in one process with lpjax's compiler options: once on one CPU device, and
once with the state and the candidates sharded along the particle axis over two devices
(``--xla_force_host_platform_device_count=2``, set here before jax is imported; XLA's
SPMD partitioner splits the step and inserts the gathers across the halves). The rounds
alternate the two programs, one timed call each; both run the same step from the same
state, and their positions are compared. Writes
experiments/results/host_devices_N{N}.json.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

OUT = Path(__file__).parent / "results"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100, help="particles per side (n^2 in all)")
    ap.add_argument("--rounds", type=int, default=30)
    args = ap.parse_args()
    os.environ["XLA_FLAGS"] = os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2"
    import jax
    import numpy as np
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    import lpjax
    from lpjax import geometry, neighbours, problems_nd, solver_nd, sweep

    lpjax.set_precision("float64")
    prob = problems_nd.yee_vortex(args.n, precision="float64")
    st, eos, box = prob.state, prob.eos, tuple(float(b) for b in prob.box)
    nset, K = solver_nd._allocate(st, box)
    cand = neighbours.candidates(nset)
    dt = sweep.stable_dt(st, eos, sweep.step_pairs(st, cand, K, box), 0.4, box)

    def step(s, c, dt):
        return sweep.step(s, eos, c, dt, 0, order=2, limiter="extremum", K=K, box=box, surfaces=False,
                          closure=geometry.CLOSURE_ITERS)[0]

    mesh = Mesh(np.array(jax.devices()[:2]), ("p",))

    def shard(a):  # along the particle axis; scalars and static fields as they are
        if not hasattr(a, "ndim") or a.ndim == 0:
            return a
        return jax.device_put(a, NamedSharding(mesh, PartitionSpec("p", *([None] * (a.ndim - 1)))))

    st2, cand2 = jax.tree.map(shard, st), jax.tree.map(shard, cand)
    jitted = jax.jit(step, compiler_options=lpjax.compiler.options())
    one, two = jitted.lower(st, cand, dt).compile(), jitted.lower(st2, cand2, dt).compile()
    x1, x2 = jax.block_until_ready(one(st, cand, dt)).x, jax.block_until_ready(two(st2, cand2, dt)).x
    t1, t2 = [], []
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        jax.block_until_ready(one(st, cand, dt))
        t1.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        jax.block_until_ready(two(st2, cand2, dt))
        t2.append(time.perf_counter() - t0)
    row = {"N": int(st.n), "K": K, "rounds": args.rounds,
           "one_device_step_ms": {"median": 1e3 * statistics.median(t1), "min": 1e3 * min(t1)},
           "two_devices_step_ms": {"median": 1e3 * statistics.median(t2), "min": 1e3 * min(t2)},
           "positions_max_difference": float(np.max(np.abs(np.asarray(x1) - np.asarray(x2)))),
           "machine": platform.platform(), "cpus": os.cpu_count(), "date": time.strftime("%Y-%m-%d %H:%M")}
    print(json.dumps(row, indent=1))
    path = OUT / f"host_devices_N{st.n}.json"
    path.write_text(json.dumps(row, indent=1) + "\n")
    print("wrote", path)


if __name__ == "__main__":
    main()
