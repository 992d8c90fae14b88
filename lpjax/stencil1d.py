"""One-sided GFD derivatives of particle fields in 1D.

The left stencil of particle j is (j-1, j-2, ...), the right one (j+1, j+2, ...): one
neighbour a side for first order, two for second order, as in the authors' 1D codes
(lp-method.md, "Second order"). Derivatives come from :mod:`lpjax.gfd`, vmapped over
particles, with one operator per stencil applied to all fields at once.
"""
from __future__ import annotations

import jax.numpy as jnp

from . import gfd


def one_sided(x, fields, idx, order: int):
    """Left and right one-sided Taylor coefficients at particles ``idx``.

    Args:
        x: padded positions (M,).
        fields: padded fields (M, F).
        idx: (n,) particle indices with ``order`` neighbours on each side.
        order: 1 (gradient from one neighbour a side) or 2 (first and second derivative
            from a quadratic fit through two neighbours a side).

    Returns:
        (left, right), each of shape (n, p, F) with p = order: [f_x] or [f_x, f_xx].
    """
    shifts = jnp.arange(1, order + 1)
    out = []
    for sign in (-1, 1):
        nb = idx[:, None] + sign * shifts[None, :]  # (n, k)
        d = (x[nb] - x[idx][:, None])[..., None]  # (n, k, 1)
        C, _ = gfd.operators(d, jnp.ones(nb.shape, bool), order)  # (n, p, k)
        df = fields[nb] - fields[idx][:, None, :]  # (n, k, F)
        out.append(jnp.einsum("npk,nkf->npf", C, df))
    return out[0], out[1]
