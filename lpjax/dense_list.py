"""jax-md's Dense neighbour list, built one neighbouring cell at a time (lean in memory).

``jax_md.partition.neighbor_list(..., format=Dense)`` builds a list from its cell list in
one piece. It gathers, for every particle, the ids and positions of all 3^d neighbouring
cells at once, as (N, 3^d C) and (N, 3^d C, d) arrays, where C is the cell capacity. It
then computes their distances, gathers the positions a second time to prune, and
compacts with a scatter of the same size. In 3D at 1e5 particles, with the cutoff lpjax's
solver allocates (C = 96, 2592 slots a particle), each of these arrays is 1 to 6 GB. A step
that may rebuild its list holds them all (XLA allocates both branches of the skin test's
``lax.cond``): the update needed 13.1 GB of temporaries, the whole run peaked at 14 GB,
and one rebuild took 16 s (docs/performance.md, "The neighbour rebuild, cell by cell").

:func:`neighbor_list` returns the same ``NeighborListFns`` with the same ``NeighborList``
and the same list, index for index. It uses the same cell list (``partition.cell_list``)
and goes through the same neighbouring cells in the same order (``_neighboring_cells_arr``).
It keeps a candidate when its squared distance is below (cutoff + skin)^2 and it is
neither the particle itself nor an empty slot. The list is the candidates in that order,
padded with N. The difference is that it loops over the 3^d cells (``lax.fori_loop``) and
appends each cell's survivors to the (N, M) list, so the largest temporary array is one
cell's (N, C, d) positions. Its cell-list function is made once per list function (jax-md
makes a new one, a static field of the list, at every allocation, so jitted code taking
a reallocated list compiled again). The overflow bits (list and cell list) and the skin test
(rebuild when a particle has moved more than skin / 2) are jax-md's. The update also takes
the distance the pairs need now (``reach`` <= cutoff, the keyword lpjax's
:func:`lpjax.neighbours.update` passes): it then rebuilds only when a particle has moved
more than (cutoff + skin - reach) / 2, which is exact (a pair within ``reach`` now was
within reach + 2 max|moved| at the build) and, with the cutoff's head room for growing
radii, makes rebuilds about half as frequent (docs/performance.md).
``tests/test_neighbours.py`` checks the list against jax-md's own, in 2D and 3D, periodic
and free, and checks that the overflow bits are set.

With ``divisions`` q > 1 the cells are 1/q of the cutoff (plus skin) and a particle's
candidates come from the (2 q + 1)^d cells around its own: the same candidates per row, in
another order, from fewer distance tests. lpjax uses q = 2 in 3D, where a rebuild at 1e5
particles went from 11.1 s to 6.6 s and its temporaries from 344 MB to 50 MB
(docs/performance.md, "Half-size cells in 3D").

It relies on jax-md 0.2.29's internals (``cell_list``, ``_neighboring_cells_arr``,
``NeighborList``, ``PartitionError``), which is why jax-md is pinned. It covers only
what lpjax uses: a Dense format, self excluded, a cell list at least three cells wide,
and no fractional coordinates or per-call box.
"""
from __future__ import annotations

import itertools

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax_md import partition, space

i32 = jnp.int32


def _shifts(dim: int, divisions: int):
    """Offsets of the neighbouring cells: jax-md's 3^d (``_neighboring_cells_arr``, in its
    order) for cells of the cutoff, (2 q + 1)^d for cells of 1/q of it."""
    if divisions == 1:
        return partition._neighboring_cells_arr(dim)
    r = range(-divisions, divisions + 1)
    return jnp.array(list(itertools.product(r, repeat=dim)), i32)


def _candidates(cl, position, width: int, cutoff_sq, metric_sq, divisions: int = 1):
    """The Dense list of width ``width`` from cell list ``cl``, and the largest occupancy
    (jax-md's ``cell_list_candidate_fn``, ``mask_self_fn`` and ``prune_neighbor_list_dense``
    in one pass per neighbouring cell; cells of 1/``divisions`` of the cutoff)."""
    N, dim = position.shape
    cc = cl.id_buffer.shape[dim]
    buf_shape = cl.id_buffer.shape[:dim]
    cells_per_side = jnp.array(buf_shape[::-1], i32)
    shifts = _shifts(dim, divisions)
    hash_mult_vals = [1]
    for i in range(1, dim):
        hash_mult_vals.append(hash_mult_vals[-1] * buf_shape[dim - i])
    hash_mult = jnp.array(hash_mult_vals, dtype=i32)
    flat_ids = cl.id_buffer.reshape((-1, cc))
    flat_pos = cl.position_buffer.reshape((-1, cc, dim))
    d = space.map_bond(metric_sq)
    me = jnp.arange(N, dtype=i32)[:, None]

    def one_cell(s, carry):
        out, filled = carry
        shifted = jnp.mod(cl.particle_cell_id + shifts[s][None, :], cells_per_side[None, :])
        cell = jnp.sum(shifted * hash_mult, axis=1)
        ids = flat_ids[cell]  # (N, C)
        pos = flat_pos[cell]  # (N, C, d)
        dR = d(jnp.broadcast_to(position[:, None, :], pos.shape).reshape(-1, dim),
               pos.reshape(-1, dim)).reshape(N, cc)
        keep = (dR < cutoff_sq) & (ids < N) & (ids != me)
        rank = jnp.cumsum(keep, axis=1, dtype=i32)
        dest = jnp.where(keep, filled[:, None] + rank - 1, width)  # width: dropped
        out = out.at[me, dest].set(ids, mode="drop")
        return out, filled + rank[:, -1]

    out = jnp.full((N, width), N, i32)
    out, filled = lax.fori_loop(0, shifts.shape[0], one_cell, (out, jnp.zeros(N, i32)))
    return out, jnp.max(filled)


def _cell_list_fns(box, minimum_cell_size, cl_fn):
    """jax-md's cell-list allocation (``cl_fn.allocate``) as two jitted functions: the
    fullest cell's count (``partition._estimate_cell_capacity`` before its multiplier, on
    the same cell dimensions) and the cell list of a given capacity (``cl_fn.update``, which
    jax-md's allocate calls with that capacity). Dispatched eagerly, the allocation's
    operations were each compiled on their own, for every new particle count: 2 to 7 s
    of a small 2D run's compile time on this machine."""
    box_np = np.asarray(box)
    if box_np.ndim == 1:
        box_np = box_np.reshape((1, -1))  # as partition.cell_list keeps it
    min_np = np.asarray(minimum_cell_size)
    dim = box_np.size
    cell_size = partition._cell_dimensions(dim, box_np, min_np)[1]
    fill = jax.jit(lambda x: jnp.max(partition.count_cell_filling(x, box_np, cell_size)))
    place = jax.jit(cl_fn.update, static_argnums=1)
    return fill, place


def has_cells(box, r_cutoff: float, dr_threshold: float) -> bool:
    """jax-md's test for a cell list: every side holds three cells of r_cutoff +
    dr_threshold (in float32, as jax-md computes it). Then it also holds 2 q + 1 cells of
    1/q of that, so no neighbouring cell is visited twice."""
    return bool(jnp.all(r_cutoff + dr_threshold < partition.f32(box) / 3.0))


def neighbor_list(displacement, box, r_cutoff: float, dr_threshold: float,
                  capacity_multiplier: float = 1.25, divisions: int = 1) -> partition.NeighborListFns:
    """Dense neighbour-list functions equal to ``partition.neighbor_list(displacement, box,
    r_cutoff, dr_threshold, capacity_multiplier=..., format=Dense)`` with a cell list (the
    box at least three cells of r_cutoff + dr_threshold wide), built lean (module
    docstring).

    ``divisions`` q > 1: cells of 1/q of r_cutoff + dr_threshold, and the (2 q + 1)^d cells
    around a particle's. The list holds the same candidates per row, in another order, and
    its distance tests shrink from 3^d C slots a particle to (2 q + 1)^d C_q, C_q about
    C / q^d: 1500 rather than 2592 in 3D at q = 2 (docs/performance.md, "Half-size cells in 3D")."""
    if not (isinstance(divisions, int) and divisions >= 1):
        raise ValueError(f"divisions must be an integer >= 1; got {divisions!r}")
    box = partition.f32(lax.stop_gradient(box))
    r_cutoff = lax.stop_gradient(r_cutoff)
    dr_threshold = lax.stop_gradient(dr_threshold)
    cutoff = r_cutoff + dr_threshold
    cutoff_sq = cutoff ** 2
    threshold_sq = (dr_threshold / partition.f32(2)) ** 2
    always_rebuild = dr_threshold == 0
    metric_sq = partition._displacement_or_metric_to_metric_sq(displacement)
    if not has_cells(box, r_cutoff, dr_threshold):
        raise ValueError(f"box {box.tolist()} is under three cells of {float(cutoff):.4g} wide: "
                         "jax-md's list then takes all pairs, which this one does not build")
    cl_fn = partition.cell_list(box, cutoff / divisions, capacity_multiplier)
    build = jax.jit(_candidates, static_argnums=(2, 4, 5))
    fill, place = _cell_list_fns(box, cutoff / divisions, cl_fn)

    def make(position, err, cl, idx, occupancy, max_occupancy):
        err = err.update(partition.PEC.CELL_LIST_OVERFLOW, cl.did_buffer_overflow)
        err = err.update(partition.PEC.NEIGHBOR_LIST_OVERFLOW, occupancy > max_occupancy)
        return partition.NeighborList(idx, position, err, cl.cell_capacity, max_occupancy,
                                      partition.NeighborListFormat.Dense, cutoff, cl_fn, update_fn)

    def allocate_fn(position, extra_capacity: int = 0):
        N, dim = position.shape
        # jax-md's cl_fn.allocate(position, extra_capacity), in two compiled programs
        # rather than some 20 eagerly dispatched operations (each compiled on its own)
        cl = place(position, int(int(fill(position)) * capacity_multiplier) + extra_capacity)
        width = (2 * divisions + 1) ** dim * cl.cell_capacity
        idx, occupancy = build(cl, position, width, cutoff_sq, metric_sq, divisions)
        max_occupancy = min(int(occupancy * capacity_multiplier + extra_capacity), width, N - 1)
        err = partition.PartitionError(jnp.zeros((), jnp.uint8))
        return make(position, err, cl, idx[:, :max_occupancy], occupancy, max_occupancy)

    def rebuild(position, nbrs):
        cl = cl_fn.update(position, nbrs.cell_list_capacity)
        idx, occupancy = _candidates(cl, position, nbrs.max_occupancy, cutoff_sq, metric_sq, divisions)
        return make(position, nbrs.error, cl, idx, occupancy, nbrs.max_occupancy)

    def update_fn(position, nbrs, reach=None):
        if always_rebuild:
            return rebuild(position, nbrs)
        moved = jax.vmap(metric_sq)(position, nbrs.reference_position)
        limit = threshold_sq if reach is None else reach_threshold_sq(reach)
        return lax.cond(jnp.any(moved > limit), lambda: rebuild(position, nbrs), lambda: nbrs)

    def reach_threshold_sq(reach):
        # a pair within ``reach`` now was within reach + 2 max|moved| when the list was
        # built, so the list holds it while max|moved| <= (cutoff + skin - reach) / 2
        half = 0.5 * (cutoff - jnp.minimum(reach, r_cutoff))
        return half * half

    update_fn.takes_reach = True  # lpjax.neighbours.update passes the pairs' reach

    return partition.NeighborListFns(allocate_fn, update_fn)
