"""Generalised finite differences: derivatives from weighted least-squares Taylor fits.

Around particle 0 with neighbour offsets d_i (i = 1..k) and values U_i, fit

    U_i - U_0 = sum_alpha theta_alpha * d_i^alpha / alpha!

for the Taylor coefficients theta (the derivatives at 0) by weighted least squares
(lp-method.md, "Derivatives: generalised finite differences"; seminar slide "Local
Polynomial Fitting"). Unknowns: order 1 has d (the gradient); order 2 adds the second
derivatives (1D: 2 unknowns, 2D: 5, 3D: 9).

The fit matrix depends only on positions, so it is factorised once (a thin QR of the
scaled, weighted matrix, :func:`small_qr`) into an operator C (p x k) with theta = C (U_nbrs - U_0); C is applied to
every field on that stencil. Offsets are scaled by the stencil's largest distance to keep
the matrix well conditioned, and C is unscaled afterwards. A stencil whose R factor has a
tiny diagonal is reported as ill conditioned (``ok`` False) rather than silently used.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from .eos import safe_sqrt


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
    dist = safe_sqrt(jnp.sum(jnp.where(mask[:, None], d, 0.0) ** 2, axis=-1))
    scale = jnp.max(jnp.where(mask, dist, 0.0))
    scale = jnp.where(scale > 0, scale, 1.0)
    w = jnp.where(mask, 1.0 if weights is None else weights, 0.0)
    sw = safe_sqrt(w)
    A = monomials(d / scale, order) * sw[:, None]
    Q, R = small_qr(A)
    diag = jnp.abs(jnp.diagonal(R))
    ok = jnp.min(diag) > rcond * jnp.maximum(jnp.max(diag), jnp.finfo(A.dtype).tiny)
    Cs = back_substitute(R, Q.T * sw[None, :], ok)
    powers = jnp.array([1] * dim + ([2] * (n_unknowns(dim, 2) - dim) if order == 2 else []))
    C = Cs / scale ** powers[:, None]
    return C, ok


def small_qr(A):
    """Thin QR of a small (k, p) matrix by Gram-Schmidt applied twice (CGS2).

    Written out column by column (p <= 9) in plain array operations instead of LAPACK:
    a vmapped batch of tiny QRs is then fused elementwise work, and it avoids jaxlib
    0.10.2's batched CPU LAPACK kernels, which deadlock when two of them run at once on a
    small thread pool (docs/performance.md, "Threads"). Twice-applied Gram-Schmidt is
    orthogonal to working precision for the well-scaled matrices GFD builds. A column
    that is (numerically) dependent on the previous ones gets a zero diagonal in R and a
    zero column in Q, which :func:`operator` flags; no NaN is produced, values or
    gradients (double ``where``).
    """
    k, p = A.shape
    qs, rcols = [], []
    for j in range(p):
        v = A[:, j]
        r = jnp.zeros(p, A.dtype)
        if qs:
            Qj = jnp.stack(qs, axis=1)  # (k, j)
            for _ in range(2):
                c = Qj.T @ v
                v = v - Qj @ c
                r = r.at[:j].add(c)
        nrm2 = jnp.sum(v * v)
        col_scale = jnp.sum(A[:, j] * A[:, j])
        keep = nrm2 > (1e3 * jnp.finfo(A.dtype).eps) ** 2 * jnp.maximum(col_scale, jnp.finfo(A.dtype).tiny)
        nrm = jnp.where(keep, jnp.sqrt(jnp.where(keep, nrm2, 1.0)), 0.0)
        qs.append(jnp.where(keep, v / jnp.where(keep, nrm, 1.0), 0.0))
        rcols.append(r.at[j].set(nrm))
    return jnp.stack(qs, axis=1), jnp.stack(rcols, axis=1)


def back_substitute(R, B, ok):
    """Solve R X = B for upper-triangular R (p, p), B (p, k); zero where not ``ok``."""
    p = R.shape[0]
    diag = jnp.diagonal(R)
    good = ok & jnp.all(diag != 0)
    dsafe = jnp.where(good, diag, 1.0)
    rows = [None] * p
    for i in range(p - 1, -1, -1):
        acc = B[i]
        for j in range(i + 1, p):
            acc = acc - R[i, j] * rows[j]
        rows[i] = acc / dsafe[i]
    return jnp.where(good, jnp.stack(rows), 0.0)


def apply(C, df):
    """Derivatives theta = C @ df for differences df = U_nbrs - U_0, shape (k,) or (k, f)."""
    return C @ df


def operators(d, mask, order: int, weights=None, rcond: float = 1e-8):
    """Batched :func:`operator` over particles: d (N, k, dim), mask (N, k) -> C (N, p, k), ok (N,)."""
    if weights is None:
        return jax.vmap(lambda di, mi: operator(di, mi, order, None, rcond))(d, mask)
    return jax.vmap(lambda di, mi, wi: operator(di, mi, order, wi, rcond))(d, mask, weights)
