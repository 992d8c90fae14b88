"""Symmetric particle pairs of fixed capacity, compacted from a neighbour set's candidates.

A pair (i, j) is kept when |x_j - x_i| < R_ij, r the search radius that follows the
specific volume (:func:`search_radius`) and R_ij symmetric in i and j
(:func:`pair_radius`), so j is a pair of i exactly when i is a pair of j, which is what
makes pairwise fluxes telescope (:mod:`lpjax.sweep`).

The default, PAIR_RADIUS = 2, is the larger radius capped at twice the smaller,
R_ij = min(max(r_i, r_j), 2 min(r_i, r_j)). Behind a shock the compressed particles'
radii shrink below the spacing of the cold gas ahead; with the smaller radius alone
(``rule="min"``, the default until 2026-12-24) they lose every pair ahead of them, the
empty sectors get vacuum ghosts inside the gas, and Noh's post-shock density comes out at
9.2 instead of 16 (docs/verification.md, "The pair radius at a shock"). The cap bounds a
particle's pair count by the density of particles within twice its own radius, where
the larger radius alone ("max") pairs the hot centre of a blast with every particle its
radius covers. Where the radii are within a factor of 2 of each other (every smooth
flow) the cap is the larger radius.

Candidates come from a jax-md list (:mod:`lpjax.neighbours`) of capacity M; pairs are
compacted into K <= M slots per particle by a prefix sum (no sorting). A particle with
more than K pairs is counted in ``overflow``; the solver raises, reallocates with a larger
K and redoes the chunk: no pair is ever dropped silently.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .eos import safe_sqrt
from .neighbours import Candidates, minimum_image

STEP_SLACK = 1.1  # a step's pair set is found within 1.1 R_ij, then reweighted per sweep

# Search radius in local spacings (Vol^(1/d)): about 20 pairs in 2D, 33 in 3D on a lattice.
KAPPA = {2: 2.5, 3: 2.0}
KAPPA_MIN = 1.5  # below this a lattice particle's one-sided cones hold too few pairs for a linear fit

PAIR_RADIUS = 2.0  # the default rule: R_ij = min(max(r_i, r_j), 2 min(r_i, r_j)) (module docstring)


def pair_cap(rule) -> float:
    """The cap c of a pair radius rule: R_ij = min(max(r_i, r_j), c min(r_i, r_j))
    (:func:`pair_radius`). "min" is c = 1, "max" c = inf, and a number
    c >= 1 is taken as it is."""
    if isinstance(rule, str):
        if rule == "min":
            return 1.0
        if rule == "max":
            return float("inf")
    elif isinstance(rule, (int, float, np.floating, np.integer)) and not isinstance(rule, bool):
        if np.isfinite(rule) and rule >= 1.0:
            return float(rule)
    raise ValueError(f"pair_radius must be 'min', 'max' or a number c >= 1 (R_ij = min(max(r_i, r_j), "
                     f"c min(r_i, r_j))); got {rule!r}")


def pair_radius(ri, rj, rule=PAIR_RADIUS):
    """R_ij of radii ``ri``, ``rj`` (broadcast), symmetric: min(r_i, r_j) (``rule`` "min"),
    max(r_i, r_j) ("max"), or the larger radius capped at c times the smaller,
    min(max(r_i, r_j), c min(r_i, r_j)) (a number c >= 1; :func:`pair_cap`; the default
    PAIR_RADIUS = 2)."""
    c = pair_cap(rule)
    if c == 1.0:
        return jnp.minimum(ri, rj)
    if c == float("inf"):
        return jnp.maximum(ri, rj)
    return jnp.minimum(jnp.maximum(ri, rj), c * jnp.minimum(ri, rj))


def check_pair_radius(rule):
    """The pair radius rule (:func:`pair_radius`), checked: "min", "max", or the cap as a
    float (hashable, a static argument of the compiled chunk)."""
    c = pair_cap(rule)
    return "min" if c == 1.0 else "max" if c == float("inf") else c


class Pairs(NamedTuple):
    j: jnp.ndarray  # (N, K) partner index (0 in empty slots)
    mask: jnp.ndarray  # (N, K) True for a pair
    d: jnp.ndarray  # (N, K, dim) offsets x_j - x_i (0 in empty slots)
    w: jnp.ndarray  # (N, K) Wendland weight W(|d| / R_ij) (0 in empty slots)
    count: jnp.ndarray  # (N,) pairs found before compaction (> K: overflow)


PERIODIC_REACH = 0.45  # in a periodic box, STEP_SLACK r_i stays below this times the box


def search_radius(volume, dim: int, kappa: float | None = None, box=None):
    """r_i = kappa Vol_i^(1/d): for fixed mass, r^{n+1} = r^n (V^{n+1} / V^n)^(1/d)
    (seminar, "Octree Neighbour Search & Variable Neighbour Search").

    In a periodic ``box`` the radius is capped so that STEP_SLACK r_i stays below
    PERIODIC_REACH of the box: a pair then sees one periodic image. Only a particle
    expanded far beyond its neighbours reaches the cap (the hot centre of a blast, whose
    partners are other expanded particles much nearer than its radius)."""
    k = KAPPA[dim] if kappa is None else kappa
    r = k * volume ** (1.0 / dim)
    if box is not None:
        r = jnp.minimum(r, PERIODIC_REACH * min(box) / STEP_SLACK)
    return r


def step_reach(volume, dim: int, kappa: float | None = None, box=None):
    """STEP_SLACK max_i r_i: the farthest a step's pair is looked for
    (:func:`lpjax.sweep.step_pairs`), which the neighbour list must cover
    (:func:`lpjax.neighbours.update`)."""
    return STEP_SLACK * jnp.max(search_radius(volume, dim, kappa, box=box))


def check_kappa(kappa):
    """The search radius in local spacings, checked: None (the default) or a finite number
    >= KAPPA_MIN, returned as a float (a static argument of the compiled step)."""
    if kappa is None:
        return None
    if isinstance(kappa, bool) or not isinstance(kappa, (int, float, np.integer, np.floating)) \
            or not np.isfinite(kappa) or kappa < KAPPA_MIN:
        raise ValueError(f"kappa (search radius in local spacings) must be a number >= {KAPPA_MIN}; got {kappa!r}: "
                         "with fewer, a lattice particle's one-sided stencils hold too few pairs for a fit")
    return float(kappa)


def wendland(q):
    """Wendland C2 weight (1 - q)^4 (1 + 4 q) on q < 1 (Wendland 1995): smooth at the edge
    of the support, so the fits change continuously as pairs enter and leave."""
    t = jnp.clip(1.0 - q, 0.0, 1.0)
    return t ** 4 * (1.0 + 4.0 * q)


def offsets(x, i_rows, j, box=None):
    """x_j - x_i, minimum image in a periodic box."""
    d = x[j] - x[i_rows]
    return d if box is None else minimum_image(d, box)


def compact(x, radius, cand, K: int, box=None, rule: str | float = PAIR_RADIUS) -> Pairs:
    """Pairs within R_ij (:func:`pair_radius` of ``rule``)
    among the candidates ``cand``: an (N, M) index array (padding N) or
    :class:`lpjax.neighbours.Candidates` (cell list and wide part)."""
    band = None
    if isinstance(cand, Candidates):
        cand, narrow, band = cand
    N, M = cand.shape
    valid = cand < N
    jj = jnp.where(valid, cand, 0)
    rows = jnp.arange(N)[:, None]
    d = offsets(x, rows, jj, box)
    dist2 = jnp.sum(d * d, axis=-1)
    R = pair_radius(radius[:, None], radius[jj], rule)
    keep = valid & (dist2 < R * R) & (jj != rows)
    if band is not None:  # the cell list below the band, the wide part from it on
        below = dist2 < jnp.asarray(band, dist2.dtype) ** 2
        keep = keep & jnp.where(jnp.arange(M) < narrow, below, ~below)
    running = prefix_count(keep)
    count = running[:, -1] if M else jnp.zeros(N, jnp.int32)
    slot = running - 1
    slot = jnp.where(keep & (slot < K), slot, K)  # column K collects what is not kept
    rr = jnp.broadcast_to(rows, (N, M))
    j_c = jnp.zeros((N, K + 1), cand.dtype).at[rr, slot].set(jj)[:, :K]
    m_c = jnp.zeros((N, K + 1), bool).at[rr, slot].set(keep)[:, :K]
    return refresh(Pairs(j_c, m_c, None, None, count), x, radius, box, rule)  # offsets and weights


def prefix_count(keep):
    """The running count of True along each row of ``keep`` (N, M), inclusive, int32: a
    kept candidate's slot plus one. A scan over the M columns, each step one (N,) add:
    XLA's CPU cumsum along the rows (a reduce-window, in int64 under x64) took 3 times as
    long at N = 1e4, M = 90 (docs/performance.md, "The pair compaction's running count")."""
    def column(c, k):
        c = c + k
        return c, c

    _, running = jax.lax.scan(column, jnp.zeros(keep.shape[0], jnp.int32), keep.T.astype(jnp.int32))
    return running.T


def refresh(p: Pairs, x, radius, box=None, rule: str | float = PAIR_RADIUS) -> Pairs:
    """The same pairs at new positions and radii: offsets and weights recomputed, a pair
    now beyond R_ij (:func:`pair_radius` of ``rule``) keeping its slot with weight 0. The step finds its
    pairs once (:func:`compact` within STEP_SLACK R_ij) and every sweep refreshes them at
    its mid-sweep positions; a pair that comes within R_ij during a step from beyond
    STEP_SLACK R_ij is missed, with a Wendland weight below 5 (1 - 1/1.1)^4 = 3e-4.
    Symmetric as :func:`compact`: j is a pair of i exactly when i is a pair of j."""
    N = x.shape[0]
    rows = jnp.arange(N)[:, None]
    d = jnp.where(p.mask[..., None], offsets(x, rows, p.j, box), 0.0)
    R = pair_radius(radius[:, None], radius[p.j], rule)
    dist = safe_sqrt(jnp.sum(d * d, axis=-1))
    return p._replace(d=d, w=jnp.where(p.mask, wendland(dist / R), 0.0))


def all_pairs(x, radius, box=None, rule: str | float = PAIR_RADIUS) -> Pairs:
    """The exact O(N^2) twin of :func:`compact`, for tests: every particle a candidate."""
    N = x.shape[0]
    cand = jnp.broadcast_to(jnp.arange(N)[None, :], (N, N))
    return compact(x, radius, cand, N, box, rule)
