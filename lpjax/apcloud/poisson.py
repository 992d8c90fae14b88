"""Poisson solve on computational nodes: matrix-free BiCGSTAB, Dirichlet and free space.

Solves  lap u = f  (electrostatics f = -rho / eps0, gravity f = 4 pi G rho) for the
interior-node values, the boundary-node values g being given:

    sum_k a_ik (u_k - u_i) = f_i   (i interior; u_k = g_k for boundary nodes k)    (3)

with the GFD coefficients a of :mod:`.laplacian`. The unknowns are the interior values;
the boundary part moves to the right-hand side. The nonsymmetric system is solved by
Jacobi-preconditioned BiCGSTAB (van der Vorst 1992) in a ``lax.while_loop``, wrapped in
``lax.custom_linear_solve`` so gradients come by the implicit-function rule (one adjoint
solve) rather than by unrolling the iterations (AP-Cloud solves its sparse GFD system with
a Krylov method, Wang, Samulyak et al. 2016, section 3).

Boundaries:
* ``"dirichlet"``: g given (a function of position or values);
* ``"free"`` (open): g from the direct sum of the free-space Green's function over the
  node charges Q_j = f_j V_j,   g(x) = sum_j Q_j G(x - x_j),   G = ln r / (2 pi) in 2D,
  G = -1 / (4 pi r) in 3D (lap G = delta) (the paper's treatment of open boundaries:
  boundary values from the charge; exact for the discrete charge, so the only error is
  the quadrature of the source).
"""
from __future__ import annotations

import jax.numpy as jnp
from jax import lax

from . import laplacian

BOUNDARIES = ("dirichlet", "free")


def green(r, dim):
    """Free-space Green's function of the Laplacian (lap G = delta) at distance r > 0."""
    if dim == 2:
        return jnp.log(r) / (2 * jnp.pi)
    if dim == 3:
        return -1.0 / (4 * jnp.pi * r)
    raise ValueError(f"dimension must be 2 or 3; got {dim}")


def direct_sum(x_eval, x_src, Q, chunk=256):
    """g(x) = sum_j Q_j G(x - x_j) at x_eval (M, d), chunked over x_eval (no self term:
    evaluation points must not coincide with sources)."""
    dim = x_eval.shape[1]
    M = x_eval.shape[0]
    nb = -(-M // chunk)
    pad = nb * chunk - M
    xe = jnp.concatenate([x_eval, jnp.broadcast_to(x_eval[:1], (pad, dim))]).reshape(nb, chunk, dim)

    def block(xb):
        r = jnp.sqrt(jnp.sum((xb[:, None, :] - x_src[None]) ** 2, axis=-1))
        return green(r, dim) @ Q

    return lax.map(block, xe).reshape(-1)[:M]


def bicgstab(A, b, M, tol, maxiter):
    """Preconditioned BiCGSTAB from x0 = 0 until |r| <= tol |b|. M: the preconditioner
    applied to a vector. Returns x, (iterations, relative residual)."""
    bn = jnp.sqrt(jnp.vdot(b, b))
    bn_safe = jnp.where(bn > 0, bn, 1.0)
    z = jnp.zeros_like(b)
    one = jnp.ones((), b.dtype)

    def cond(s):
        x, r, rh, p, v, rho, alpha, om, it = s
        return (jnp.sqrt(jnp.vdot(r, r)) > tol * bn_safe) & (it < maxiter)

    def safe(a, c):
        return a / jnp.where(c == 0, 1e-300, c)

    def body(s):
        x, r, rh, p, v, rho, alpha, om, it = s
        rho_n = jnp.vdot(rh, r)
        beta = safe(rho_n, rho) * safe(alpha, om)
        p = r + beta * (p - om * v)
        ph = M(p)
        v = A(ph)
        alpha = safe(rho_n, jnp.vdot(rh, v))
        s_ = r - alpha * v
        sh = M(s_)
        t = A(sh)
        om = safe(jnp.vdot(t, s_), jnp.vdot(t, t))
        x = x + alpha * ph + om * sh
        r = s_ - om * t
        return x, r, rh, p, v, rho_n, alpha, om, it + 1

    init = (z, b, b, z, z, one, one, one, jnp.zeros((), jnp.int32))
    x, r, *_, it = lax.while_loop(cond, body, init)
    return x, (it, jnp.sqrt(jnp.vdot(r, r)) / bn_safe)


def solve(st: laplacian.Stencils, f, g, tol=1e-10, maxiter=5000):
    """Solve (3) for the interior values.

    Args:
        st: interior-node stencils; their neighbour indices address [interior, boundary].
        f: (N,) source at the interior nodes.
        g: (B,) boundary-node values.

    Returns:
        u (N,), and info (iterations, relative residual) of the forward solve.
    """
    n = st.lap.shape[0]
    g = jnp.asarray(g)

    def full(u_int, gb):
        return jnp.concatenate([u_int, gb])

    def A(u):
        return laplacian.apply(st.lap, st.nbr, full(u, jnp.zeros_like(g)), n)

    rhs = f - laplacian.apply(st.lap, st.nbr, full(jnp.zeros(n, f.dtype), g), n)
    dg = laplacian.diagonal(st.lap)
    dinv = 1.0 / jnp.where(dg == 0, 1.0, dg)

    def prec(v):
        return dinv * v

    def _solve(mv, b):
        return bicgstab(mv, b, prec, tol, maxiter)

    u, (it, res) = lax.custom_linear_solve(A, rhs, _solve, transpose_solve=_solve, has_aux=True)
    return u, (it, res)


def boundary_values(kind, x_b, value=None, x_src=None, Q=None):
    """Boundary-node values for ``"dirichlet"`` (``value``: callable on (B, d) points or an
    array) or ``"free"`` (direct sum of charges Q at x_src)."""
    if kind not in BOUNDARIES:
        raise ValueError(f"unknown boundary {kind!r}; valid: {', '.join(BOUNDARIES)}")
    if kind == "dirichlet":
        if value is None:
            raise ValueError("dirichlet boundary needs value= (a function of position or an array)")
        return jnp.asarray(value(x_b) if callable(value) else value)
    if x_src is None or Q is None:
        raise ValueError("free boundary needs the source positions x_src and charges Q")
    return direct_sum(jnp.asarray(x_b), jnp.asarray(x_src), jnp.asarray(Q))
