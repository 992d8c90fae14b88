"""The pair radius R_ij = max(r_i, r_j), or capped at c min(r_i, r_j) (the default c = 2,
lpjax.pairs.PAIR_RADIUS), against min(r_i, r_j) (``solver_nd.run(pair_radius=...)``;
lpjax.pairs.pair_radius; docs/verification.md, "The pair radius at a shock")."""
import jax.numpy as jnp
import numpy as np
import pytest

from lpjax import geometry, neighbours, problems_nd, solver_nd
from lpjax.eos import PolytropicGas
from lpjax.pairs import STEP_SLACK, all_pairs, check_pair_radius, compact, pair_radius, search_radius

RATIO = 5  # spacing of the coarse lattice over the dense one: r_dense = 2.5 h / 5 = h / 2


def _contact(n=8, periodic=False):
    """A dense lattice (spacing h / RATIO, x < 1/2) beside a coarse one (h = 1 / n, x > 1/2)
    on the unit square, at rest and in pressure equilibrium (rho RATIO^2 and 1, P = 1): a
    compressed gas against the cold gas ahead of it, as at a shock. The last dense column
    lies h / (2 RATIO) + h / 2 = 0.6 h from the first coarse one, beyond its own radius h / 2."""
    h = 1.0 / n
    xd, hd = problems_nd.lattice((RATIO * n // 2, RATIO * n), (0.0, 0.0), (0.5, 1.0))
    xc, hc = problems_nd.lattice((n // 2, n), (0.5, 0.0), (1.0, 1.0))
    x = np.concatenate([xd, xc])
    rho = np.concatenate([np.full(len(xd), float(RATIO ** 2)), np.ones(len(xc))])
    cell = np.concatenate([np.full(len(xd), hd.prod()), np.full(len(xc), hc.prod())])
    eos = PolytropicGas(1.4)
    st = problems_nd.make_state(x, rho, np.zeros_like(x), np.ones(len(x)), cell, "float64", eos)
    return solver_nd.ProblemND(st, eos, (1.0, 1.0) if periodic else None, "contact", surfaces=True), h


def _plain_pairs(x, r, rule):
    """Every pair |d| < R_ij of radii ``r`` (pairs.pair_radius), by a plain loop over all particles."""
    x, r = np.asarray(x), np.asarray(r)
    want = set()
    for i in range(len(x)):
        dist = np.linalg.norm(x - x[i], axis=1)
        R = np.asarray(pair_radius(jnp.asarray(r[i]), jnp.asarray(r), rule))
        want |= {(i, int(j)) for j in np.flatnonzero((dist < R) & (np.arange(len(x)) != i))}
    return want


def _pair_set(p):
    j, m = np.asarray(p.j), np.asarray(p.mask)
    return {(i, int(j[i, k])) for i in range(len(j)) for k in range(j.shape[1]) if m[i, k]}


def test_pair_radius_rules_and_their_check():
    ri, rj = jnp.asarray([1.0, 3.0]), jnp.asarray([2.0, 0.5])
    np.testing.assert_array_equal(pair_radius(ri, rj, "min"), [1.0, 0.5])
    np.testing.assert_array_equal(pair_radius(ri, rj, "max"), [2.0, 3.0])
    np.testing.assert_array_equal(pair_radius(ri, rj, 2), [2.0, 1.0])  # the larger, at most twice the smaller
    np.testing.assert_array_equal(pair_radius(ri, rj, 1.0), pair_radius(ri, rj, "min"))
    assert check_pair_radius(1) == "min" and check_pair_radius(np.float64(2.5)) == 2.5
    for bad in ("mean", 0.5, True, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="pair_radius must be 'min', 'max' or a number c >= 1"):
            pair_radius(ri, rj, bad)
    prob, _ = _contact()
    with pytest.raises(ValueError, match="pair_radius must be 'min', 'max' or a number c >= 1.*got 'mean'"):
        solver_nd.run(prob, 0.01, pair_radius="mean")


def test_max_pairs_from_the_cell_list_are_a_plain_loops_and_symmetric():
    """The cell list allocated for the larger radius finds every pair |d| < STEP_SLACK
    max(r_i, r_j) that a plain loop over all particles finds, and no other (radii differing
    5 times); each pair is found from both sides; the smaller radius's pairs are a subset."""
    prob, _ = _contact()
    st = prob.state
    r = search_radius(st.volume, 2) * STEP_SLACK
    nset, K = solver_nd._allocate(st, None, pair_radius="max")
    got = _pair_set(compact(st.x, r, neighbours.candidates(nset), K, None, "max"))
    assert got == _plain_pairs(st.x, r, "max")
    assert all((j, i) in got for i, j in got)
    small = _pair_set(all_pairs(st.x, r, None, "min"))
    assert small < got  # a strict subset: the pairs across the contact


def _hot_centre(n=24, swell=36.0):
    """A lattice on the unit square (free space) whose central 3 x 3 particles have ``swell``
    times the volume (radii 6 times the others'), as the hot centre of a blast."""
    x, hc = problems_nd.lattice((n, n), (0.0, 0.0), (1.0, 1.0))
    centre = np.argsort(np.linalg.norm(x - 0.5, axis=1))[:9]
    cell = np.full(len(x), hc.prod())
    cell[centre] *= swell
    eos = PolytropicGas(1.4)
    st = problems_nd.make_state(x, np.ones(len(x)), np.zeros_like(x), np.ones(len(x)), cell, "float64", eos)
    return st, centre


@pytest.mark.parametrize("cap", [1.8, "max"])
def test_capped_pairs_with_wide_particles_are_a_plain_loops(cap):
    """Capped at 1.8 times the smaller radius, the hot centre's 9 particles are wide (the
    cell list covers only 2 lattice radii) and pair with every lattice particle within 1.8
    lattice radii; under "max" the list covers every radius and none is wide. Either way
    the cell list and wide part find exactly the pairs a plain loop finds."""
    st, centre = _hot_centre()
    r = search_radius(st.volume, 2) * STEP_SLACK
    nset, K = solver_nd._allocate(st, None, pair_radius=cap)
    wide = set(np.flatnonzero(np.asarray(nset.is_wide)))
    assert wide == (set(centre.tolist()) if cap == 1.8 else set())
    got = _pair_set(compact(st.x, r, neighbours.candidates(nset), K, None, cap))
    assert got == _plain_pairs(st.x, r, cap)
    assert all((j, i) in got for i, j in got)
    if cap == 1.8:  # the wide rows hold pairs beyond the cutoff, with lattice particles too
        far = [(i, j) for i, j in got if i in wide and j not in wide
               and np.linalg.norm(np.asarray(st.x[i] - st.x[j])) > float(np.asarray(r).min()) * 1.5]
        assert far


def test_the_larger_radius_keeps_vacuum_ghosts_out_of_a_compressed_gas():
    """At the contact of a compressed gas with a 5 times coarser one, the smaller radius
    leaves the last dense column and the first coarse one without a pair across it: vacuum
    ghosts inside the gas (as behind Noh's shock, docs/verification.md). With the larger radius no particle away
    from the outer boundary has one."""
    prob, h = _contact()
    st = prob.state
    r = search_radius(st.volume, 2)
    x = np.asarray(st.x)
    inner = np.all((x > 3 * h) & (x < 1 - 3 * h), axis=1)
    ghosts = {}
    for rule in ("min", "max"):
        p = all_pairs(st.x, r, None, rule)
        geo = geometry.build(p, st.volume, r, True, st.x)
        ghosts[rule] = np.asarray(geo.surface)[inner]
    xi = x[inner, 0]
    beside = ((xi < 0.5) & (xi > 0.5 - h / RATIO)) | ((xi > 0.5) & (xi < 0.5 + h))  # the columns at the contact
    assert np.array_equal(ghosts["min"], beside) and np.sum(beside) > 0
    assert not np.any(ghosts["max"])


def test_max_run_conserves_and_a_narrow_periodic_box_makes_its_particles_wide():
    """A short run of the contact with the larger radius conserves mass, momentum and
    energy to round-off. In a periodic box where the coarse particles' radii outgrow what
    three cells allow, those particles are wide (every one under "max", whose pair reach is
    the largest radius everywhere), and the cell list with the wide part
    finds exactly the pairs a plain loop over minimum images finds (nothing missed)."""
    prob, _ = _contact()
    res = solver_nd.run(prob, 0.2, pair_radius="max", chunk=8)
    c = res.conservation
    assert res.steps > 4
    assert c["mass_rel_change"] == 0.0 and abs(c["energy_rel_drift"]) < 1e-13
    assert abs(c["momentum_x_rel_drift"]) < 1e-13 and abs(c["momentum_y_rel_drift"]) < 1e-13
    periodic, _ = _contact(periodic=True)
    st, box = periodic.state, periodic.box
    r = search_radius(st.volume, 2, box=box) * STEP_SLACK
    for rule in ("max", 2.0):
        nset, K = solver_nd._allocate(st, box, pair_radius=rule)
        coarse, wide = np.asarray(st.x[:, 0]) > 0.5, np.asarray(nset.is_wide)
        assert np.array_equal(wide, coarse) if rule == 2.0 else wide.all()  # under max every pair reach is the coarse
        got = _pair_set(compact(st.x, r, neighbours.candidates(nset), K, box, rule))
        x, rr = np.asarray(st.x), np.asarray(r)
        want = set()
        for i in range(len(x)):
            d = x - x[i]
            d -= np.round(d)  # minimum image in the unit box
            R = np.asarray(pair_radius(jnp.asarray(rr[i]), jnp.asarray(rr), rule))
            want |= {(i, int(j)) for j in np.flatnonzero((np.linalg.norm(d, axis=1) < R) & (np.arange(len(x)) != i))}
        assert got == want


def test_capped_run_with_wide_particles_conserves():
    """A run of the hot centre (its 9 swollen particles wide at the start, the others' pairs capped at
    1.8 times the smaller radius) conserves mass, momentum and energy to round-off."""
    st, _ = _hot_centre(n=16)
    prob = solver_nd.ProblemND(st, PolytropicGas(1.4), None, "hot-centre", surfaces=True)
    res = solver_nd.run(prob, 0.15, pair_radius=1.8, chunk=8)
    c = res.conservation
    assert res.steps > 4 and res.diagnostics["max_wide"] >= 9  # the swollen ones, and more as it runs
    assert c["mass_rel_change"] == 0.0 and abs(c["energy_rel_drift"]) < 1e-13
    assert abs(c["momentum_x_rel_drift"]) < 1e-13 and abs(c["momentum_y_rel_drift"]) < 1e-13
