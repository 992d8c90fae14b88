"""Generalised finite differences: derivatives from weighted least-squares Taylor fits.

Around particle 0 with neighbour offsets d_i (i = 1..k) and values U_i, fit

    U_i - U_0 = sum_alpha theta_alpha * d_i^alpha / alpha!

for the Taylor coefficients theta (the derivatives at 0) by weighted least squares
(lp-method.md, "Derivatives: generalised finite differences"; seminar slide "Local
Polynomial Fitting"). Unknowns: order 1 has d (the gradient); order 2 adds the second
derivatives (1D: 2 unknowns, 2D: 5, 3D: 9).

The fit matrix depends only on positions, so it is factorised once (QR of the scaled,
weighted matrix) into an operator C (p x k) with theta = C (U_nbrs - U_0); C is applied to
every field on that stencil. Offsets are scaled by the stencil's largest distance to keep
the matrix well conditioned, and C is unscaled afterwards. A stencil whose R factor has a
tiny diagonal is reported as ill conditioned (``ok`` False) rather than silently used.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp


def n_unknowns(dim: int, order: int) -> int:
    if order == 1:
        return dim
    if order == 2:
        return dim + dim * (dim + 1) // 2
    raise ValueError(f"GFD order must be 1 or 2; got {order}")


def monomials(d, order: int):
    """Rows of the Taylor fit for offsets d of shape (k, dim): (k, p).

    Column order: first derivatives (x, y, z), then pure second derivatives
    (xx, yy, zz), then mixed (xy, xz, yz), matching the seminar's
    [theta_1 .. theta_5] = [U_x, U_y, U_xx, U_yy, U_xy] in 2D.
    """
    dim = d.shape[-1]
    cols = [d[:, a] for a in range(dim)]
    if order == 2:
        cols += [0.5 * d[:, a] ** 2 for a in range(dim)]
        cols += [d[:, a] * d[:, b] for a in range(dim) for b in range(a + 1, dim)]
    elif order != 1:
        raise ValueError(f"GFD order must be 1 or 2; got {order}")
    return jnp.stack(cols, axis=-1)


def operator(d, mask, order: int, weights=None, rcond: float = 1e-8):
    """Least-squares derivative operator for one stencil.

    Args:
        d: offsets x_i - x_0, shape (k, dim).
        mask: (k,) bool, False for empty rows (they get zero weight).
        order: 1 or 2.
        weights: optional (k,) non-negative weights (uniform by default, as the
            2017 LP code).
        rcond: a stencil with min|diag R| < rcond * max|diag R| is flagged.

    Returns:
        C of shape (p, k) with theta = C @ (U_nbrs - U_0), and ``ok`` (bool scalar),
        False for a rank-deficient or badly conditioned stencil.
    """
    k, dim = d.shape
    dist = jnp.sqrt(jnp.sum(jnp.where(mask[:, None], d, 0.0) ** 2, axis=-1))
    scale = jnp.max(jnp.where(mask, dist, 0.0))
    scale = jnp.where(scale > 0, scale, 1.0)
    w = jnp.where(mask, 1.0 if weights is None else weights, 0.0)
    sw = jnp.sqrt(w)
    A = monomials(d / scale, order) * sw[:, None]
    p = A.shape[1]
    if k < p:  # fewer rows than unknowns: pad with empty rows (the stencil is flagged)
        A = jnp.concatenate([A, jnp.zeros((p - k, p), A.dtype)])
        sw = jnp.concatenate([sw, jnp.zeros(p - k, sw.dtype)])
    Q, R = jnp.linalg.qr(A)  # (k, p), (p, p) reduced
    diag = jnp.abs(jnp.diagonal(R))
    ok = jnp.min(diag) > rcond * jnp.maximum(jnp.max(diag), 1e-300)
    # Guard the triangular solve of a singular R so no inf/NaN leaks (double where).
    Rsafe = jnp.where(ok, R, jnp.eye(R.shape[0], dtype=R.dtype))
    Cs = jax.scipy.linalg.solve_triangular(Rsafe, Q.T * sw[None, :], lower=False)
    Cs = jnp.where(ok, Cs, 0.0)
    powers = jnp.array([1] * dim + ([2] * (n_unknowns(dim, 2) - dim) if order == 2 else []))
    C = Cs[:, :k] / scale ** powers[:, None]
    return C, ok


def apply(C, df):
    """Derivatives theta = C @ df for differences df = U_nbrs - U_0, shape (k,) or (k, f)."""
    return C @ df


def operators(d, mask, order: int, weights=None, rcond: float = 1e-8):
    """Batched :func:`operator` over particles: d (N, k, dim), mask (N, k) -> C (N, p, k), ok (N,)."""
    if weights is None:
        return jax.vmap(lambda di, mi: operator(di, mi, order, None, rcond))(d, mask)
    return jax.vmap(lambda di, mi, wi: operator(di, mi, order, wi, rcond))(d, mask, weights)
