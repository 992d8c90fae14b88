"""Least-squares geometry of a particle's neighbourhood: free-surface ghosts, the
linear GFD fit matrix and the pair "areas" that make the LP fluxes conservative.

Linear GFD fit (lp-method.md, "Derivatives"): around particle i with pair offsets d_ij
and weights w_ij, the gradient of a field f is

    grad f_i = G_i^{-1} sum_j w_ij d_ij (f_j - f_i),     G_i = sum_j w_ij d_ij d_ij^T,

exact for linear fields. Writing the volume integral of a gradient with these
coefficients and symmetrising it gives pair vectors (the least-squares "effective faces"
of meshless finite volumes: Lanson & Vila, SIAM J. Numer. Anal. 46 (2008) 1912; Hopkins,
MNRAS 450 (2015) 53)

    A_ij = w_ij (Vol_i G_i^{-1} + Vol_j G_j^{-1}) d_ij = -A_ji,

with sum_j A_ij (d_ij / 2)^T = Vol_i I (a linear field's flux sums to its gradient times the
volume). Antisymmetry makes every pair flux telescope: mass, momentum and energy are
conserved to round-off. On a lattice with nearest neighbours A_ij is the face between i
and j (area h^(d-1)).

Free surfaces (lp-method.md, "Free surfaces"): the neighbourhood is split into sectors
(2D: eight of 45 degrees; 3D: the 14 directions of the cube's faces and corners); a sector
with no pair gets a vacuum ghost row one local spacing h_i = Vol_i^(1/d) into it. Ghost
rows complete G_i, and each ghost is a face A_ig = 2 w_ig Vol_i G_i^{-1} d_ig through which
the particle meets vacuum (pressure 0, its own velocity: the seminar's vacuum ghost).
An isolated particle is all ghosts; collinear particles in 2D get ghosts on both sides of
their line, so G_i stays invertible. A G_i that is still badly conditioned (no ghosts: a
periodic box or ``surfaces=False``) is flagged (``ill``), counted by the solver, and its
particle falls back to first order with the pseudo-inverse of G_i: it fits along the
directions its pairs span, so a line of particles is the 1D scheme.
"""
from __future__ import annotations

import functools
import itertools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .pairs import Pairs, wendland
from .walls import wall_ghosts

COND_TOL = 1e-6  # det(G) / (tr G / d)^d below this: badly conditioned


def sector_directions(dim: int) -> np.ndarray:
    """Unit vectors of the sectors: 2D eight at 45 degrees, 3D 14 (faces and corners)."""
    if dim == 2:
        a = np.arange(8) * np.pi / 4
        return np.stack([np.cos(a), np.sin(a)], axis=1)
    if dim == 3:
        faces = [s * np.eye(3)[k] for k in range(3) for s in (1.0, -1.0)]
        corners = [np.array(c) / np.sqrt(3.0) for c in itertools.product((1.0, -1.0), repeat=3)]
        return np.array(faces + corners)
    raise ValueError(f"sectors are defined in 2D and 3D; got dimension {dim}")


class Geometry(NamedTuple):
    Ginv: jnp.ndarray  # (N, d, d) inverse of the fit matrix (where ill: its pseudo-inverse)
    E: jnp.ndarray  # (N, d, d) Vol_i G_i^{-1}
    ill: jnp.ndarray  # (N,) badly conditioned fit
    ghost: jnp.ndarray  # (N, S) empty sector that holds a vacuum ghost
    ghost_d: jnp.ndarray  # (N, S, d) ghost offsets
    ghost_w: jnp.ndarray  # (N, S) ghost weights (0 where no ghost)
    wall: jnp.ndarray | None = None  # (N, S) ghost behind a solid wall (its mirror image)
    wall_n: jnp.ndarray | None = None  # (N, S, d) that wall's normal into the fluid

    @property
    def surface(self):
        return jnp.any(self.ghost, axis=1)


def _inverse(G):
    """Inverse of small symmetric matrices (N, d, d) by cofactors, with a conditioning
    measure det / (tr / d)^d (1 for a multiple of I, 0 for a singular matrix)."""
    d = G.shape[-1]
    if d == 2:
        a, b, c = G[:, 0, 0], G[:, 0, 1], G[:, 1, 1]
        det = a * c - b * b
        adj = jnp.stack([jnp.stack([c, -b], -1), jnp.stack([-b, a], -1)], -2)
    else:
        cof = [[None] * 3 for _ in range(3)]
        for r in range(3):
            for s in range(3):
                r1, r2 = [k for k in range(3) if k != r]
                s1, s2 = [k for k in range(3) if k != s]
                cof[r][s] = (-1) ** (r + s) * (G[:, r1, s1] * G[:, r2, s2] - G[:, r1, s2] * G[:, r2, s1])
        det = G[:, 0, 0] * cof[0][0] + G[:, 0, 1] * cof[0][1] + G[:, 0, 2] * cof[0][2]
        adj = jnp.stack([jnp.stack([cof[s][r] for s in range(3)], -1) for r in range(3)], -2)
    tr = jnp.trace(G, axis1=-2, axis2=-1) / d
    scale = jnp.where(tr > 0, tr, 1.0) ** d
    ok = (det > COND_TOL * scale) & (tr > 0)
    inv = jnp.where(ok[:, None, None], adj / jnp.where(ok, det, 1.0)[:, None, None], 0.0)
    return inv, ~ok


PINV_TOL = 1e-3  # a direction of G weaker than this times its largest eigenvalue is dropped


def _pseudo_inverse(G, ill):
    """Pseudo-inverse of the fits that are badly conditioned: the eigen-directions of G_i
    above PINV_TOL of its largest eigenvalue are inverted, the rest dropped, so a rank-
    deficient neighbourhood (all pairs on a line) fits along the directions it spans, as
    the 1D scheme does along a line of particles. The well-conditioned rows get a
    stand-in with distinct eigenvalues, so the eigen-decomposition's derivative stays
    finite there."""
    d = G.shape[-1]
    stand_in = jnp.diag(jnp.arange(1.0, d + 1.0, dtype=G.dtype))
    lam, Q = jnp.linalg.eigh(jnp.where(ill[:, None, None], G, stand_in))
    keep = lam > PINV_TOL * jnp.max(lam, axis=-1, keepdims=True)
    inv_lam = jnp.where(keep, 1.0 / jnp.where(keep, lam, 1.0), 0.0)
    return jnp.einsum("nab,nb,ncb->nac", Q, inv_lam, Q)


def build(pairs: Pairs, volume, radius, surfaces: bool = True, x=None, walls=None) -> Geometry:
    """Ghosts in empty sectors (when ``surfaces``), G_i and its inverse for every particle.

    With ``walls`` (:class:`lpjax.walls.Walls`, positions ``x``), a ghost behind a wall is
    a mirror ghost (``wall``); without ``surfaces`` only those are kept."""
    N, K, dim = pairs.d.shape
    w, d = pairs.w, pairs.d
    G = moments(w, d)
    dirs = jnp.asarray(sector_directions(dim), d.dtype)  # (S, d)
    S = dirs.shape[0]
    h = volume ** (1.0 / dim)
    wall = wall_n = None
    if surfaces or walls is not None:
        sec = jnp.argmax(jnp.einsum("nka,sa->nks", d, dirs), axis=-1)  # nearest direction
        occupied = jnp.any(pairs.mask[..., None] & (w[..., None] > 0)
                           & (sec[..., None] == jnp.arange(S)), axis=1)
        ghost = ~occupied
        ghost_d = h[:, None, None] * dirs[None]
        if walls is not None:
            wall, wall_n = wall_ghosts(walls, x, ghost, ghost_d)
            if not surfaces:
                ghost = wall
        ghost_w = jnp.where(ghost, wendland(h / radius)[:, None], 0.0)
        G = G + jnp.einsum("ns,nsa,nsb->nab", ghost_w, ghost_d, ghost_d)
    else:
        ghost = jnp.zeros((N, S), bool)
        ghost_d = jnp.zeros((N, S, dim), d.dtype)
        ghost_w = jnp.zeros((N, S), d.dtype)
    Ginv, ill = _inverse(G)
    Ginv = jax.lax.cond(jnp.any(ill), lambda: jnp.where(ill[:, None, None], _pseudo_inverse(G, ill), Ginv),
                        lambda: Ginv)
    return Geometry(Ginv, volume[:, None, None] * Ginv, ill, ghost, ghost_d, ghost_w, wall, wall_n)


def component(a, axis, dim: int = -1):
    """``a``'s ``axis`` component along its array dimension ``dim``; ``axis`` a Python int
    or a traced integer (the Strang sweeps of one step share one trace, their axes traced:
    :func:`lpjax.sweep.step`)."""
    dim = dim % a.ndim
    if isinstance(axis, int):
        return jax.lax.index_in_dim(a, axis, dim, keepdims=False)
    return jax.lax.dynamic_index_in_dim(a, axis, dim, keepdims=False)


def with_component(a, axis, v):
    """``a`` (..., d) with its last dimension's ``axis`` component replaced by ``v`` (...,),
    ``axis`` an int or traced (a selection: the other components are untouched)."""
    return jnp.where(jnp.arange(a.shape[-1]) == axis, v[..., None], a)


def pair_area(pairs: Pairs, geo: Geometry, axis):
    """The ``axis`` component of A_ij = w_ij (E_i + E_j) d_ij, (N, K); exactly -A_ji."""
    Ea = component(geo.E, axis, 1)  # (N, d)
    Esum = Ea[:, None, :] + Ea[pairs.j]
    return pairs.w * jnp.sum(Esum * pairs.d, axis=-1)


def ghost_area(geo: Geometry, axis):
    """The ``axis`` component of the vacuum faces A_ig = 2 w_ig E_i d_ig, (N, S)."""
    return 2.0 * geo.ghost_w * jnp.einsum("nb,nsb->ns", component(geo.E, axis, 1), geo.ghost_d)


def gradient(pairs: Pairs, geo: Geometry, f):
    """Linear GFD gradient of fields f (N,) or (N, F): (N, d) or (N, d, F),

        grad f_i = G_i^-1 sum_j w_ij d_ij (f_j - f_i) = sum_j c_ij (f_j - f_i),
        c_ij = w_ij G_i^-1 d_ij,

    component by component in 2D (:func:`by_components`)."""
    one = f.ndim == 1
    F = f[:, None] if one else f
    df = F[pairs.j] - F[:, None, :]
    if by_components(pairs.d):
        g = jnp.stack([coefficient_sums(cb, df) for cb in fit_coefficients(pairs.w, pairs.d, geo.Ginv)], 1)
    else:
        g = jnp.einsum("nab,nbf->naf", geo.Ginv, jnp.einsum("nk,nka,nkf->naf", pairs.w, pairs.d, df))
    return g[..., 0] if one else g


CONE = 5.0  # the 2017 LP code's one-sided cone: 5 |d_a| >= |d_t|


def cone_mask(pairs: Pairs, axis: int, side: int):
    """Pairs on ``side`` (+1, -1) of particle i along ``axis`` inside the wide cone."""
    da = side * pairs.d[..., axis]
    others = [t for t in range(pairs.d.shape[-1]) if t != axis]
    trans = jnp.max(jnp.abs(pairs.d[..., others]), axis=-1)
    return pairs.mask & (da > 0) & (CONE * da >= trans) & (pairs.w > 0)


def field_differences(pairs: Pairs, f):
    """f_j - f_i over the pairs, (N, K, F) for fields f (N, F): gathered once and shared by
    the one-sided fits of every axis and side, so that differentiated, their cotangents
    add up before the one transpose of the gather (a scatter-add)."""
    return f[pairs.j] - f[:, None, :]


def one_sided_derivative(pairs: Pairs, f, axis: int, side: int, df=None):
    """The ``axis`` derivative of fields f (N, F) from a linear GFD fit on the one-sided cone
    stencil (lp-method.md, "One-sided stencils in 2D/3D"); 0 (and ``ok`` False) where that
    side has too few or degenerate rows, as at a free surface. ``df``: the
    :func:`field_differences` of f (gathered here when None)."""
    w = jnp.where(cone_mask(pairs, axis, side), pairs.w, 0.0)
    return cone_fit(w, pairs.d, field_differences(pairs, f) if df is None else df, axis)


def _matvec(M, v):
    """M v for stacks of small matrices (N, d, d) and vectors (N, d), as products and sums
    (XLA's CPU dot is slow on such batches)."""
    return jnp.sum(M * v[:, None, :], axis=-1)


def by_components(d) -> bool:
    """Whether the pair sums over offsets d (N, K, dim) are written as products and sums,
    one component of d at a time, each sum over the pairs' own (last) axis: in 2D. An
    einsum over (N, K, dim) compiles to XLA CPU dots batched over the N particles, slow
    for 2 x 2 matrices; in 3D the einsums were measured faster (docs/performance.md, "The
    pair sums component by component in 2D")."""
    return d.shape[-1] == 2


def moments(w, d):
    """G_i = sum_k w_k d_k d_k^T, (N, dim, dim), for weights w (N, K) and offsets d (N, K, dim)
    (:func:`by_components` in 2D)."""
    if not by_components(d):
        return jnp.einsum("nk,nka,nkb->nab", w, d, d)
    dim = d.shape[-1]
    dc = [d[..., a] for a in range(dim)]
    wd = [w * x for x in dc]
    G = [[None] * dim for _ in range(dim)]
    for a in range(dim):
        for b in range(a, dim):
            G[a][b] = G[b][a] = jnp.sum(wd[a] * dc[b], axis=1)
    return jnp.stack([jnp.stack(row, -1) for row in G], -2)


def fit_coefficients(w, d, Ginv, rows=None):
    """The coefficients c_ij,b = w_ij (G_i^-1 d_ij)_b of a linear GFD fit, one (N, K) array
    per row b of G_i^-1 in ``rows`` (all by default): the fit's derivative along b is
    sum_j c_ij,b (f_j - f_i)."""
    dim = d.shape[-1]
    dc = [d[..., a] for a in range(dim)]
    return [w * sum(Ginv[:, b, a, None] * dc[a] for a in range(dim))
            for b in (range(dim) if rows is None else rows)]


def coefficient_sums(c, df):
    """sum_j c_ij (f_j - f_i) for each field: (N, F) from coefficients c (N, K) and field
    differences df (N, K, F), one field at a time (the 2D form of :func:`fit_coefficients`)."""
    return jnp.stack([jnp.sum(c * df[..., k], axis=1) for k in range(df.shape[-1])], -1)


def _cone_fit(w, d, df, axis):
    Ginv, ill = _inverse(moments(w, d))
    if not by_components(d):
        rhs = jnp.einsum("nk,nka,nkf->naf", w, d, df)
        return jnp.einsum("nb,nbf->nf", Ginv[:, axis, :], rhs), ~ill, Ginv
    c, = fit_coefficients(w, d, Ginv, (axis,))
    return coefficient_sums(c, df), ~ill, Ginv


@functools.partial(jax.custom_vjp, nondiff_argnums=(3,))
def cone_fit(w, d, df, axis: int):
    """The ``axis`` row of a linear GFD fit with weights w (N, K) (0 off the stencil) on
    offsets d (N, K, dim) to field differences df = f_j - f_i (N, K, F):

        D_i = g_i . sum_k w_k d_k df_k,   g_i = row ``axis`` of G_i^-1,
        G_i = sum_k w_k d_k d_k^T,

    and ``ok`` (G_i well conditioned; else D_i = 0). Its pullback is written by hand, in
    elementwise operations on the pairs (plain reverse mode of the fit costs several times
    the fit). With c_k = w_k g.d_k, the cotangent Dbar and b = G^-1 gbar:

        dfbar_k = c_k Dbar,   cbar_k = Dbar . df_k,
        gbar = sum_k cbar_k w_k d_k,   Gbar = -g b^T  (from d(G^-1) = -G^-1 dG G^-1),
        wbar_k = cbar_k g.d_k - (g.d_k)(b.d_k),
        dbar_k = cbar_k w_k g - w_k (g (b.d_k) + b (g.d_k)).

    The gather f_j - f_i stays outside (:func:`field_differences`): the fits of one field
    share it, and its transpose, a scatter-add, runs once for all of them.
    """
    return _cone_fit(w, d, df, axis)[:2]


def _cone_fit_fwd(w, d, df, axis):
    D, ok, Ginv = _cone_fit(w, d, df, axis)
    return (D, ok), (w, d, df, Ginv)


def _cone_fit_bwd(axis, res, cts):
    w, d, df, Ginv = res
    D_bar = cts[0]
    g = Ginv[:, axis, :]  # (N, dim)
    gd = jnp.sum(d * g[:, None, :], axis=-1)  # (N, K)
    c = w * gd
    df_bar = c[..., None] * D_bar[:, None, :]  # (N, K, F)
    c_bar = jnp.sum(df * D_bar[:, None, :], axis=-1)  # (N, K)
    cw = c_bar * w
    b = _matvec(Ginv, jnp.sum(cw[..., None] * d, axis=1))
    bd = jnp.sum(d * b[:, None, :], axis=-1)
    w_bar = c_bar * gd - gd * bd
    d_bar = (cw - w * bd)[..., None] * g[:, None, :] - c[..., None] * b[:, None, :]
    return w_bar, d_bar, df_bar


cone_fit.defvjp(_cone_fit_fwd, _cone_fit_bwd)


CLOSURE_ITERS = 20  # Jacobi sweeps of the closure correction (docs/method_nd.md)


def close(pairs: Pairs, A, fixed, iters: int = CLOSURE_ITERS):
    """Close the pair areas of one axis, locally: A_ij + w_ij (lam_j - lam_i), with lam
    the ``iters``-th Jacobi iterate of the graph-Laplacian problem

        sum_j w_ij (lam_i - lam_j) = b_i = sum_j A_ij     (particles not ``fixed``),
        lam_i = 0                                         (``fixed``: free surface, jumps),

    that is the truncated Neumann series lam = sum_{m < iters} (S^-1 W)^m S^-1 b,
    S_i = sum_j w_ij. A stays exactly antisymmetric (conservation is untouched) and the
    closure residual sum_j A_ij, which a uniform pressure turns into a force, is smoothed
    away where it is particle-level noise.

    Why: the least-squares areas close only to the order to which the particles' volumes
    match their configuration. In a shear flow the residual grows to a few percent, and the
    background pressure acting on it is noise that held the Yee vortex at first order.
    Why not everywhere: the residual is also the restoring force that keeps particles
    ordered behind a shock. Closing it there let particles clump behind the 2D Sod shock,
    so the sweep fixes (lam = 0) the particles at a pressure jump that are being
    compressed or are only on its low side (:func:`lpjax.sweep.closure_fixed_at_jump`).
    Each Jacobi sweep reaches one pair further, so ``iters`` bounds how far a correction
    spreads, and the default was chosen by measurement
    (docs/method_nd.md, "Closure of the areas"). A fixed count is reverse-mode
    differentiable.
    """
    w = jnp.where(pairs.mask, pairs.w, 0.0)
    free = ~fixed
    b = jnp.where(free, jnp.sum(A, axis=1), 0.0)
    S = jnp.sum(w, axis=1)
    Sinv = jnp.where(free & (S > 0), 1.0 / jnp.where(S > 0, S, 1.0), 0.0)

    lam = jacobi(w, Sinv, b, pairs.j, iters)
    return A + w * (lam[pairs.j] - lam[:, None])


def _sweep(w, Sinv, b, j, lam):
    """One Jacobi sweep: (lam', q) with q = b + W lam and lam' = S^-1 q."""
    q = b + jnp.sum(w * lam[j], axis=1)
    return Sinv * q, q


@functools.partial(jax.custom_vjp, nondiff_argnums=(4,))
def jacobi(w, Sinv, b, j, iters: int):
    """lam_iters of the Jacobi iteration lam_{k+1} = S^-1 (b + W lam_k), lam_0 = 0, with
    W the pair weights w (N, K) at partners j (N, K) and S^-1 = ``Sinv`` (N,).

    W must be symmetric over the pairs: j is a pair of i exactly when i is a pair of j,
    with the same weight. The pair sets of :mod:`lpjax.pairs` are (their criterion and the
    Wendland weight of the pair distance are symmetric), which is what makes the fluxes
    telescope; ``tests/test_pullbacks.py`` checks it on a cell list's pairs.

    Its pullback is written by hand (reverse mode of the loop would stack the (N, K)
    gather lam_k[j] of every sweep and carry an (N, K) accumulator). For a cotangent
    mu_iters of lam_iters, the adjoint recursion runs backwards over k,

        s_k = S^-1 mu_{k+1},   mu_k = W^T s_k = W s_k,

    the transpose taken as a gather over the partners (W symmetric; a scatter-add, its
    general form, costs three times as much on CPU). The recursion carries only mu; after
    it, from the stacked s_k and mu_{k+1},

        b_bar = sum_k s_k,   Sinv_bar = sum_k mu_{k+1} q_k,   w_bar_ij = sum_k s_k,i lam_k,j,

    with q_k = b + W lam_k stored by the forward pass (iters, N) and lam_k = S^-1 q_{k-1}."""
    return jax.lax.fori_loop(0, iters, lambda _, lam: _sweep(w, Sinv, b, j, lam)[0], jnp.zeros_like(b))


def _jacobi_fwd(w, Sinv, b, j, iters):
    lam, qs = jax.lax.scan(lambda lam, _: _sweep(w, Sinv, b, j, lam), jnp.zeros_like(b), None, length=iters)
    return lam, (w, Sinv, j, qs)


def _jacobi_bwd(iters, res, mu):
    w, Sinv, j, qs = res
    if iters == 0:
        return jnp.zeros_like(w), jnp.zeros_like(Sinv), jnp.zeros_like(mu), None

    def back(mu, _):  # mu_{k+1} -> mu_k
        return jnp.sum(w * (Sinv * mu)[j], axis=1), mu

    # mus[k] = mu_{k+1}, k = 0 .. iters - 1 (mu_0 is not needed: lam_0 = 0 is a constant)
    mu1, mus = jax.lax.scan(back, mu, None, length=iters - 1, reverse=True)
    mus = jnp.concatenate([mu1[None], mus])
    s = Sinv * mus  # s_k
    lams = Sinv * qs[:-1]  # lam_k, k = 1 .. iters - 1 (lam_0 = 0 adds nothing to w_bar)
    w_bar = jnp.einsum("nkm,mn->nk", lams.T[j], s[1:])
    return w_bar, jnp.sum(mus * qs, axis=0), jnp.sum(s, axis=0), None


jacobi.defvjp(_jacobi_fwd, _jacobi_bwd)


def close_exact(pairs: Pairs, A, fixed, iters: int):
    """Close the pair areas of one axis to solver precision: A_ij + w_ij (lam_j - lam_i)
    with lam from ``iters`` Jacobi-preconditioned conjugate-gradient iterations on the
    graph-Laplacian problem of :func:`close` (lam = 0 on ``fixed`` particles). The
    system is symmetric positive semi-definite; in a periodic box its null space is the
    constants, and b (sum_j A_ij, whose total vanishes by antisymmetry) is orthogonal to
    it, so CG converges; once the preconditioned residual is at round-off the iterate is
    held (CG continued past convergence on the singular system drifts). A fixed count
    keeps it reverse-mode differentiable."""
    w = jnp.where(pairs.mask, pairs.w, 0.0)
    free = ~fixed
    b = jnp.where(free, jnp.sum(A, axis=1), 0.0)
    S = jnp.sum(w, axis=1)
    Minv = jnp.where(free & (S > 0), 1.0 / jnp.where(S > 0, S, 1.0), 0.0)

    def L(lam):
        lam = jnp.where(free, lam, 0.0)
        return jnp.where(free, S * lam - jnp.sum(w * lam[pairs.j], axis=1), 0.0)

    z0 = Minv * b
    rz0 = jnp.sum(b * z0)
    stop = (10 * jnp.finfo(b.dtype).eps) ** 2 * rz0  # converged: further steps only add round-off

    def cg(_, carry):
        lam, r, p, rz = carry
        go = rz > stop
        Lp = L(p)
        pLp = jnp.sum(p * Lp)
        alpha = jnp.where(go & (pLp > 0), rz / jnp.where(pLp > 0, pLp, 1.0), 0.0)
        lam = lam + alpha * p
        r = r - alpha * Lp
        z = Minv * r
        rz1 = jnp.where(go, jnp.sum(r * z), rz)
        beta = jnp.where(rz > 0, rz1 / jnp.where(rz > 0, rz, 1.0), 0.0)
        return lam, r, jnp.where(go, z + beta * p, p), rz1

    lam, *_ = jax.lax.fori_loop(0, iters, cg, (jnp.zeros_like(b), b, z0, rz0))
    return A + w * (lam[pairs.j] - lam[:, None])
