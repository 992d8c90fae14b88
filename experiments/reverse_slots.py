"""A pair gather's pullback as a gather (through reverse slots) against XLA's scatter-add
(docs/calibration.md, "What is left"): the idea tried on 2026-12-22, not kept.

    python experiments/reverse_slots.py

Differentiated, a gather f[j] over the (N, K) pair slots transposes to a scatter-add.
With symmetric pairs (j is a pair of i exactly when i is a pair of j, as lpjax.pairs
makes them) the transpose is also a gather: particle m collects g[j[m, k'], rev[m, k']]
over its own slots, rev[m, k'] the slot that m holds in the row of j[m, k'], plus the
empty slots' cotangents at index 0 (where they point). This script times jax.grad of a
function of 12 gathers of (N, 2) fields, N = 800 (the quick powder scene's count) and
K = 40, written three ways: the plain gather (XLA's scatter-add), the custom pullback
with the reverse slots found in its forward rule (an (N, K, K) match), and the custom
pullback with them precomputed. It prints the times (best of 5 x 50 calls) and checks
that the three gradients agree.
"""
from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

N, K = 800, 40


def symmetric_pairs(seed=0, radius=2.7):
    """Every pair within ``radius`` of a random cloud of unit density, each row shuffled;
    empty slots hold index 0 and mask False, as lpjax.pairs.compact leaves them."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(size=(N, 2)) * np.sqrt(N)
    d2 = ((x[:, None] - x[None]) ** 2).sum(-1)
    np.fill_diagonal(d2, np.inf)
    j, m = np.zeros((N, K), np.int32), np.zeros((N, K), bool)
    for i in range(N):
        nb = np.nonzero(d2[i] < radius ** 2)[0]
        rng.shuffle(nb)
        assert len(nb) <= K, len(nb)
        j[i, :len(nb)], m[i, :len(nb)] = nb, True
    return jnp.asarray(j), jnp.asarray(m), rng


def reverse_slots(j, mask):
    """rev[i, k]: the slot of i in the row of j[i, k] (an (N, K, K) match)."""
    hit = (j[j] == jnp.arange(j.shape[0])[:, None, None]) & mask[j]
    return jnp.argmax(hit, axis=-1).astype(j.dtype)


def _gather_bwd(res, g):
    j, mask, rev = res
    n, k = j.shape
    back = g.reshape((n * k,) + g.shape[2:])[j * k + rev]
    s = mask.reshape(mask.shape + (1,) * (g.ndim - 2))
    cot = jnp.sum(jnp.where(s, back, 0.0), axis=1)
    return cot.at[0].add(jnp.sum(jnp.where(s, 0.0, g), axis=(0, 1))), None, None


def make_gathers(rev_fixed):
    @jax.custom_vjp
    def found(f, j, mask):
        return f[j]

    found.defvjp(lambda f, j, mask: (f[j], (j, mask, reverse_slots(j, mask))), _gather_bwd)

    @jax.custom_vjp
    def given(f, j, mask):
        return f[j]

    given.defvjp(lambda f, j, mask: (f[j], (j, mask, rev_fixed)), _gather_bwd)
    return {"scatter-add (XLA)": lambda f, j, mask: f[j], "reverse slots, found": found,
            "reverse slots, precomputed": given}


def work(gather, f, h, j, mask):
    out = 0.0
    for r in range(6):
        a = gather(f * (1 + 0.1 * r), j, mask)
        b = gather(h + r, j, mask)
        out = out + jnp.sum(jnp.where(mask[..., None], jnp.sin(a - f[:, None]) * b, 0.0))
    return out


def best(fn, *args, calls=50, repeats=5):
    jax.block_until_ready(fn(*args))
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(calls):
            out = fn(*args)
        jax.block_until_ready(out)
        times.append((time.perf_counter() - t) / calls)
    return min(times)


def main():
    jax.config.update("jax_enable_x64", True)
    j, mask, rng = symmetric_pairs()
    f, h = jnp.asarray(rng.normal(size=(N, 2))), jnp.asarray(rng.normal(size=(N, 2)))
    print(f"N = {N}, K = {K}, {float(mask.sum(1).mean()):.1f} pairs a particle")
    grads = {}
    for name, gather in make_gathers(reverse_slots(j, mask)).items():
        grad = jax.jit(jax.grad(lambda f, h, j, m, g=gather: work(g, f, h, j, m), argnums=(0, 1)))
        fwd = jax.jit(lambda f, h, j, m, g=gather: work(g, f, h, j, m))
        grads[name] = grad(f, h, j, mask)
        print(f"{name:28s} gradient {1e3 * best(grad, f, h, j, mask):7.2f} ms   "
              f"forward {1e3 * best(fwd, f, h, j, mask):6.2f} ms")
    ref = grads["scatter-add (XLA)"]
    for name, g in grads.items():
        err = max(float(jnp.max(jnp.abs(a - b))) for a, b in zip(g, ref))
        print(f"{name:28s} max |gradient - scatter-add's| = {err:.1e}")


if __name__ == "__main__":
    main()
