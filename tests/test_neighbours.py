"""Cell-list neighbour sets against all pairs; overflow and fall-back are never silent;
one-sided stencils against a plain loop; GFD on disordered particles against SPH."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lpjax import neighbours, stencil, verify_nd


def _jittered(n, dim, jitter=0.2, seed=0):
    h = 1.0 / n
    g = np.stack(np.meshgrid(*[(np.arange(n) + 0.5) * h] * dim, indexing="ij"), -1).reshape(-1, dim)
    rng = np.random.default_rng(seed)
    return g + jitter * h * rng.uniform(-1, 1, g.shape), h


@pytest.mark.parametrize("dim,periodic", [(2, False), (2, True), (3, False)])
def test_cell_list_finds_every_pair_that_all_pairs_finds(dim, periodic):
    x, h = _jittered(12 if dim == 2 else 7, dim)
    r = 2.1 * h
    ns = neighbours.allocate(jnp.asarray(x), r, box=1.0 if periodic else None, periodic=periodic)
    neighbours.check(ns, x, jnp.full(len(x), r))
    d, valid = neighbours.offsets(ns, jnp.asarray(x))
    for i in range(len(x)):
        dd = x - x[i]
        if periodic:
            dd -= np.round(dd)
        want = set(np.where((np.sum(dd**2, 1) <= r * r) & (np.arange(len(x)) != i))[0])
        idx = np.asarray(ns.idx[i])
        got = set(idx[idx < len(x)])
        assert want <= got, f"particle {i} misses {want - got}"


@pytest.mark.parametrize("dim,periodic", [(2, False), (2, True), (3, False), (3, True)])
def test_cell_by_cell_list_is_jax_mds_dense_list_index_for_index(dim, periodic):
    """lpjax.dense_list builds jax-md's Dense list one neighbouring cell at a time (the
    one-piece build held 14 GB in 3D at 1e5). The slow twin is jax-md's own list: equal at
    allocation, after an update that must rebuild, after one within the skin (kept), and
    after a squeeze that overflows both buffers (the same error bits)."""
    from jax_md import partition, space

    from lpjax import dense_list

    x, h = _jittered(14 if dim == 2 else 8, dim)
    x = jnp.asarray(x)
    L = jnp.ones(dim)
    disp = space.periodic(L)[0] if periodic else space.free()[0]
    cutoff, skin = 2.1 * h, 0.5 * h
    ref = partition.neighbor_list(disp, L, cutoff, dr_threshold=skin, capacity_multiplier=1.5,
                                  format=partition.Dense)
    new = dense_list.neighbor_list(disp, L, cutoff, skin, 1.5)
    a, b = ref.allocate(x), new.allocate(x)
    assert a.idx.shape == b.idx.shape and a.cell_list_capacity == b.cell_list_capacity
    np.testing.assert_array_equal(np.asarray(b.idx), np.asarray(a.idx))
    rng = np.random.default_rng(1)
    upd_ref, upd_new = jax.jit(lambda nb, y: nb.update(y)), jax.jit(lambda nb, y: nb.update(y))
    moved = x + 0.4 * h * jnp.asarray(rng.uniform(-1, 1, x.shape))       # past skin / 2: rebuilt
    within = x + 0.1 * h * jnp.asarray(rng.uniform(-1, 1, x.shape))      # within skin / 2: kept
    squeezed = 0.5 + 0.45 * (x - 0.5)                                       # overflows
    for y in (moved, within, squeezed):
        if periodic:
            y = jnp.mod(y, 1.0)
        ra, rb = upd_ref(a, y), upd_new(b, y)
        np.testing.assert_array_equal(np.asarray(rb.idx), np.asarray(ra.idx))
        np.testing.assert_array_equal(np.asarray(rb.reference_position), np.asarray(ra.reference_position))
        assert int(rb.error.code) == int(ra.error.code)
    assert int(upd_new(b, squeezed).error.code) & 1  # the list overflowed, and says so
    assert np.any(np.asarray(upd_new(b, moved).reference_position) != np.asarray(x))  # it rebuilt
    # lpjax's sets use it whenever the box holds three cells
    ns = neighbours.allocate(x, cutoff, box=1.0 if periodic else None, periodic=periodic)
    assert ns.fn.update.__module__ == "lpjax.dense_list"
    # a reallocation of the same description (the same positions: the same capacities)
    # keeps the static fields, the cell-list function included, so jitted code taking the
    # set is not traced again
    again = neighbours.reallocate(ns, x, cutoff)
    assert jax.tree.structure(again) == jax.tree.structure(ns)


@pytest.mark.parametrize("dim,periodic", [(2, False), (2, True), (3, False), (3, True)])
def test_half_size_cells_give_the_same_candidates(dim, periodic):
    """Cells of half the cutoff and their 5^d neighbours (``divisions=2``) hold, row by row,
    the same candidates as jax-md's cells of the cutoff and their 3^d neighbours (the
    index-for-index twin of jax-md above), at allocation and after a rebuild, with the same
    width; a squeeze overflows the list, and says so."""
    from jax_md import space

    from lpjax import dense_list

    x, h = _jittered(16 if dim == 2 else 9, dim)
    x = jnp.asarray(x)
    L = jnp.ones(dim)
    disp = space.periodic(L)[0] if periodic else space.free()[0]
    cutoff, skin = 2.1 * h, 0.5 * h
    one = dense_list.neighbor_list(disp, L, cutoff, skin, 1.5)
    two = dense_list.neighbor_list(disp, L, cutoff, skin, 1.5, divisions=2)
    a, b = one.allocate(x), two.allocate(x)
    assert b.cell_list_capacity < a.cell_list_capacity
    rng = np.random.default_rng(2)
    moved = x + 0.4 * h * jnp.asarray(rng.uniform(-1, 1, x.shape))  # past skin / 2: rebuilt
    if periodic:
        moved = jnp.mod(moved, 1.0)
    update = jax.jit(lambda nb, y: nb.update(y))
    for ra, rb in ((a, b), (update(a, moved), update(b, moved))):
        assert ra.idx.shape == rb.idx.shape
        assert int(ra.error.code) == int(rb.error.code) == 0
        ia, ib = np.asarray(ra.idx), np.asarray(rb.idx)
        for i in range(len(x)):
            assert np.array_equal(np.sort(ia[i]), np.sort(ib[i])), f"row {i}"
    assert not np.array_equal(np.asarray(update(b, moved).reference_position), np.asarray(x))  # it rebuilt
    squeezed = 0.5 + 0.45 * (x - 0.5)
    assert int(update(b, squeezed).error.code) & 1
    with pytest.raises(ValueError, match="divisions must be an integer >= 1"):
        dense_list.neighbor_list(disp, L, cutoff, skin, 1.5, divisions=0)


@pytest.mark.parametrize("dim,periodic", [(2, False), (2, True), (3, False)])
def test_update_given_the_pairs_reach_keeps_the_list_longer_and_complete(dim, periodic):
    """With the distance the pairs need now (``reach``, below the cutoff: its head room for
    growing radii), the list is kept for displacements up to (cutoff (1 + skin) - reach) / 2,
    beyond jax-md's skin / 2, and still holds every pair within ``reach`` (the slow twin: all
    pairs by hand); one step further it is rebuilt."""
    x, h = _jittered(14 if dim == 2 else 8, dim)
    cutoff, skin, reach = 2.5 * h, 0.25, 2.0 * h
    ns = neighbours.allocate(jnp.asarray(x), cutoff, skin=skin, box=1.0 if periodic else None, periodic=periodic)
    allowed = 0.5 * (cutoff * (1 + skin) - reach)
    assert allowed > 0.5 * skin * cutoff * 1.5  # well past jax-md's own threshold
    rng = np.random.default_rng(3)
    step = rng.normal(size=x.shape)
    step /= np.linalg.norm(step, axis=1, keepdims=True)
    update = jax.jit(lambda s, y, r: neighbours.update(s, y, r))
    for frac, kept in ((0.97, True), (1.03, False)):
        y = x + frac * allowed * step  # every particle moves frac * allowed
        if periodic:
            y = np.mod(y, 1.0)
        got = update(ns, jnp.asarray(y), jnp.asarray(reach))
        same = np.array_equal(np.asarray(got.nbrs.reference_position), np.asarray(ns.nbrs.reference_position))
        assert same == kept
        assert not bool(neighbours.overflowed(got))
        idx = np.asarray(got.idx)
        for i in range(len(y)):
            dd = y - y[i]
            if periodic:
                dd -= np.round(dd)
            want = set(np.where((np.sum(dd**2, 1) < reach * reach) & (np.arange(len(y)) != i))[0])
            row = idx[i]
            assert want <= set(row[row < len(y)]), f"particle {i} misses {want - set(row)} (kept={kept})"
    # without reach (or with the cutoff itself) the update is jax-md's: rebuilt at 0.97 allowed
    y = x + 0.97 * allowed * step
    if periodic:
        y = np.mod(y, 1.0)
    for r in (None, jnp.asarray(cutoff)):
        got = update(ns, jnp.asarray(y), r) if r is not None else neighbours.update(ns, jnp.asarray(y))
        assert not np.array_equal(np.asarray(got.nbrs.reference_position), np.asarray(ns.nbrs.reference_position))


def test_overflow_is_reported_and_reallocation_fixes_it():
    x, h = _jittered(12, 2)
    r = 1.6 * h
    ns = neighbours.allocate(jnp.asarray(x), r)
    upd = jax.jit(neighbours.update)
    squeezed = 0.5 + 0.45 * (x - 0.5)  # twice as many neighbours within r
    ns2 = upd(ns, jnp.asarray(squeezed))
    with pytest.raises(neighbours.NeighbourOverflow, match="overflowed"):
        neighbours.check(ns2)
    ns3 = neighbours.reallocate(ns, jnp.asarray(squeezed), r)
    neighbours.check(ns3, squeezed)


def test_cell_list_overflow_is_seen_inside_jit():
    # jax-md's did_buffer_overflow is a uint8 code (1: neighbour list, 2: cell list); as a
    # traced flag combined with bools, `True & 2` is 0, and a cell-list overflow alone was
    # missed by the solver's in-scan check (particles dropped from their cell lose pairs:
    # the single-row Sod of tests/test_sweep.py stopped behind its shock)
    x, h = _jittered(12, 2)
    ns = neighbours.allocate(jnp.asarray(x), 1.6 * h)
    x2 = np.array(x)
    x2[:40] = x2[0] + 1e-3 * h * np.arange(40)[:, None]  # 40 particles in one cell
    ns2 = jax.jit(neighbours.update)(ns, jnp.asarray(x2))
    code = int(ns2.nbrs.error.code)
    assert code & 2  # the cell list overflowed
    flag = jax.jit(lambda s: jnp.asarray(True) & neighbours.overflowed(s))(ns2)
    assert flag.dtype == jnp.bool_ and bool(flag)
    assert not bool(neighbours.overflowed(ns))


def test_radius_growth_and_leaving_the_box_are_reported():
    x, h = _jittered(12, 2)
    ns = neighbours.allocate(jnp.asarray(x), 1.5 * h)
    with pytest.raises(neighbours.NeighbourOverflow, match="outgrew the list's cutoff"):
        neighbours.check(ns, radius=jnp.full(len(x), 3 * h))
    with pytest.raises(neighbours.NeighbourOverflow, match="left the cell-list box"):
        neighbours.check(ns, x=x * 3.0)
    np.testing.assert_allclose(float(neighbours.follow_volume(2.0, 8.0, 1.0, 3)), 4.0)


def test_no_silent_fall_back_to_all_pairs():
    x, h = _jittered(6, 2)
    with pytest.raises(ValueError, match="all-pairs"):
        neighbours.allocate(jnp.asarray(x), 0.3, box=1.0, periodic=True)
    neighbours.allocate(jnp.asarray(x), 0.3, box=1.0, periodic=True, allow_all_pairs=True)


def _stencils(x, h, axis, side, k, box=None):
    ns = neighbours.allocate(jnp.asarray(x), 3.0 * h, box=box, periodic=box is not None)
    d, valid = neighbours.offsets(ns, jnp.asarray(x))
    st = stencil.one_sided(ns.idx, d, valid, jnp.full(len(x), 3.0 * h), axis, side, k)
    return stencil.with_offsets(st, jnp.asarray(x), box), np.asarray(ns.idx), np.asarray(d)


@pytest.mark.parametrize("axis,side", [(0, 1), (0, -1), (1, 1)])
def test_one_sided_stencil_matches_a_plain_loop(axis, side):
    x, h = _jittered(14, 2, seed=3)
    k = 6
    st, cidx, cd = _stencils(x, h, axis, side, k, box=1.0)
    for i in range(0, len(x), 7):
        rows = []
        for j, dj in zip(cidx[i], cd[i]):
            if j >= len(x):
                continue
            da, dt = side * dj[axis], abs(dj[1 - axis])
            if da > 0 and 5 * da >= dt and dj @ dj <= (3 * h) ** 2:
                rows.append((dj @ dj, int(j), dj[1 - axis] < 0))
        want = set()
        for g in (False, True):
            want |= {j for _, j, gg in sorted(r for r in rows if r[2] == g)[: k // 2]}
        got = set(np.asarray(st.idx[i])[np.asarray(st.mask[i])])
        assert got == want
        assert np.all(side * np.asarray(st.d[i])[np.asarray(st.mask[i]), axis] > 0)


def test_disorder_gfd_converges_sph_does_not():
    """On a lattice jittered by 20% of the spacing, the one-sided second-order GFD gradient
    of a smooth field converges at second order; the SPH kernel gradient (form [1] of
    the seminar) does not converge (issue 'disorder' case, lpjax.verify_nd.disorder)."""
    r = verify_nd.disorder(ns=(16, 32, 64))
    assert r["order_gfd"] > 1.8, r
    assert r["order_sph"] < 0.5 and r["rms_sph"][-2] / r["rms_sph"][-1] < 1.2, r  # stalls at O(1) error
    assert r["rms_sph"][-1] > 5 * r["rms_gfd"][-1]
    assert r["passed"]
