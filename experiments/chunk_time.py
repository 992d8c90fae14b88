"""Time the 2D solver's compiled chunk on the Yee vortex: the number an A/B of two commits
compares (docs/performance.md, "The CFL step on the pair set").

Allocates the neighbour set and K as ``solver_nd.run`` does, compiles a chunk of 16 steps,
runs it once, then times four more chunks (the state moves on) and prints ms per step,
their median, particle-steps/s and a checksum of the final state (equal checksums: the
two commits computed the same steps).

    python experiments/chunk_time.py [n] [order]        (n^2 particles; default 100, 2)

A/B against an older commit, alternating processes on the same machine:

    git worktree add /tmp/old OLD_COMMIT
    for i in 1 2 3; do PYTHONPATH=/tmp/old python experiments/chunk_time.py; python experiments/chunk_time.py; done
"""
import statistics
import sys
import time

import lpjax

lpjax.set_precision("float64")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from lpjax import geometry, problems_nd, solver_nd  # noqa: E402

n = int(sys.argv[1]) if len(sys.argv) > 1 else 100
order = int(sys.argv[2]) if len(sys.argv) > 2 else 2
chunk = 16
prob = problems_nd.yee_vortex(n, precision="float64")
st, eos = prob.state, prob.eos
box = tuple(float(b) for b in prob.box)
nset, K = solver_nd._allocate(st, box)
print(lpjax.__file__, "K", K, "M", nset.idx.shape[1])
fn = solver_nd._chunk_fn(order, "extremum", K, box, False, chunk, True, geometry.CLOSURE_ITERS)


def call(s, ns):
    out = fn(s, ns, eos, jnp.asarray(0.0), jnp.asarray(1e9), jnp.asarray(0.4), jnp.asarray(0, jnp.int32))
    jax.block_until_ready(out)
    if int(out[3]) != 0:
        raise RuntimeError(f"the chunk stopped with status {int(out[3])}")
    return out


t0 = time.perf_counter()
out = call(st, nset)
print("first chunk (compile + run) s", round(time.perf_counter() - t0, 1))
walls = []
s, ns = out[0], out[1]
for _ in range(4):
    t0 = time.perf_counter()
    out = call(s, ns)
    walls.append(time.perf_counter() - t0)
    s, ns = out[0], out[1]
med = statistics.median(walls)
print("ms/step", [round(1e3 * w / chunk, 1) for w in walls], "median", round(1e3 * med / chunk, 1),
      "particle-steps/s", round(st.n * chunk / med))
print("checksum", float(jnp.sum(s.u ** 2)), float(jnp.sum(s.x)))
