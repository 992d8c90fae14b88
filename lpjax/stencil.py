"""One-sided LP stencils in 2D and 3D, of fixed capacity, from a neighbour set.

For the sweep along axis a, the "right" stencil of particle i takes candidates with
d_a > 0 inside a wide cone (5 |d_a| >= |d_t| for every transverse axis t, as the 2017 LP
code), within the particle's search radius, balanced between the transverse half-planes
(2D: d_t >= 0 and d_t < 0; 3D: the four quadrants of the two transverse axes) and taken
nearest first; the "left" stencil mirrors it (lp-method.md, "One-sided stencils in
2D/3D"). Selection uses ``lax.top_k`` on masked distances: integer choices carry no
gradient, the offsets and so the GFD operators built on them do. Empty slots are masked.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .neighbours import minimum_image

CONE = 5.0


class Stencil(NamedTuple):
    idx: jnp.ndarray  # (N, k) neighbour indices (0 where empty)
    mask: jnp.ndarray  # (N, k) True for a filled row
    d: jnp.ndarray  # (N, k, dim) offsets x_j - x_i (0 where empty)


def _groups(d, axis: int):
    """Group id (0 .. 2^(dim-1) - 1) of each offset by the signs of its transverse parts."""
    dim = d.shape[-1]
    g = jnp.zeros(d.shape[:-1], jnp.int32)
    bit = 0
    for t in range(dim):
        if t == axis:
            continue
        g = g + (d[..., t] < 0).astype(jnp.int32) * (1 << bit)
        bit += 1
    return g


def one_sided(cand_idx, cand_d, cand_ok, radius, axis: int, side: int, k: int) -> Stencil:
    """The one-sided stencil of every particle for ``axis`` and ``side`` (+1 right, -1 left).

    Args:
        cand_idx: (N, M) candidate indices; cand_d: (N, M, dim) offsets; cand_ok: (N, M).
        radius: (N,) search radii.
        k: rows per stencil, split evenly between the transverse groups (k must be a
            multiple of 2^(dim-1)).
    """
    N, M, dim = cand_d.shape
    ngroups = 1 << (dim - 1)
    if k % ngroups:
        raise ValueError(f"stencil size k={k} must be a multiple of {ngroups} in {dim}D")
    per = k // ngroups
    da = side * cand_d[..., axis]
    trans = jnp.max(jnp.abs(jnp.delete(cand_d, axis, axis=-1)), axis=-1)
    dist2 = jnp.sum(cand_d * cand_d, axis=-1)
    ok = cand_ok & (da > 0) & (CONE * da >= trans) & (dist2 <= radius[:, None] ** 2)
    grp = _groups(cand_d, axis)
    idxs, masks = [], []
    for g in range(ngroups):
        sel = ok & (grp == g)
        score = jnp.where(sel, -dist2, -jnp.inf)
        top, pos = jax.lax.top_k(score, per)  # nearest first
        idxs.append(jnp.take_along_axis(cand_idx, pos, axis=1))
        masks.append(jnp.isfinite(top))
    idx = jnp.concatenate(idxs, axis=1)
    mask = jnp.concatenate(masks, axis=1)
    idx = jnp.where(mask, idx, 0)
    return Stencil(idx, mask, None)


def with_offsets(st: Stencil, x, box=None) -> Stencil:
    """Fill the offsets x_j - x_i of a stencil (minimum image in a periodic box)."""
    d = x[st.idx] - x[:, None, :]
    if box is not None:
        d = minimum_image(d, box)
    return st._replace(d=jnp.where(st.mask[..., None], d, 0.0))
