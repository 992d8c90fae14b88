"""The volume at a shock projected onto the configuration (lpjax.shock_volume, opt-in
``shock_volume=ratio`` of lpjax.solver_nd.run; docs/verification.md, "The volume at a shock")."""
import jax.numpy as jnp
import numpy as np
import pytest

from lpjax import problems_nd, shock_volume, solver_nd, sweep
from lpjax.pairs import STEP_SLACK, all_pairs, search_radius, wendland
from lpjax.walls import Walls


def _plain_kernel_volume(x, vol, box):
    """The number-density volume by a plain all-pairs loop over minimum images: the pairs
    within STEP_SLACK R_ij (the default pair radius, min(max(r_i, r_j), 2 min(r_i, r_j))),
    each weighted by W(|d| / (STEP_SLACK r_i)), which is 0 beyond STEP_SLACK r_i."""
    N, dim = x.shape
    r = np.asarray(search_radius(jnp.asarray(vol), dim, None, box=box)) * STEP_SLACK
    out = np.empty(N)
    for i in range(N):
        d = x - x[i]
        d -= np.asarray(box) * np.round(d / np.asarray(box))
        dist = np.linalg.norm(d, axis=1)
        R = np.minimum(np.maximum(r[i], r), 2.0 * np.minimum(r[i], r))
        q = (dist / r[i])[(dist < np.minimum(r[i], R)) & (np.arange(N) != i)]
        total = 1.0 + np.sum((1 - q) ** 4 * (1 + 4 * q))
        out[i] = r[i] ** dim * shock_volume.KERNEL_INTEGRAL[dim] / total
    return out


@pytest.mark.parametrize("dim, n, lattice_tol, squeezed_tol", [(2, 16, 0.01, 0.02), (3, 8, 0.03, 0.05)])
def test_kernel_volume_is_the_lattice_volume_and_its_plain_twin(dim, n, lattice_tol, squeezed_tol):
    """On a periodic lattice the kernel volume is the lattice's to within 1% (2D) and 3% (3D);
    squeezed to half along x it halves, to within 2% and 5%. A jittered lattice's kernel
    volumes equal the plain all-pairs loop's to round-off."""
    x, h = problems_nd.lattice((n,) * dim, (0,) * dim, (1,) * dim)
    for squeeze, tol in ((1.0, lattice_tol), (0.5, squeezed_tol)):
        xs = x.copy()
        xs[:, 0] *= squeeze
        box = (squeeze,) + (1.0,) * (dim - 1)
        vol = jnp.full(len(x), squeeze * h.prod())
        p = all_pairs(jnp.asarray(xs), search_radius(vol, dim, None, box=box) * STEP_SLACK, box)
        got, _ = shock_volume.kernel_volume(p, jnp.asarray(xs), vol, None, box)
        assert np.abs(np.asarray(got) / (squeeze * h.prod()) - 1).max() < tol
    rng = np.random.default_rng(3)
    xj = (x + 0.2 * h[0] * rng.uniform(-1, 1, x.shape)) % 1.0
    vol = h.prod() * rng.uniform(0.8, 1.2, len(x))
    box = (1.0,) * dim
    p = all_pairs(jnp.asarray(xj), search_radius(jnp.asarray(vol), dim, None, box=box) * STEP_SLACK, box)
    got, _ = shock_volume.kernel_volume(p, jnp.asarray(xj), jnp.asarray(vol), None, box)
    np.testing.assert_allclose(np.asarray(got), _plain_kernel_volume(xj, vol, box), rtol=1e-12)
    assert float(wendland(jnp.asarray(1.0))) == 0.0  # the kernel's edge: a pair at R adds nothing


def test_noh_post_shock_density_with_the_shock_volume():
    """Noh 2D at 24 per unit length, t = 0.6: with the volume projected onto the
    configuration at the shock, the median density on 0.08 < r < 0.16 is within 5% of the
    exact 16 (16.59, +3.7%, with a ratio of 3 and the default pair radius, 213 steps; under
    min(r_i, r_j) 15.54, where the projection off gives 9.18, docs/verification.md), and
    mass and energy stay conserved (the projection keeps e and changes only V and P). The
    disk is cut at r = 0.875, a subset of the same lattice: the gas that reaches the shock
    by t = 0.6 starts inside r = 0.8, and the cold surface's rarefaction moves at 1e-3;
    under min the full disk gave 15.5424, this 15.5410, in the same 215 steps, in two
    thirds of the time."""
    from lpjax.verify_nd import noh_post_shock_density

    prob = problems_nd.noh(24, dim=2, radius=0.875)
    res = solver_nd.run(prob, 0.6, shock_volume=3.0)
    assert abs(noh_post_shock_density(res.state) / 16.0 - 1) < 0.05
    assert res.conservation["mass_rel_change"] == 0.0
    assert abs(res.conservation["energy_rel_drift"]) < 1e-12


def test_the_shock_volume_leaves_smooth_flow_alone():
    """Without a pressure jump no particle is projected: a Yee vortex (smooth, periodic)
    at 16^2 runs to the same state to the bit with and without the option at a ratio of 3.
    (At 1.5 it does not: at this coarse spacing the vortex's pressure, 0.37 at the centre
    against 1 outside, changes by more than 1.5 across a pair.)"""
    prob = problems_nd.yee_vortex(16)
    a = solver_nd.run(prob, 0.05, shock_volume=3.0)
    b = solver_nd.run(prob, 0.05)
    assert a.steps == b.steps > 0
    for f in ("x", "V", "u", "P"):
        np.testing.assert_array_equal(np.asarray(getattr(a.state, f)), np.asarray(getattr(b.state, f)))


@pytest.mark.parametrize("bad", [True, 1.0, 0.5, float("inf"), float("nan"), "3"])
def test_the_shock_volume_refuses_what_is_not_a_ratio(bad):
    with pytest.raises(ValueError, match="shock_volume must be None"):
        solver_nd.run(problems_nd.noh(8), 0.01, shock_volume=bad)


def test_the_shock_volume_refuses_walls():
    prob = problems_nd.gas_in_box(8)
    assert isinstance(prob.walls, Walls)
    with pytest.raises(ValueError, match="not supported with solid walls"):
        solver_nd.run(prob, 0.01, shock_volume=3.0)


def test_the_shock_volume_leaves_material_interfaces_alone():
    """A kernel sum across a material interface would mix the two densities (water 1000
    and air 50), so a particle with a pair of the other material is never projected. The
    water-air strip (problems_nd.two_material_strip) made periodic, with a second jump
    inside the water (1e9 against 1e8 at x = 0.3), one step with a ratio of 3: particles
    at the interfaces are across a pressure jump (1e9 or 1e8 against 1e5) and are left
    alone; particles at the jump inside the water are projected."""
    import dataclasses

    strip = problems_nd.two_material_strip(20, rows=4)
    s = strip.state
    x = np.asarray(s.x)
    water = x[:, 0] < strip.meta["x0"]
    P = np.where(water & (x[:, 0] > 0.3), 1e8, np.asarray(s.P))
    rho = np.asarray(s.rho)
    st = problems_nd.make_state(x, rho, np.zeros_like(x), P, float(s.volume[0]), "float64")
    box = (1.0, float(strip.box[1]))
    prob = dataclasses.replace(strip, state=st, box=box, walls=None)
    a = solver_nd.run(prob, 2e-6, shock_volume=3.0)
    b = solver_nd.run(prob, 2e-6)
    assert a.steps == b.steps == 1
    p = all_pairs(st.x, search_radius(st.volume, 2, None, box=box) * STEP_SLACK, box)
    j, mask = np.asarray(p.j), np.asarray(p.mask)
    across = np.any(mask & (water[j] != water[:, None]), axis=1)
    at_jump = np.asarray(sweep.jump(p, b.state.P, 3.0))  # the pressures the step selects by
    changed = np.asarray(a.state.V) != np.asarray(b.state.V)
    assert np.any(at_jump & across)  # without the guard these would be projected
    assert not np.any(changed & across)
    assert np.any(changed) and np.all(water[changed]) and np.all(at_jump[changed])
    for f in ("x", "u"):  # the projection changes V and P only
        np.testing.assert_array_equal(np.asarray(getattr(a.state, f)), np.asarray(getattr(b.state, f)))
