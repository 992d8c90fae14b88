"""Candidate partners of each particle, and the mirror / periodic images that close a 1D tube.

A candidate list is an (N, M) index array into the "extended" particle set (the real
particles, then their images; padding = its length). It holds every particle within
``reach`` of particle i when it is built; a chunk of steps may use it while

    R max_i h_i(t) + 2 max_i |x_i(t) - x_i(build)| <= reach,

which the integrator records at every step (:mod:`lpjax.sph.integrate`) and the run
checks on the host, rebuilding the list and redoing the chunk when it fails. Nothing is
dropped silently:

- 1D: a window of M particles each side in sorted order (:func:`window_1d`); it is full
  (``overflow``) when the particle M places away is still within reach.
- 2D and 3D: the jax-md cell list of :mod:`lpjax.neighbours` (its own overflow flag).

Images (1D): a wall at x_w mirrors every particle, x' = 2 x_w - x, u' = -u (the standard
mirror ghosts of Libersky et al. 1993); a periodic tube
adds the copies x -+ L. An image carries its source's mass, h, density and energy. A
periodic 2D/3D box uses minimum-image offsets instead.

Images (2D/3D, :func:`wall_images`): each planar wall of a :class:`lpjax.walls.Walls`
(axis-aligned, the fluid where n . x >= c) mirrors every particle across it,
x' = x - 2 (n . x - c) n, with the velocity's normal component reversed,
u' = u - 2 (u . n) n; walls on different axes meeting at a corner add the image mirrored
across both (the corner's own ghosts), so a particle near a corner sees a full
neighbourhood. Every particle is imaged, so the extended set is (1 + images) N long; only
its first N rows are candidates' rows (the forces act on real particles), so the cost is
in the list's rebuilds, not in the steps.
"""
from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..neighbours import minimum_image


class Domain(NamedTuple):
    """Static description: dimension, images ((a, b): x' = a x + b, u' = a u; scalars in
    1D, per-axis tuples in 2D/3D), the periodic box (2D/3D, or None) and, for a periodic
    tube, (x_left, period) (positions are wrapped into it between chunks so that the
    images at -+ L stay the nearest)."""

    dim: int
    images: tuple = ()
    box: tuple | None = None
    period: tuple | None = None

    def n_ext(self, n: int) -> int:
        return n * (1 + len(self.images))


def domain_1d(boundary) -> Domain:
    """Images for a :class:`lpjax.boundary.Boundary`; ValueError for ends SPH lacks."""
    imgs = []
    kinds = (boundary.left, boundary.right)
    if kinds == ("periodic", "periodic"):
        L = float(boundary.period)
        return Domain(1, ((1.0, -L), (1.0, L)), None, (float(boundary.x_left), L))
    for kind, xw, side in ((boundary.left, boundary.x_left, "left"), (boundary.right, boundary.x_right, "right")):
        if kind == "wall":
            imgs.append((-1.0, 2.0 * float(xw)))
        elif kind != "vacuum":
            raise ValueError(f"SPH baseline: the {side} boundary {kind!r} is not implemented "
                             "(valid: wall, periodic, vacuum)")
    return Domain(1, tuple(imgs))


def wall_images(walls) -> tuple:
    """The images ((a, b) per axis) of solid walls (:class:`lpjax.walls.Walls`): one mirror
    per wall, x_a' = 2 c n_a - x_a on the wall's axis a (n = +-e_a), and one per set of
    walls on distinct axes (corners; edges and corners in 3D), the mirrors composed."""
    import itertools

    dim = walls.dim
    mirrors = []
    for n, c in zip(walls.normals, walls.offsets):
        axis = int(np.flatnonzero(np.asarray(n))[0])
        mirrors.append((axis, 2.0 * float(c) * float(n[axis])))
    images = []
    for k in range(1, dim + 1):
        for combo in itertools.combinations(mirrors, k):
            axes = [a for a, _ in combo]
            if len(set(axes)) < k:  # two walls on one axis: a translation, beyond any kernel
                continue
            a, b = [1.0] * dim, [0.0] * dim
            for axis, shift in combo:
                a[axis], b[axis] = -1.0, shift
            images.append((tuple(a), tuple(b)))
    return tuple(images)


def extend(x, u, domain: Domain):
    """Positions and velocities of the extended set (real particles, then each image)."""
    if not domain.images:
        return x, u
    xs, us = [x], [u]
    for a, b in domain.images:
        a, b = jnp.asarray(a, x.dtype), jnp.asarray(b, x.dtype)
        xs.append(a * x + b)
        us.append(a * u)
    return jnp.concatenate(xs), jnp.concatenate(us)


def wrap(x, domain: Domain):
    """Positions back into the periodic box (2D/3D) or tube (1D); unchanged otherwise."""
    if domain.box is not None:
        return jnp.mod(x, jnp.asarray(domain.box, x.dtype))
    if domain.period is not None:
        a, L = domain.period
        return a + jnp.mod(x - a, L)
    return x


def source(n: int, domain: Domain):
    """Index of the real particle each extended particle copies (numpy, static)."""
    return np.tile(np.arange(n), 1 + len(domain.images))


def offsets(x, x_ext, idx, domain: Domain):
    """d_ij = x_i - x_j (N, M, d), r_ij = |d_ij| and the pair mask (False for padding)."""
    ne = x_ext.shape[0]
    valid = idx < ne
    j = jnp.where(valid, idx, 0)
    d = x[:, None, :] - x_ext[j]
    if domain.box is not None:
        d = minimum_image(d, domain.box)
    r2 = jnp.sum(d * d, axis=-1)
    pair = valid & (r2 > 0)  # False also for a non-finite partner: it cannot spread through sums
    r = jnp.where(pair, jnp.sqrt(jnp.where(pair, r2, 1.0)), 0.0)
    return jnp.where(pair[..., None], d, 0.0), r, pair


def displacement(x, x_ref, domain: Domain):
    """max_i |x_i - x_ref_i| (minimum image in a periodic box)."""
    d = x - x_ref
    if domain.box is not None:
        d = minimum_image(d, domain.box)
    return jnp.sqrt(jnp.max(jnp.sum(d * d, axis=-1)))


@functools.partial(jax.jit, static_argnums=1)
def _window(x_ext, n, reach, offs):
    ne = x_ext.shape[0]
    order = jnp.argsort(x_ext)
    rank = jnp.zeros(ne, jnp.int32).at[order].set(jnp.arange(ne, dtype=jnp.int32))
    rk = rank[:n, None] + offs[None, :]  # (n, 2M)
    inside = (rk >= 0) & (rk < ne)
    j = order[jnp.clip(rk, 0, ne - 1)]
    near = inside & (jnp.abs(x_ext[j] - x_ext[:n, None]) < reach)
    idx = jnp.where(near, j, ne)
    edge = jnp.concatenate([rk[:, :1] - 1, rk[:, -1:] + 1], axis=1)  # one beyond the window
    e_in = (edge >= 0) & (edge < ne)
    je = order[jnp.clip(edge, 0, ne - 1)]
    full = jnp.any(e_in & (jnp.abs(x_ext[je] - x_ext[:n, None]) < reach))
    return idx, full, jnp.max(jnp.sum(near, axis=1))


def window_1d(x_ext, n: int, reach: float, M: int):
    """Candidates of the n real particles among the extended 1D positions ``x_ext`` (Ne,):
    all within ``reach``, taken from the M particles each side in sorted order.

    Returns (idx (n, 2M) padding Ne, overflow, the largest candidate count).
    """
    offs = jnp.concatenate([jnp.arange(-M, 0), jnp.arange(1, M + 1)]).astype(jnp.int32)
    idx, full, cnt = _window(x_ext, n, jnp.asarray(reach, x_ext.dtype), offs)
    return idx, bool(full), int(cnt)
