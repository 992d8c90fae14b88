"""The pair compaction's running count along the candidate rows (lpjax.pairs.compact):
ways to write it, timed (docs/performance.md, "The pair compaction's running count").

    python experiments/prefix_count.py [--n 10000] [--m 90]

A random boolean (N, M) array (30% True, about a 2D step's share of kept candidates),
each variant jitted with lpjax's compiler options; best of 5 x 50 calls, all checked
equal to jnp.cumsum. Writes experiments/results/prefix_count_N{N}_M{M}.json.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import lpjax
from lpjax import compiler
from lpjax.pairs import prefix_count

OUT = Path(__file__).parent / "results"


def _best(f, a, n=50, rounds=5):
    jax.block_until_ready(f(a))
    best = np.inf
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(n):
            r = f(a)
        jax.block_until_ready(r)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--m", type=int, default=90)
    args = ap.parse_args()
    lpjax.set_precision("float64")
    keep = jnp.asarray(np.random.default_rng(0).uniform(size=(args.n, args.m)) < 0.3)
    variants = {
        "jnp.cumsum (the compaction before; int64 under x64)": lambda k: jnp.cumsum(k, axis=1),
        "jnp.cumsum, int32": lambda k: jnp.cumsum(k, axis=1, dtype=jnp.int32),
        "lax.associative_scan, int32": lambda k: jax.lax.associative_scan(jnp.add, k.astype(jnp.int32), axis=1),
        "pairs.prefix_count (lax.scan over the columns, int32)": prefix_count,
    }
    ref = np.cumsum(np.asarray(keep), axis=1)
    rows = []
    for name, f in variants.items():
        fj = compiler.jit(f)
        assert np.array_equal(np.asarray(fj(keep)), ref), name
        rows.append({"variant": name, "ms": 1e3 * _best(fj, keep)})
        print(f"{rows[-1]['ms']:7.3f} ms  {name}", flush=True)
    OUT.mkdir(exist_ok=True)
    res = {"N": args.n, "M": args.m, "rows": rows, "date": time.strftime("%Y-%m-%d"),
           "devices": str(jax.devices())}
    (OUT / f"prefix_count_N{args.n}_M{args.m}.json").write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
