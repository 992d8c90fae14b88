"""Fixed-capacity neighbour sets from jax-md cell lists (2D and 3D).

jax-md's Dense neighbour list is allocated outside jit (it sizes its buffers from the
positions) and updated inside; every update carries overflow flags. The rules lpjax adds
(issue "2D and 3D LP solver"; jax-md issues #165, #195):

- Nothing is dropped silently: :func:`check` raises :class:`NeighbourOverflow` on the host
  whenever a buffer overflowed; the caller reallocates from the state before the chunk
  and redoes it (:func:`reallocate`).
- No silent fall back to all pairs: jax-md quietly builds an O(N^2) candidate list when the
  box is under three cells wide; :func:`allocate` refuses that unless ``allow_all_pairs``
  is set, and says so.
- The cutoff covers the largest search radius (r_i follows the specific volume,
  :func:`follow_volume`), with a skin so that lists are rebuilt rarely; when a radius
  outgrows the cutoff or a particle leaves the cell-list box, :func:`check` says so and
  the set is reallocated.
- A few particles with radii far above the rest (the hot centre of a blast, the front of
  an expansion into vacuum) would make every cell that wide. They are instead listed as
  "wide" (:func:`allocate`'s ``wide``): the cell list covers the cutoff ``c`` of the others,
  and a wide particle also takes every other wide particle as a candidate beyond ``c``
  (:func:`candidates`). When a pair needs |d| < min(r_i, r_j), a pair beyond ``c`` joins
  two wide particles, so the two parts together are complete and do not overlap. (Pairs
  within a larger radius, the solver's default cap of twice the smaller, need more wide
  particles: those whose pair reach the cutoff does not cover; lpjax.solver_nd._allocate,
  docs/method_nd.md.)
"""
from __future__ import annotations

import functools
import warnings

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from typing import NamedTuple

from jax_md import partition, space

from . import dense_list


class NeighbourOverflow(RuntimeError):
    """A fixed-capacity neighbour buffer overflowed, or radii / positions outgrew it."""


class NeighbourSet(eqx.Module):
    """The jax-md list plus its static description; ``idx`` is (N, M), padding index N.

    A pytree whose only leaves are the list's arrays, so it passes through ``jit``.
    """

    nbrs: object  # jax_md.partition.NeighborList
    wide: jnp.ndarray  # (B,) indices of the wide particles (padding N); B = 0: none
    is_wide: jnp.ndarray  # (N,) True for a wide particle
    fn: object = eqx.field(static=True)  # jax_md neighbour_list_fn
    origin: tuple = eqx.field(static=True)  # lower corner of the cell-list box
    box: tuple = eqx.field(static=True)  # box size per axis
    cutoff: float = eqx.field(static=True)  # largest radius the list covers (without skin)
    skin: float = eqx.field(static=True)
    periodic: bool = eqx.field(static=True)
    capacity_multiplier: float = eqx.field(static=True)

    @property
    def idx(self):
        return self.nbrs.idx


def follow_volume(r, V_new, V_old, dim: int):
    """Search radius that follows the specific volume: r (V_new / V_old)^(1/d) (seminar,
    "Octree Neighbour Search & Variable Neighbour Search")."""
    return r * (V_new / V_old) ** (1.0 / dim)


def allocate(x, radius, *, skin: float = 0.25, capacity_multiplier: float = 1.5,
             box=None, periodic: bool = False, allow_all_pairs: bool = False,
             margin: float = 0.5, wide=None, wide_capacity: int | None = None,
             bounds=None) -> NeighbourSet:
    """Allocate a neighbour set whose cutoff covers max(radius) (of the particles not wide).

    Args:
        x: positions (N, d), d = 2 or 3.
        radius: per-particle search radii (N,) (or a scalar).
        skin: extra distance, as a fraction of the cutoff, before a rebuild is needed.
        capacity_multiplier: head room of the per-particle buffer (>= 1.25 as jax-sph).
        box: periodic box size (required when ``periodic``); else the cell-list box is the
            particles' bounding box grown by ``margin`` cutoffs on each side.
        allow_all_pairs: accept the O(N^2) candidate list when the box is under three
            cells wide (otherwise a ValueError says so).
        wide: indices of particles whose radius the cutoff need not cover (they find each
            other beyond it, :func:`candidates`); ``radius`` is then the others' radius.
        wide_capacity: slots for the wide list (>= len(wide); padded with N), so that sets
            reallocated with a few more or fewer wide particles keep their shapes.
        bounds: optional (lower, upper) corners the free-space cell-list box must also
            cover (a differentiated run allocates once for a whole trajectory,
            lpjax.adjoint).
    """
    x = jnp.asarray(x)
    N, dim = x.shape
    if dim not in (2, 3):
        raise ValueError(f"neighbour sets are for 2D and 3D positions; got dimension {dim}")
    if capacity_multiplier < 1.25:
        raise ValueError(f"capacity_multiplier must be >= 1.25; got {capacity_multiplier}")
    r = np.broadcast_to(np.asarray(radius, float), (N,))
    if not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise ValueError("search radii must be finite and > 0")
    cutoff = float(r.max())
    reach = cutoff * (1.0 + skin)
    xh = np.asarray(x, float)
    if periodic:
        if box is None:
            raise ValueError("a periodic neighbour set needs the box size")
        boxv = np.broadcast_to(np.asarray(box, float), (dim,)).copy()
        origin = np.zeros(dim)
    else:
        lo, hi = xh.min(axis=0), xh.max(axis=0)
        if bounds is not None:
            lo = np.minimum(lo, np.asarray(bounds[0], float))
            hi = np.maximum(hi, np.asarray(bounds[1], float))
        origin = lo - margin * reach
        boxv = hi + margin * reach - origin
        boxv = np.maximum(boxv, 3.5 * reach)  # a box of at least three cells
    if not np.all(reach < boxv / 3.0) and not allow_all_pairs:
        raise ValueError(
            f"box {boxv.tolist()} is under three cells of {reach:.4g} wide: jax-md would fall "
            "back to an O(N^2) all-pairs list; pass allow_all_pairs=True to accept it")
    fn = _list_fn(bool(periodic), tuple(map(float, boxv)), cutoff, skin * cutoff, float(capacity_multiplier),
                  jnp.dtype(x.dtype).name)
    with warnings.catch_warnings():
        # jax-md 0.2.29 scatters its int64 candidate indices (x64 on) into an int32 array when it
        # prunes a periodic dense list; the values are below N, so the cast is exact. Only that
        # FutureWarning of jax's scatter is silenced, and only here.
        warnings.filterwarnings("ignore", message="scatter inputs have incompatible types",
                                category=FutureWarning)
        nbrs = fn.allocate(_shift(x, origin, periodic))
    wide = np.unique(np.asarray([] if wide is None else wide, np.int64))
    if wide.size and (wide.min() < 0 or wide.max() >= N):
        raise ValueError(f"wide particle indices must be in [0, {N}); got {wide.min()}..{wide.max()}")
    B = wide.size if wide_capacity is None else int(wide_capacity)
    if B < wide.size:
        raise ValueError(f"wide_capacity {B} is below the {wide.size} wide particles")
    wide_idx = np.full(B, N, np.int32)
    wide_idx[:wide.size] = wide
    is_wide = np.zeros(N, bool)
    is_wide[wide] = True
    return NeighbourSet(nbrs, jnp.asarray(wide_idx), jnp.asarray(is_wide), fn, tuple(map(float, origin)), tuple(map(float, boxv)), cutoff, skin,
                        periodic, float(capacity_multiplier))


CELL_DIVISIONS = {2: 1, 3: 2}  # cells of 1/q of the cutoff (lpjax.dense_list; docs/performance.md)


@functools.lru_cache(maxsize=64)
def _list_fn(periodic, boxv, cutoff, dr_threshold, capacity_multiplier, dtype):
    """One jax-md list function per description: a set reallocated with the same box,
    cutoff and head room holds the same (static) functions, so jitted code that takes it
    is not compiled again (a new function object would be a new static argument)."""
    L = jnp.asarray(boxv, dtype)
    displacement = space.periodic(L)[0] if periodic else space.free()[0]
    if dense_list.has_cells(L, cutoff, dr_threshold):
        # jax-md's Dense list, built one neighbouring cell at a time (the same list; the
        # one-piece build held 14 GB in 3D at 1e5 particles: lpjax.dense_list)
        # in 3D on cells of half the cutoff: the same candidates, 1.4 to 1.7 times faster to build
        return dense_list.neighbor_list(displacement, L, cutoff, dr_threshold, capacity_multiplier,
                                        divisions=CELL_DIVISIONS.get(len(boxv), 1))
    return partition.neighbor_list(displacement, L, cutoff, dr_threshold=dr_threshold,
                                   capacity_multiplier=capacity_multiplier, format=partition.Dense,
                                   disable_cell_list=False)


def _shift(x, origin, periodic):
    return x if periodic else x - jnp.asarray(origin, x.dtype)


def update(nset: NeighbourSet, x, reach=None) -> NeighbourSet:
    """Update inside jit (no reallocation); overflow shows in :func:`check`.

    ``reach``: the largest distance at which a pair is needed now (STEP_SLACK r_i of the
    particles; None: the cutoff). The cutoff has head room for radii that grow, so the
    list stays complete for a particle displacement of up to (cutoff (1 + skin) - reach) / 2
    since its build, more than jax-md's skin / 2; the list is rebuilt only past that
    (:func:`lpjax.dense_list.neighbor_list`). A set with wide particles keeps jax-md's
    test: their rows take the cell list's pairs up to the cutoff itself (:func:`candidates`)."""
    y = _shift(x, nset.origin, nset.periodic)
    if reach is None or nset.wide.shape[0] or not getattr(nset.nbrs.update_fn, "takes_reach", False):
        return eqx.tree_at(lambda s: s.nbrs, nset, nset.nbrs.update(y))
    return eqx.tree_at(lambda s: s.nbrs, nset, nset.nbrs.update(y, reach=reach))


def overflowed(nset: NeighbourSet):
    """A boolean array: a buffer of the set overflowed (the neighbour list's or the cell
    list's). jax-md's ``did_buffer_overflow`` is its uint8 error code masked by both bits
    (1: neighbour list, 2: cell list), not a bool; combined with bools by ``&`` it is
    bitwise, and ``True & 2`` is 0: a cell-list overflow (a compressed region outgrowing
    the cell capacity, whose dropped particles then miss their nearest pairs) went
    unnoticed inside jit."""
    return nset.nbrs.did_buffer_overflow != 0


def check(nset: NeighbourSet, x=None, radius=None) -> None:
    """Host check after a chunk: raise NeighbourOverflow naming what outgrew its buffer."""
    if bool(overflowed(nset)):
        raise NeighbourOverflow("neighbour buffer overflowed (a particle has more neighbours "
                                "than the capacity allocated): reallocate")
    if radius is not None and float(jnp.max(radius)) > nset.cutoff:
        raise NeighbourOverflow(f"a search radius ({float(jnp.max(radius)):.4g}) outgrew the "
                                f"list's cutoff ({nset.cutoff:.4g}): reallocate")
    if x is not None and not nset.periodic:
        xs = np.asarray(x) - np.asarray(nset.origin)
        if np.any(xs < 0) or np.any(xs >= np.asarray(nset.box)):
            raise NeighbourOverflow("a particle left the cell-list box: reallocate")


def reallocate(nset: NeighbourSet, x, radius) -> NeighbourSet:
    """A new set for positions x and radii, with the same skin, head room and periodicity."""
    return allocate(x, radius, skin=nset.skin, capacity_multiplier=nset.capacity_multiplier,
                    box=nset.box if nset.periodic else None, periodic=nset.periodic)


def minimum_image(d, box):
    """Offsets d wrapped to the nearest periodic image in a box of size ``box``."""
    L = jnp.asarray(box, d.dtype)
    return d - L * jnp.round(d / L)


class Candidates(NamedTuple):
    """Candidate partners (N, M + B), padding N: the cell list's M columns, valid below
    ``band``, then the B wide particles (only in a wide particle's row), valid from ``band``
    on. ``band`` None: no wide part (B = 0)."""

    idx: jnp.ndarray
    narrow: int
    band: float | None


def candidates(nset: NeighbourSet) -> Candidates:
    """The set's candidates: the cell list, plus the wide list in the rows of wide
    particles (module docstring)."""
    idx = nset.idx
    N, M = idx.shape
    B = nset.wide.shape[0]
    if B == 0:
        return Candidates(idx, M, None)
    extra = jnp.where(nset.is_wide[:, None], nset.wide[None, :].astype(idx.dtype), N)
    return Candidates(jnp.concatenate([idx, extra], axis=1), M, nset.cutoff)


def offsets(nset: NeighbourSet, x):
    """Candidate offsets x_j - x_i (N, M, d), minimum-image in a periodic box, and the
    (N, M) validity mask (False for padding)."""
    idx = nset.idx
    N = x.shape[0]
    valid = idx < N
    j = jnp.where(valid, idx, 0)
    d = x[j] - x[:, None, :]
    if nset.periodic:
        d = minimum_image(d, nset.box)
    return jnp.where(valid[..., None], d, 0.0), valid
