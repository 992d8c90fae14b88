"""The 2D/3D LP step: pair sets against their all-pairs twin, the pair areas' identities,
free-surface ghosts, conservation, accuracy on a smooth wave, and the seminar's
observation that central GFD without upwinding blows up where LP stays stable."""
import jax.numpy as jnp
import numpy as np
import pytest

from lpjax import neighbours, problems_nd, solver_nd, sweep
from lpjax.errors import NonFiniteStateError, NonPhysicalStateError
from lpjax.geometry import build, close, close_exact, ghost_area, gradient, pair_area, sector_directions
from lpjax.pairs import PAIR_RADIUS, all_pairs, compact, prefix_count, search_radius


def _lattice_pairs(n=12, jitter=0.0, dim=2, seed=0):
    rng = np.random.default_rng(seed)
    x, h = problems_nd.lattice((n,) * dim, (0,) * dim, (1,) * dim)
    x = np.mod(x + jitter * h[0] * rng.uniform(-1, 1, x.shape), 1.0)
    vol = jnp.full(len(x), h.prod())
    r = search_radius(vol, dim)
    return jnp.asarray(x), vol, r, (1.0,) * dim


def _jittered_areas(n, seed, axis, fixed_below):
    """Pairs, volumes, one axis's least-squares areas and the fixed particles (y below
    ``fixed_below``, or none) on a periodic lattice jittered by 20%."""
    x, vol, r, box = _lattice_pairs(n=n, jitter=0.2, seed=seed)
    p = all_pairs(x, r, box)
    geo = build(p, vol, r, surfaces=False)
    A = jnp.where(p.mask, pair_area(p, geo, axis), 0.0)
    fixed = (x[:, 1] < fixed_below) if fixed_below is not None else jnp.zeros(x.shape[0], bool)
    return x, vol, p, A, fixed


def _assert_antisymmetric(p, A, stride):
    """Each pair of every ``stride``-th particle is held once from the other side, with
    A_ji == -A_ij exactly."""
    j, m, A = np.asarray(p.j), np.asarray(p.mask), np.asarray(A)
    for i in range(0, j.shape[0], stride):
        for s in np.nonzero(m[i])[0]:
            back = np.nonzero((j[j[i, s]] == i) & m[j[i, s]])[0]
            assert len(back) == 1 and A[j[i, s], back[0]] == -A[i, s]


@pytest.mark.parametrize("dim", [2, 3])
def test_cell_list_pairs_equal_all_pairs(dim):
    x, vol, r, box = _lattice_pairs(n=16 if dim == 2 else 10, jitter=0.3, dim=dim)
    nset = neighbours.allocate(x, r * 1.25, box=box, periodic=True)
    fast = compact(x, r, nset.idx, 64, box)
    slow = all_pairs(x, r, box)
    for i in range(0, x.shape[0], 3):
        a = sorted(np.asarray(fast.j[i])[np.asarray(fast.mask[i])].tolist())
        b = sorted(np.asarray(slow.j[i])[np.asarray(slow.mask[i])].tolist())
        assert a == b
    assert int(jnp.max(fast.count)) <= 64


def test_prefix_count_is_the_running_sum_and_compact_keeps_the_candidate_order():
    """The compaction's running count (a scan over the candidate columns) against numpy's
    cumsum, and the slots it gives: each row's pairs in candidate order, the count
    including the ones beyond K (overflow), and no pairs from no candidates."""
    rng = np.random.default_rng(3)
    keep = rng.uniform(size=(37, 90)) < 0.3
    got = np.asarray(prefix_count(jnp.asarray(keep)))
    assert got.dtype == np.int32 and np.array_equal(got, np.cumsum(keep, axis=1))
    x, vol, r, box = _lattice_pairs(n=12, jitter=0.3)
    nset = neighbours.allocate(x, r * 1.25, box=box, periodic=True)
    full, cut = compact(x, r, nset.idx, 64, box), compact(x, r, nset.idx, 5, box)
    assert np.array_equal(np.asarray(full.count), np.asarray(cut.count)) and int(jnp.min(cut.count)) > 5
    idx = np.asarray(nset.idx)
    for i in range(0, x.shape[0], 7):
        kept = set(np.asarray(full.j[i])[np.asarray(full.mask[i])].tolist())
        order = [int(c) for c in idx[i] if c in kept]
        assert np.asarray(full.j[i])[: len(order)].tolist() == order
        assert np.asarray(cut.j[i]).tolist() == order[:5]
    none = compact(x, r, jnp.zeros((x.shape[0], 0), jnp.int32), 5, box)  # no candidates (an isolated particle)
    assert int(jnp.max(none.count)) == 0 and not bool(jnp.any(none.mask))


@pytest.mark.parametrize("periodic", [True, False])
def test_wide_particles_pairs_equal_all_pairs(periodic):
    """A blast-like cluster with radii 4.5 times the rest: the cell list covers only the
    others, the wide part finds the cluster's long pairs; together they are the all-pairs
    set, each pair once, in every row (lpjax.neighbours, "wide"). Pairs within the smaller
    radius, for which these wide particles are complete (a larger pair radius makes more
    particles wide: solver_nd._allocate, tests/test_pair_radius.py)."""
    x, vol, r, box = _lattice_pairs(n=20, jitter=0.3)
    box = box if periodic else None
    centre = np.linalg.norm(np.asarray(x) - 0.5, axis=1) < 0.12
    r = jnp.where(jnp.asarray(centre), 4.5 * r, r)
    wide = np.flatnonzero(centre)
    cutoff = 1.25 * float(jnp.max(jnp.where(jnp.asarray(centre), 0.0, r)))
    nset = neighbours.allocate(x, cutoff, box=box, periodic=periodic, wide=wide, wide_capacity=64)
    cand = neighbours.candidates(nset)
    assert cand.band == nset.cutoff and cand.idx.shape[1] == nset.idx.shape[1] + 64
    fast = compact(x, r, cand, 256, box, "min")
    slow = all_pairs(x, r, box, "min")
    long_pairs = 0
    for i in range(x.shape[0]):
        a = np.asarray(fast.j[i])[np.asarray(fast.mask[i])].tolist()
        b = sorted(np.asarray(slow.j[i])[np.asarray(slow.mask[i])].tolist())
        assert sorted(a) == b and len(set(a)) == len(a)
        long_pairs += int(np.sum(np.linalg.norm(np.asarray(fast.d[i])[np.asarray(fast.mask[i])], axis=-1) >= cutoff))
    assert long_pairs > 0  # the wide part was needed


def test_allocation_lists_as_wide_only_the_radii_the_cutoff_leaves_out():
    """solver_nd._allocate: a uniform lattice (all radii equal, the largest) has no wide
    particle, with or without a periodic box; a hot cluster with 4.5 times the radii is
    exactly the wide part, and the cutoff covers STEP_SLACK r of every other particle.
    (A rounding error once made every particle at the largest radius wide, which made the
    candidates N + B columns wide and a 2D step ten times slower.)"""
    from lpjax.pairs import STEP_SLACK
    for prob, box in ((problems_nd.powder_trough(10), None), (problems_nd.yee_vortex(24), "own")):
        box = tuple(float(b) for b in prob.box) if box else None
        nset, _ = solver_nd._allocate(prob.state, box)
        assert nset.wide.shape == (0,) and not bool(jnp.any(nset.is_wide))
    x, vol, r, box = _lattice_pairs(n=20, jitter=0.0)
    centre = np.linalg.norm(np.asarray(x) - 0.5, axis=1) < 0.12
    V = jnp.where(jnp.asarray(centre), 4.5 ** 2, 1.0) * vol
    st = problems_nd.make_state(np.asarray(x), np.ones(len(V)), np.zeros_like(np.asarray(x)),
                                np.ones(len(V)), np.asarray(V))  # Vol = the cell volume given
    nset, _ = solver_nd._allocate(st, None)
    wide = np.asarray(nset.wide)[np.asarray(nset.wide) < st.n]
    assert sorted(wide.tolist()) == np.flatnonzero(centre).tolist()
    r = np.asarray(search_radius(st.volume, 2))
    assert STEP_SLACK * r[~centre].max() <= nset.cutoff


@pytest.mark.parametrize("rule", ["min", PAIR_RADIUS])
def test_stable_dt_over_the_step_pairs_equals_a_loop_over_all_particles(rule):
    """sweep.stable_dt reads the step's pair slots (sweep.step_pairs); its exact twin loops
    over every particle pair: i's partners are the j with |d| < r_i and |d| <
    STEP_SLACK R_ij (pairs.pair_radius of ``rule``: min(r_i, r_j), or the default cap of
    2). Jittered positions, a hot cluster with twice the radii (so that under "min" the
    two conditions differ), random velocities."""
    from lpjax.eos import PolytropicGas
    from lpjax.pairs import STEP_SLACK
    rng = np.random.default_rng(3)
    x, vol, r, box = _lattice_pairs(n=14, jitter=0.3, seed=3)
    xn = np.asarray(x)
    V = np.where(np.linalg.norm(xn - 0.5, axis=1) < 0.2, 4.0, 1.0) * np.asarray(vol)
    u = rng.normal(size=xn.shape)
    P = rng.uniform(0.5, 2.0, len(V))
    eos = PolytropicGas(1.4)
    st = problems_nd.make_state(xn, 1.0 / V, u, P, V, "float64", eos)
    nset, K = solver_nd._allocate(st, box, pair_radius=rule)
    dt = float(sweep.stable_dt(st, eos, sweep.step_pairs(st, neighbours.candidates(nset), K, box, None, rule),
                               0.4, box))
    rr = np.asarray(search_radius(st.volume, 2, box=box))
    d = xn[None, :, :] - xn[:, None, :]
    d -= np.round(d)  # minimum image in the unit box
    dist = np.linalg.norm(d, axis=-1)
    small, large = np.minimum(rr[:, None], rr[None, :]), np.maximum(rr[:, None], rr[None, :])
    R = small if rule == "min" else np.minimum(large, rule * small)
    near = (dist < rr[:, None]) & (dist < STEP_SLACK * R)
    np.fill_diagonal(near, False)
    du = np.linalg.norm(u[None, :, :] - u[:, None, :], axis=-1)
    c = np.asarray(eos.sound_speed(st.P, st.V))
    h = np.asarray(st.volume) ** 0.5
    want = 0.4 * np.min(h / (c + np.max(np.where(near, du, 0.0), axis=1)))
    if rule == "min":
        assert np.any(near != ((dist < rr[:, None]) & ~np.eye(len(V), dtype=bool)))  # the radii differ
    assert dt == pytest.approx(want, rel=1e-13)


def test_pair_overflow_is_counted_not_dropped():
    x, vol, r, box = _lattice_pairs(n=16)
    nset = neighbours.allocate(x, r * 1.25, box=box, periodic=True)
    p = compact(x, r, nset.idx, 4, box)
    assert int(jnp.max(p.count)) > 4  # the solver sees this and reallocates with a larger K


@pytest.mark.parametrize("jitter", [0.0, 0.2])
def test_areas_antisymmetric_and_consistent(jitter):
    """A_ij = -A_ji exactly; sum_j A_ij (d_ij / 2)^T = Vol I (consistency for linear fields)
    on a lattice; closure sum_j A_ij = 0 on the lattice."""
    x, vol, r, box = _lattice_pairs(n=12, jitter=jitter)
    p = all_pairs(x, r, box)
    geo = build(p, vol, r, surfaces=False)
    for axis in (0, 1):
        A = np.asarray(jnp.where(p.mask, pair_area(p, geo, axis), 0.0))
        _assert_antisymmetric(p, A, 7)
        if jitter == 0.0:
            d = np.asarray(p.d)
            np.testing.assert_allclose(A.sum(1), 0.0, atol=1e-15)
            want = np.broadcast_to(np.eye(2)[axis] * float(vol[0]), (len(A), 2))
            np.testing.assert_allclose((A[..., None] * d).sum(1) / 2, want, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("fixed_edge", [False, True])
def test_closure_correction_closes_and_stays_antisymmetric(fixed_edge):
    """geometry.close on a 20%-jittered lattice with equal volumes: the least-squares
    areas leave a closure residual sum_j A_ij of 10% of sum_j |A_ij| on average; five Jacobi
    sweeps (the default) take it to 0.2%, and the series converges to exact closure. The
    areas stay exactly antisymmetric. The price is in the linear consistency
    sum_j A_ij (d_ij / 2)^T = Vol I, which neither set meets on these points: its mean error
    goes from 2.7% to 6.2% (docs/method_nd.md). Fixed (free-surface) particles are left."""
    x, vol, p, A, fixed = _jittered_areas(16, 3, 0, 0.2 if fixed_edge else None)
    free = ~np.asarray(fixed)
    scale = float(jnp.mean(jnp.sum(jnp.abs(A), axis=1)))

    def residual(it):
        return np.abs(np.asarray(jnp.sum(close(p, A, fixed, it), axis=1)))[free] / scale

    r0, r5, r400 = residual(0), residual(5), residual(400)
    assert r0.mean() > 0.05  # there is something to correct
    assert r5.mean() < 0.05 * r0.mean()
    assert r400.max() < 1e-5  # converges to exact closure
    Ac = close(p, A, fixed, 5)
    _assert_antisymmetric(p, Ac, 5)
    cons = np.asarray(jnp.einsum("nk,nkb->nb", Ac, p.d)) / 2 / np.asarray(vol)[:, None]
    assert np.abs(cons[:, 0] - 1).mean() < 0.1 and np.abs(cons[:, 1]).mean() < 0.1
    if fixed_edge:  # a fixed particle keeps its residual unless a free neighbour's lam reaches it
        np.testing.assert_array_equal(np.asarray(close(p, A, jnp.ones(x.shape[0], bool), 5)), np.asarray(A))


@pytest.mark.parametrize("fixed_edge", [False, True])
def test_exact_closure_equals_the_dense_solve(fixed_edge):
    """geometry.close_exact (conjugate gradients) against its slow twin, a dense
    least-squares solve of the same graph-Laplacian problem: the corrected areas agree,
    close to round-off on every free particle and stay exactly antisymmetric."""
    x, vol, p, A, fixed = _jittered_areas(12, 5, 1, 0.25 if fixed_edge else None)
    free = ~np.asarray(fixed)
    N = x.shape[0]
    W = np.zeros((N, N))
    j, m, w = np.asarray(p.j), np.asarray(p.mask), np.asarray(p.w)
    for i in range(N):
        for s in np.nonzero(m[i])[0]:
            W[i, j[i, s]] += w[i, s]
    L = np.diag(W.sum(1)) - W
    b = np.asarray(jnp.sum(A, axis=1))
    lam = np.zeros(N)
    lam[free] = np.linalg.lstsq(L[np.ix_(free, free)], b[free], rcond=None)[0]
    want = np.asarray(A) + np.where(m, w * (lam[j] - lam[:, None]), 0.0)
    got = np.asarray(close_exact(p, A, fixed, 200))
    scale = np.abs(np.asarray(A)).sum(1).mean()
    np.testing.assert_allclose(got, want, atol=1e-11 * scale)
    assert np.abs(got.sum(1))[free].max() < 1e-11 * scale
    assert np.abs(b).mean() > 1e-2 * scale  # there was a residual to close
    _assert_antisymmetric(p, got, 7)


def test_volume_closure_conserves_the_box_volume():
    """Two streams colliding in a periodic strip (problems_nd.stream_collision, 20 per
    unit length): with the volume equation's areas closed exactly (volume_closure) its
    u* - u_i form telescopes, so the particles' volumes keep filling the box exactly
    (the flux areas alone leave -1.4% here), and the star density is 1.524 against the
    exact 1.576 (1.538 without; under min(r_i, r_j) 1.529, +1.0% and 1.486;
    docs/verification.md)."""
    prob = problems_nd.stream_collision(20, rows=8)
    res = solver_nd.run(prob, 0.15, volume_closure=50)
    vol = float(jnp.sum(res.state.volume))
    assert abs(vol / (2.0 * 8 / 20) - 1) < 1e-12
    x = np.asarray(res.state.x[:, 0])
    star = np.median(np.asarray(res.state.rho)[np.abs(x - 1.0) < 0.15])
    assert abs(star / 1.5759 - 1) < 0.035
    assert abs(res.conservation["energy_rel_drift"]) < 1e-13


def test_closing_the_areas_at_the_jumps_too_gets_the_collision_star_state():
    """The same collision with jump_ratio=inf (pairs within the smaller radius, as it was
    measured): the closure leaves out no particle, the shocked ones included, so the volume
    equation's areas close there too. The star density comes to 1.580 against the exact
    1.576, where jump_ratio 1.5 gives 1.486; the total volume is within 2% of the box's
    (the 20 Jacobi sweeps close the areas approximately). On Sedov the same option keeps
    the volumes right, and on a lattice along the sweep axes it stops the run
    (docs/verification.md, "sedov: the front's shape"). The default pair radius (a cap of
    2, pairs across the shock kept) brings the default jump ratio's deficit from -5.7% to
    -2.4% (docs/verification.md, "The pair radius at a shock"). With jump_ratio inf no
    particle is at a jump, so the default reference pressure is the smallest pressure
    throughout (lpjax.sweep.reference_pressure_of), and the residual force that holds the
    volumes goes with it: the star density 1.579, the total volume 3.5% short. The
    volumes are measured here as they were, under reference_pressure="zero"."""
    prob = problems_nd.stream_collision(20, rows=8)
    res = solver_nd.run(prob, 0.15, jump_ratio=float("inf"), pair_radius="min", reference_pressure="zero")
    x = np.asarray(res.state.x[:, 0])
    star = np.median(np.asarray(res.state.rho)[np.abs(x - 1.0) < 0.15])
    assert abs(star / 1.5759 - 1) < 0.01
    assert abs(float(jnp.sum(res.state.volume)) / (2.0 * 8 / 20) - 1) < 0.02
    assert abs(res.conservation["energy_rel_drift"]) < 1e-13
    errors = {}
    for rule in ("min", PAIR_RADIUS):
        run = solver_nd.run(prob, 0.15, pair_radius=rule)
        xr = np.asarray(run.state.x[:, 0])
        errors[rule] = np.median(np.asarray(run.state.rho)[np.abs(xr - 1.0) < 0.15]) / 1.5759 - 1
        assert abs(run.conservation["energy_rel_drift"]) < 1e-13
    assert errors["min"] < -0.05  # the smaller radius's known deficit (docs/verification.md)
    assert -0.03 < errors[PAIR_RADIUS] < 0.0


@pytest.mark.parametrize("rate", [-0.5, 0.5])
def test_the_closure_leaves_out_the_compressed_and_the_low_side_at_a_jump(rate):
    """sweep.closure_fixed_at_jump on a 12^2 lattice (no box) with three pressure levels
    1, 2.25, 5 in bands along x (ratio 2.25 > 1.5 between bands, the middle one two
    particles wide) and the linear velocity u_x = rate x, whose linear GFD divergence is
    exactly ``rate``. Compressed (rate < 0), every particle at a jump is left out;
    expanding, only those on a jump's low side with no lower pressure near them are, and
    the middle band's particles at both jumps are closed. jump_ratio inf leaves none out."""
    x, vol, r, _ = _lattice_pairs(n=12)
    p = all_pairs(x, r)
    geo = build(p, vol, r, surfaces=False)
    X = np.asarray(x[:, 0])
    P = jnp.asarray(np.where(X < 5 / 12, 1.0, np.where(X < 7 / 12, 2.25, 5.0)))  # the middle band 2 wide
    u = jnp.stack([rate * x[:, 0], jnp.zeros_like(x[:, 0])], axis=1)
    div = np.asarray(jnp.trace(gradient(p, geo, u), axis1=1, axis2=2))
    np.testing.assert_allclose(div, rate, rtol=1e-10)
    at_jump = np.asarray(sweep.jump(p, P))
    Pn = np.asarray(P)[np.asarray(p.j)]
    mask = np.asarray(p.mask)
    lower = np.any(mask & (Pn * 1.5 < np.asarray(P)[:, None]), axis=1)
    higher = np.any(mask & (Pn > 1.5 * np.asarray(P)[:, None]), axis=1)
    assert np.any(lower & higher)  # the middle band reaches across both jumps
    fixed = np.asarray(sweep.closure_fixed_at_jump(p, geo, u, P))
    # the sides and the gradient handed in, as the sweep does, select the same particles
    given = sweep.closure_fixed_at_jump(p, geo, u, P, grad_u=gradient(p, geo, u), sides=sweep.jump_sides(p, P))
    np.testing.assert_array_equal(np.asarray(given), fixed)
    np.testing.assert_array_equal(np.asarray(sweep.jump_sides(p, P)[0]), higher)
    if rate < 0:
        np.testing.assert_array_equal(fixed, at_jump)
    else:
        np.testing.assert_array_equal(fixed, higher & ~lower)
    assert not np.any(np.asarray(sweep.closure_fixed_at_jump(p, geo, u, P, float("inf"))))


def test_the_rarefaction_a_velocity_jump_opens_keeps_its_centre_at_rest():
    """The stream collision's other interface, x = 0 of the periodic strip, where the two
    streams part: a double rarefaction, whose centre (|x| < 0.277 at t = 0.15) is at rest
    at rho 0.598 (riemann_exact). Its middle particles sit at a jump's low side only, with
    a higher pressure on both sides and no lower one near them, so the closure leaves them
    out: the velocity over |x| < 0.25 is 0.047 from the exact in L1. Closing the areas
    there too (jump_ratio inf) reverses the gas: u_x -0.34 at worst, L1 0.24
    (docs/method_nd.md, "Which particles at a jump leave the closure")."""
    from lpjax.riemann_exact import ExactRiemannSolver, Side

    ex = ExactRiemannSolver(Side(1.0, -1.0, 3.0), Side(1.0, 1.0, 3.0), 1.4)
    prob = problems_nd.stream_collision(20, rows=8)
    errors = []
    for ratio in (sweep.JUMP_RATIO, float("inf")):
        res = solver_nd.run(prob, 0.15, jump_ratio=ratio)
        x = np.asarray(res.state.x[:, 0])
        x = np.where(x > 1.0, x - 2.0, x)
        near = np.abs(x) < 0.25
        _, u_exact, _ = ex.solution(x[near], 0.15)
        errors.append(np.mean(np.abs(np.asarray(res.state.u[:, 0])[near] - u_exact)))
    assert errors[0] < 0.08
    assert errors[1] > 0.15


def test_rank_deficient_fits_are_counted_and_fall_back_to_the_line():
    """A single row of particles between two walls, no free surfaces: every fit matrix G_i
    is rank one (all pairs on the line), so every particle but the two whose mirror ghosts
    behind the walls lie off the line is flagged ill-conditioned, counted each step, and falls back to first order with the pseudo-inverse of G_i
    (geometry._pseudo_inverse). The row is then a first-order 1D scheme: Sod's L1 density
    error at t = 0.2 is 0.0202 at 100 particles, against 0.0174 for the 1D solver at first
    order (docs/verify/sod.json); before the fallback the particles got no fluxes at all."""
    from lpjax.riemann_exact import ExactRiemannSolver, Side

    n = 100
    prob = problems_nd.line_sod(n)
    assert prob.state.n == n and np.ptp(np.asarray(prob.state.x[:, 1])) == 0.0
    res = solver_nd.run(prob, 0.2)
    assert res.diagnostics["ill_conditioned"] == (n - 2) * res.steps  # the end particles' wall ghosts span 2D
    assert np.abs(np.asarray(res.state.u[:, 1])).max() < 1e-15  # nothing moves off the line (round-off)
    ex = ExactRiemannSolver(Side(1.0, 0.0, 1.0), Side(0.125, 0.0, 0.1), 1.4)
    X = np.asarray(res.state.x[:, 0])
    err = np.mean(np.abs(np.asarray(res.state.rho) - ex.solution(X, 0.2, 0.5)[0]))
    assert err < 0.025
    assert abs(res.conservation["mass_rel_change"]) < 1e-14
    assert abs(res.conservation["energy_rel_drift"]) < 1e-13


def test_ghosts_flat_surface_isolated_and_collinear():
    # a block of lattice: the particles of its right face get ghosts in the 3 outward sectors
    x, h = problems_nd.lattice((10, 10), (0, 0), (1, 1))
    vol = jnp.full(len(x), h.prod())
    r = search_radius(vol, 2)
    p = all_pairs(jnp.asarray(x), r)
    geo = build(p, vol, r)
    g = np.asarray(geo.ghost)
    mid_right = np.nonzero((np.abs(x[:, 0] - x[:, 0].max()) < 1e-12) & (np.abs(x[:, 1] - 0.45) < 1e-12))[0][0]
    dirs = sector_directions(2)
    assert sorted(np.nonzero(g[mid_right])[0].tolist()) == sorted(
        [int(np.argmin(np.linalg.norm(dirs - v, axis=1))) for v in ([1, 0], [np.sqrt(.5), np.sqrt(.5)], [np.sqrt(.5), -np.sqrt(.5)])])
    interior = np.nonzero(np.linalg.norm(x - 0.45, axis=1) < 1e-9)[0][0]
    assert not g[interior].any()
    # its vacuum faces point outwards and add up to the face the particle lacks (area h)
    Ag = np.asarray(ghost_area(geo, 0))[mid_right]
    assert Ag.sum() == pytest.approx(h[1], rel=0.3) and Ag.sum() > 0
    # collinear particles (a line in 2D): ghosts on both sides keep the fit invertible
    xl = jnp.stack([jnp.linspace(0, 1, 11), jnp.zeros(11)], 1)
    vl = jnp.full(11, 0.01)
    rl = search_radius(vl, 2) * 1.5
    pl = all_pairs(xl, rl)
    gl = build(pl, vl, rl)
    assert not bool(jnp.any(gl.ill)) and bool(jnp.all(gl.surface))
    # an isolated particle is all ghosts, its vacuum faces cancel in momentum
    r1 = search_radius(jnp.ones(1), 2)
    gi = build(all_pairs(jnp.zeros((1, 2)), r1), jnp.ones(1), r1)
    assert bool(jnp.all(gi.ghost)) and not bool(gi.ill[0])


def _amplitude(res, prob):
    k, e, c0, a = prob.meta["k"], np.asarray(prob.meta["direction"]), prob.meta["c0"], prob.meta["amplitude"]
    xs = np.asarray(res.state.x) @ e
    un = np.asarray(res.state.u) @ e / (c0 * a)
    M = np.stack([np.sin(k * xs), np.cos(k * xs)], 1)
    co, *_ = np.linalg.lstsq(M, un, rcond=None)
    return np.hypot(*co), np.mean(np.abs(un - np.sin(k * (xs - c0 * res.t))))


def test_acoustic_wave_second_order_and_conservative():
    """A linear wave along x, one period: error ratio >= 4 per doubling at order 2 (second
    order), mass exact, momentum and energy to round-off in the periodic box. With the
    search radius at kappa = 2 local spacings (solver_nd.run's knob) a lattice particle has
    exactly the 12 partners within STEP_SLACK 2 h (20 at the default 2.5), and the narrower
    fit is more accurate at 16^2 (measured 0.022 against 0.031)."""
    errs = []
    for n, kappa in ((16, None), (32, None), (16, 2.0)):
        prob = problems_nd.acoustic_wave_2d(n)
        res = solver_nd.run(prob, 1.0 / prob.meta["c0"], kappa=kappa)
        errs.append(_amplitude(res, prob)[1])
        c = res.conservation
        assert abs(c["mass_rel_drift"]) == 0.0
        assert abs(c["energy_rel_drift"]) < 1e-13
        assert abs(c["momentum_x_rel_drift"]) < 1e-14 and abs(c["momentum_y_rel_drift"]) < 1e-14
        assert res.diagnostics["max_pairs"] == (20 if kappa is None else 12)
    assert errs[1] < 0.02 and errs[0] / errs[1] > 4.0
    assert errs[2] < errs[0]


def _jittered_gas(P, n=12, jitter=0.2, seed=0):
    """A periodic unit box of gas at rest, rho = 1, on a lattice jittered by ``jitter``
    spacings, with the pressure P(x) (a function of the (N, 2) positions)."""
    from lpjax.eos import PolytropicGas

    x, vol, _, box = _lattice_pairs(n=n, jitter=jitter, seed=seed)
    x = np.asarray(x)
    eos = PolytropicGas(1.4)
    st = problems_nd.make_state(x, np.ones(len(x)), np.zeros_like(x), P(x), float(vol[0]), "float64", eos)
    return solver_nd.ProblemND(st, eos, box, "jittered-gas", surfaces=False)


def test_reference_pressure_takes_a_uniform_pressure_off_the_residual():
    """On a lattice jittered by 20% the pair areas do not close (sum_j A_ij != 0); with
    the closure off a uniform pressure P then pushes each particle by P sum_j A_ij under
    reference_pressure="zero". Under the default the flow is smooth and P_ref is that
    pressure, so the gas stays at rest to round-off. On a non-uniform pressure both rules
    conserve momentum and energy to round-off (P_ref is one constant, and
    sum_i sum_j A_ij P_ref = 0 by antisymmetry) and they differ by the residual's force.
    Measured: Mach 0.21 after two steps under "zero", exactly 0 under the default."""
    rest = _jittered_gas(lambda x: np.full(len(x), 5.0))
    t = 0.02
    moved = solver_nd.run(rest, t, closure=0, reference_pressure="zero")
    still = solver_nd.run(rest, t, closure=0)
    c = float(np.sqrt(1.4 * 5.0))
    assert float(np.abs(np.asarray(moved.state.u)).max()) > 0.05 * c
    assert float(np.abs(np.asarray(still.state.u)).max()) < 1e-13 * c
    wave = _jittered_gas(lambda x: 5.0 + 0.5 * np.sin(2 * np.pi * x[:, 0]) * np.sin(2 * np.pi * x[:, 1]))
    runs = [solver_nd.run(wave, t, reference_pressure=rule) for rule in ("min", "zero")]
    for res in runs:
        cons = res.conservation
        assert abs(cons["energy_rel_drift"]) < 1e-13
        assert abs(cons["momentum_x_rel_drift"]) < 1e-14 and abs(cons["momentum_y_rel_drift"]) < 1e-14
    du = np.abs(np.asarray(runs[0].state.u) - np.asarray(runs[1].state.u)).max()
    assert du > 1e-6 * float(np.abs(np.asarray(runs[1].state.u)).max())


def test_reference_pressure_is_zero_at_jumps_vacuum_and_tension():
    """sweep.reference_pressure_of: max(min P, 0) in a smooth flow; 0 where a particle is
    at a jump, where one has a vacuum ghost (not a wall's mirror ghost), for a material in
    tension, and under "zero"; an unknown rule is refused by name."""
    x, vol, r, box = _lattice_pairs(n=8)
    p = all_pairs(x, r, box)
    geo = build(p, vol, r, surfaces=False)
    P = jnp.linspace(2.0, 3.0, x.shape[0])
    none = jnp.zeros(x.shape[0], bool)
    one = none.at[5].set(True)
    assert float(sweep.reference_pressure_of(geo, P, none)) == 2.0
    assert float(sweep.reference_pressure_of(geo, P, none, "zero")) == 0.0
    assert float(sweep.reference_pressure_of(geo, P, one)) == 0.0
    assert float(sweep.reference_pressure_of(geo, P - 2.5, none)) == 0.0
    ghost = geo.ghost.at[3, 0].set(True)
    assert float(sweep.reference_pressure_of(geo._replace(ghost=ghost), P, none)) == 0.0
    mirror = geo._replace(ghost=ghost, wall=ghost, wall_n=jnp.zeros(geo.ghost_d.shape))
    assert float(sweep.reference_pressure_of(mirror, P, none)) == 2.0
    with pytest.raises(ValueError, match="reference_pressure must be one of min, zero"):
        solver_nd.run(_jittered_gas(lambda x: np.ones(len(x)), n=6), 0.01, reference_pressure="mean")


def test_central_gfd_blows_up_upwind_lp_stays_stable():
    """The seminar: an accurate central GFD scheme without upwinding is unstable; the LP
    upwind scheme on the same particles and wave stays bounded and accurate."""
    prob = problems_nd.acoustic_wave_2d(16)
    T = 4.0 / prob.meta["c0"]
    res = solver_nd.run(prob, T)
    amp, err = _amplitude(res, prob)
    assert 0.5 < amp <= 1.0 and err < 0.3
    try:
        bad = solver_nd.run(prob, 2.0 * T, upwind=False)
        err_c = _amplitude(bad, prob)[1]
        blew = err_c > 10.0 * err  # finite, but the noise has outgrown the wave itself
    except (NonFiniteStateError, NonPhysicalStateError):
        blew = True  # stopped with a diagnostic, no NaN returned
    assert blew


def test_vacuum_disk_conserves_and_reallocates():
    """A gas disk expanding into vacuum: mass exact, momentum and energy to round-off, the
    radii outgrow the neighbour list and it is reallocated (nothing dropped)."""
    prob = problems_nd.vacuum_ball(12, dim=2)
    res = solver_nd.run(prob, 0.12)
    c = res.conservation
    assert c["mass_rel_drift"] == 0.0
    assert abs(c["energy_rel_drift"]) < 1e-12
    assert abs(c["momentum_x_rel_drift"]) < 1e-13 and abs(c["momentum_y_rel_drift"]) < 1e-13
    assert res.diagnostics["max_surface_particles"] > 0
    assert res.diagnostics["reallocations"] >= 1
    # the stops for a reallocation were radii outgrowing the list's cutoff, and pair slots
    # outgrown as the surface particles' radii grew (pairs within twice the smaller radius)
    causes = res.diagnostics["reallocation_causes"]
    assert causes["search radius"] >= 1 and causes["list buffer"] == 0 and causes["cell-list box"] == 0
    assert causes["search radius"] + causes["pair slots"] >= res.diagnostics["reallocations"]  # one or both, each time
    speed = np.linalg.norm(np.asarray(res.state.u), axis=1).max()
    assert 0.5 * np.sqrt(1.4) < speed < 2 * np.sqrt(1.4) / 0.4  # accelerating, below the escape speed


def test_head_room_grows_with_what_was_outgrown():
    """solver_nd.Headroom: the part of a set that was outgrown gets more room at each
    reallocation, geometrically and within bounds; outgrown again within one step of its
    allocation, it grows past them (a run must get on)."""
    from lpjax.solver_nd import CELL_BOX, LIST_BUFFER, PAIR_SLOTS, SEARCH_RADIUS

    h0 = solver_nd.Headroom()
    for dim in (2, 3):
        h = h0.grown(SEARCH_RADIUS, dim, steps=10)
        assert h.margin == pytest.approx(h0.margin * 2 ** (1 / dim))  # twice the candidates
        assert (h.capacity, h.box_margin) == (h0.capacity, h0.box_margin)
        for _ in range(10):
            h = h.grown(SEARCH_RADIUS, dim, steps=10)
        assert h.margin == pytest.approx(h0.margin * 4 ** (1 / dim))  # at most four times
        assert h.grown(SEARCH_RADIUS, dim, steps=0).margin == pytest.approx(1.5 * h.margin)  # past the bound
    h = h0.grown(LIST_BUFFER | CELL_BOX, 2, steps=10)  # the list overflowed, a particle left the box
    assert (h.margin, h.capacity, h.box_margin) == (h0.margin, 1.5 * h0.capacity, 2 * h0.box_margin)
    for _ in range(10):
        h = h.grown(LIST_BUFFER | CELL_BOX, 2, steps=10)
    assert (h.capacity, h.box_margin) == (pytest.approx(3.375), 8.0)
    assert h0.grown(PAIR_SLOTS, 2, steps=0) == h0  # pair slots: K is sized from the count seen, not here


def test_a_failed_step_names_where_it_began_and_keeps_the_last_good_state():
    """A NaN velocity at one particle: within the first sweep the closure's iterations
    spread it over the whole box, so the first non-finite index (which the error named
    before, particle 0) says nothing. The run stops at step 1 naming that particle, and
    the error carries the last good state, here the state the run started from. Within a
    sweep a particle left non-physical with finite values is named before non-finite ones
    (sweep._first_bad): the NaNs follow from it (a 2D Sedov run at first order, 41^2,
    stopped naming particle 0 where a particle next to the centre had failed)."""
    import dataclasses

    from lpjax.state import Particles

    prob = problems_nd.acoustic_wave_2d(16)
    s = prob.state
    k = 8 * 16 + 8
    bad = Particles(s.x, s.V, s.u.at[k].set(jnp.nan), s.P, s.m)
    with pytest.raises(NonFiniteStateError, match=rf"non-finite \w+ at step 1, t = 0, particle {k};") as e:
        solver_nd.run(dataclasses.replace(prob, state=bad), 0.1)
    for f in ("x", "V", "u", "P"):
        np.testing.assert_array_equal(np.asarray(getattr(e.value.state, f)), np.asarray(getattr(bad, f)))
    assert "the last good state is the error's .state" in str(e.value)
    # one sweep's naming: particle 3 non-finite, particle 7 non-physical but finite
    level = jnp.zeros(10, jnp.int32).at[3].set(-1).at[7].set(-1)
    st = Particles(jnp.zeros((10, 2)), jnp.ones(10).at[3].set(jnp.nan).at[7].set(-1.0), jnp.zeros((10, 2)),
                   jnp.ones(10), jnp.ones(10))
    assert [int(v) for v in sweep._first_bad(st, level)] == [7, 0]
    assert [int(v) for v in sweep._first_bad(st, level.at[7].set(0))] == [3, 1]
    assert int(sweep._first_bad(st, jnp.zeros(10, jnp.int32))[0]) == -1


def test_bad_input_is_refused():
    prob = problems_nd.acoustic_wave_2d(16)
    with pytest.raises(ValueError, match="CFL"):
        solver_nd.run(prob, 0.1, cfl=1.5)
    with pytest.raises(ValueError, match="order"):
        solver_nd.run(prob, 0.1, order=3)
    with pytest.raises(ValueError, match="odd"):
        problems_nd.sedov(20)
    with pytest.raises(ValueError, match="particles per axis"):
        problems_nd.yee_vortex(4)
    with pytest.raises(ValueError, match="dimension"):
        sector_directions(4)
    with pytest.raises(ValueError, match="limiter"):
        solver_nd.run(prob, 0.1, limiter="superbee")
    with pytest.raises(ValueError, match="volume_closure"):
        solver_nd.run(prob, 0.1, volume_closure=-1)
    for kappa in (1.0, float("nan"), "2"):
        with pytest.raises(ValueError, match="kappa"):
            solver_nd.run(prob, 0.1, kappa=kappa)
    with pytest.raises(ValueError, match="dissipation must be one of axis, normal"):
        solver_nd.run(prob, 0.1, dissipation="roe")
    for ratio in (1.0, 0.5, "2", True, float("nan")):
        with pytest.raises(ValueError, match="jump_ratio must be a number > 1"):
            solver_nd.run(prob, 0.1, jump_ratio=ratio)


def test_strang_sequence():
    assert sweep.sequence(2, 0) == [(0, 0.5), (1, 1.0), (0, 0.5)]
    assert sweep.sequence(2, 1) == [(1, 0.5), (0, 1.0), (1, 0.5)]
    assert sweep.sequence(3, 0) == [(0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)]
    assert sweep.sequence(3, 1) == [(2, 0.5), (1, 0.5), (0, 1.0), (1, 0.5), (2, 0.5)]


def test_traced_sequence_is_the_strang_sequence():
    """The step's traced axes (one trace for both parities) are sweep.sequence's."""
    import jax

    for dim in (2, 3):
        for parity in (0, 1):
            seq = sweep.sequence(dim, parity)
            axes = jax.jit(lambda p, dim=dim: jnp.stack([a for a, _ in sweep.traced_sequence(dim, p)]))(
                jnp.asarray(parity, jnp.int32))
            assert np.asarray(axes).tolist() == [a for a, _ in seq]
            assert [f for _, f in sweep.traced_sequence(dim, jnp.asarray(parity))] == [f for _, f in seq]
            assert sweep.traced_sequence(dim, parity) == seq  # a Python parity stays static


def test_traced_axes_step_equals_the_static_sweeps():
    """sweep.step's exact twin: the static sequence of sweeps (Python-int axes) on the
    step's pair set, with the half kicks of gravity around it, on the powder trough (walls,
    free surface, gravity, order 2); both parities, to round-off."""
    import jax

    from lpjax.pairs import STEP_SLACK
    from lpjax.scene_nd import build_problem, load_case

    prob = build_problem(load_case("configs/powder-trough.yaml", ["scene.n=8"]))
    gravity = solver_nd._gravity(prob.gravity, 2)
    st, eos = prob.state, prob.eos
    nset, K = solver_nd._allocate(st, prob.box)
    cand = neighbours.candidates(nset)
    kw = dict(order=2, limiter="extremum", K=K, box=prob.box, surfaces=prob.surfaces, walls=prob.walls)
    dt = 0.2 * float(sweep.stable_dt(st, eos, sweep.step_pairs(st, cand, K, prob.box), 0.4, prob.box))

    def static_twin(s, parity):
        s = sweep.kick(s, gravity, 0.5 * dt)
        base = compact(s.x, search_radius(s.volume, 2) * STEP_SLACK, cand, K)
        for axis, frac in sweep.sequence(2, parity):
            s, _ = sweep.sweep(s, eos, cand, axis, frac * dt, step_pairs=base, **kw)
        return sweep.kick(s, gravity, 0.5 * dt)

    static_twin = jax.jit(static_twin, static_argnums=1)
    traced = jax.jit(lambda s, par: sweep.step(s, eos, cand, dt, par, gravity=gravity, **kw)[0])
    for parity in (0, 1):
        want = static_twin(st, parity)
        got = traced(st, jnp.asarray(parity, jnp.int32))
        for f in ("x", "u", "V", "P"):
            a, b = np.asarray(getattr(got, f)), np.asarray(getattr(want, f))
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-11 * np.abs(b).max(), err_msg=f"{parity} {f}")
        assert not np.allclose(np.asarray(want.u), np.asarray(st.u))  # the step moved the bed


def test_normal_jump_vanishes_for_a_rigid_rotation_and_is_the_axis_jump_along_the_axis():
    """sweep.normal_jump: ((u_i - u_j) . e) e_a. A rigid rotation u = w (-y, x) moves no
    pair towards or apart, so every normal jump is zero (round-off) while the jump of u_x
    is not; for a pair along the axis it is the jump of u_a itself; it is antisymmetric."""
    x, h = problems_nd.lattice((12, 12), (0, 0), (1, 1))
    x = jnp.asarray(x + 0.2 * h * np.random.default_rng(3).uniform(-1, 1, x.shape))
    p = all_pairs(x, search_radius(jnp.full(len(x), h.prod()), 2))
    u = 3.0 * jnp.stack([-(x[:, 1] - 0.5), x[:, 0] - 0.5], 1)
    delta = u[:, None, :] - u[p.j]
    for axis in (0, 1):
        dn = np.where(p.mask, np.asarray(sweep.normal_jump(p, axis, delta)), 0.0)
        assert np.abs(dn).max() < 1e-14
        assert np.abs(np.where(p.mask, delta[..., axis], 0.0)).max() > 0.5
    rnd = jnp.asarray(np.random.default_rng(4).normal(size=u.shape))
    dr = rnd[:, None, :] - rnd[p.j]
    dn = np.asarray(sweep.normal_jump(p, 0, dr))
    line = problems_nd.lattice((12, 1), (0, 0), (1, 1 / 12))[0]
    pl = all_pairs(jnp.asarray(line), search_radius(jnp.full(12, 1 / 144), 2))
    ul = jnp.asarray(np.random.default_rng(5).normal(size=(12, 2)))
    dl = ul[:, None, :] - ul[pl.j]
    got = np.where(pl.mask, np.asarray(sweep.normal_jump(pl, 0, dl)), 0.0)
    assert np.array_equal(got, np.where(pl.mask, np.asarray(dl[..., 0]), 0.0))
    M = np.asarray(p.mask)
    J = np.asarray(p.j)
    i, k = np.nonzero(M)
    back = {(a, J[a, b]): dn[a, b] for a, b in zip(i, k)}
    assert max(abs(back[(a, b)] + back[(b, a)]) for (a, b) in back) < 1e-14


def test_normal_dissipation_does_not_brake_a_vortex_at_first_order():
    """The Gresho vortex at 16^2, first order, t = 0.2. Axis dissipation damps the shear
    across diagonal pairs at the sound speed: the vortex loses angular momentum. Normal
    dissipation (dissipation="normal") dissipates only what a pair's normal Riemann
    problem sees. Measured: angular momentum -12.4% against -2.0%, L1 of v_phi 0.176
    against 0.097. Both keep the energy to round-off."""
    from lpjax.verify_nd import gresho_angular_momentum, gresho_error

    prob = problems_nd.gresho_vortex(16)
    L0, out = gresho_angular_momentum(prob.state), {}
    for d in ("axis", "normal"):
        res = solver_nd.run(prob, 0.2, order=1, dissipation=d)
        out[d] = (gresho_angular_momentum(res.state) / L0 - 1.0, gresho_error(res.state))
        assert abs(res.conservation["energy_rel_drift"]) < 1e-13
    loss_axis, loss_normal = -out["axis"][0], -out["normal"][0]
    assert loss_axis > 0.05
    assert abs(loss_normal) < loss_axis / 4
    assert out["normal"][1] < 0.8 * out["axis"][1]


def test_reference_pressure_halves_the_gresho_error():
    """The Gresho vortex at 32^2, order 2, t = 0.5 (P from 5 to 5.8, Mach 0.35 at most):
    the residual's force under reference_pressure="zero" is P ~ 5 times the unclosed area;
    under the default it is (P - P_ref), at most 0.8 times it. Measured: L1 of v_phi
    0.0429 against 0.0896 (docs/method_nd.md, "The reference pressure"). Momentum and
    energy to round-off under both."""
    from lpjax.verify_nd import gresho_error

    prob = problems_nd.gresho_vortex(32)
    err = {}
    for rule in ("min", "zero"):
        res = solver_nd.run(prob, 0.5, reference_pressure=rule)
        err[rule] = gresho_error(res.state)
        assert abs(res.conservation["energy_rel_drift"]) < 1e-13
        assert abs(res.conservation["momentum_x_rel_drift"]) < 1e-14
    assert err["min"] < 0.05
    assert err["zero"] > 1.8 * err["min"]


def test_gresho_converges_early():
    """The Gresho vortex (gamma 5/3, P0 = 5) at t = 0.05, before the sheared particle
    arrangement's instability sets in (docs/verification.md, **gresho**, "Where the error
    comes from, over time"): L1 of v_phi 9.80e-3 and 3.71e-3 at 32^2 and 64^2, order 1.40
    (1.49 on to 128^2; PyClaw's order at t = 1 is 1.45). First order gives 0.0373 and
    0.0195 here, order 0.94."""
    from lpjax.verify_nd import gresho_error

    err = [gresho_error(solver_nd.run(problems_nd.gresho_vortex(n), 0.05).state) for n in (32, 64)]
    assert err[1] < 4.5e-3
    assert np.log2(err[0] / err[1]) > 1.25
