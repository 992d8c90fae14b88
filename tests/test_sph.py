"""SPH baseline (lpjax.sph): kernels, summation density, the cell list against all pairs,
conservation of the symmetric forms, Sod against the exact solution, errors.

Sizes are small so that the file runs in well under a minute on two cores; every run
configuration is compiled once (shapes and static options fixed), the rest reuses it.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lpjax import neighbours
from lpjax.errors import NonFiniteStateError
from lpjax.problems import riemann_problem
from lpjax.problems_nd import gas_in_box, lattice, make_state, wall_reflection
from lpjax.riemann_exact import ExactRiemannSolver, Side
from lpjax.solver_nd import ProblemND
from lpjax.eos import PolytropicGas
from lpjax.state import Particles
from lpjax.verify import fitted_order, l1_density_error
from lpjax import sph
from lpjax.sph import lists
from lpjax.sph.system import Args, Options, make_system

KERNELS = list(sph.KERNELS)
SOD = ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1))


def _radial_integral(k, dim, h=0.7):
    r = np.linspace(0.0, k.support * h, 400001)
    w = np.asarray(k.w(jnp.asarray(r), h, dim))
    shell = {1: 2.0, 2: 2 * np.pi * r, 3: 4 * np.pi * r**2}[dim]
    return np.trapezoid(shell * w, r)


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_kernel_is_normalised(name, dim):
    assert _radial_integral(sph.KERNELS[name], dim) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("name", KERNELS)
def test_kernel_derivatives_match_finite_differences_and_autodiff(name):
    k = sph.KERNELS[name]
    h, eps = 0.8, 1e-6
    # 40 points inside the support, none on a spline knot (same shape for every kernel)
    r = jnp.asarray((np.arange(40) + 0.5) / 40 * k.support * h)
    rng = np.random.default_rng(0)
    for dim in (1, 2, 3):
        fd_r = (k.w(r + eps, h, dim) - k.w(r - eps, h, dim)) / (2 * eps)
        fd_h = (k.w(r, h + eps, dim) - k.w(r, h - eps, dim)) / (2 * eps)
        np.testing.assert_allclose(k.dw_dr(r, h, dim), fd_r, rtol=0, atol=1e-8 * float(jnp.max(jnp.abs(fd_r))))
        np.testing.assert_allclose(k.dw_dh(r, h, dim), fd_h, rtol=0, atol=1e-8 * float(jnp.max(jnp.abs(fd_h))))
        # the vector gradient against autodiff of W(|x_i - x_j|) with respect to x_i
        d = jnp.asarray(rng.normal(size=(len(r), dim)))
        d = d / jnp.linalg.norm(d, axis=1, keepdims=True) * r[:, None]
        g = jax.jit(jax.vmap(jax.grad(lambda v: k.w(jnp.sqrt(jnp.sum(v * v)), h, dim))))(d)
        np.testing.assert_allclose(k.grad_w(d, r, h, dim), g, rtol=0, atol=1e-12 * float(jnp.max(jnp.abs(g))))
        # zero (not NaN) at r = 0, zero beyond the support
        assert np.all(np.asarray(k.grad_w(jnp.zeros((1, dim)), jnp.zeros(1), h, dim)) == 0.0)
        assert float(k.w(jnp.asarray(k.support * h * 1.001), h, dim)) == 0.0


# |rho / rho0 - 1| on a periodic lattice at the kernel's default eta, measured (the
# Wendland kernels' known density bias, Dehnen & Aly 2012, is the largest).
LATTICE_BOUND = {"m4": 2e-3, "quintic": 1e-4, "wendland_c2": 1.2e-2, "wendland_c4": 3.5e-3}


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim,n", [(1, 32), (2, 16), (3, 8)])
def test_summation_density_of_a_uniform_lattice(name, dim, n):
    x, h = lattice((n,) * dim, (0.0,) * dim, (1.0,) * dim)
    rho0 = 2.0
    xs = x[:, 0] if dim == 1 else x
    N = len(x)
    st = Particles(jnp.asarray(xs), jnp.full(N, 1 / rho0), jnp.zeros(xs.shape), jnp.ones(N),
                   jnp.full(N, rho0 * h.prod()))
    d = sph.density_of(st, name, box=1.0)
    rho = np.asarray(d.rho)
    assert np.ptp(rho) <= 1e-12 * rho0  # every lattice site alike
    assert np.max(np.abs(rho / rho0 - 1)) <= LATTICE_BOUND[name]
    assert np.max(np.asarray(d.residual)) <= 1e-10  # h = eta (m / rho)^(1/d) solved
    np.testing.assert_allclose(d.h, sph.KERNELS[name].eta * h[0] * (rho0 / rho) ** (1 / dim), rtol=1e-10)


def _jittered_periodic(n=16, seed=0, jitter=0.25):
    x, h = lattice((n, n), (0.0, 0.0), (1.0, 1.0))
    rng = np.random.default_rng(seed)
    x = np.mod(x + jitter * h[0] * rng.uniform(-1, 1, x.shape), 1.0)
    u = 0.3 * rng.normal(size=x.shape)
    P = 1.0 + 0.2 * rng.uniform(size=len(x))
    rho = 1.0 + 0.1 * rng.uniform(size=len(x))
    eos = PolytropicGas(1.4)
    return ProblemND(make_state(x, rho, u, P, h.prod(), eos=eos), eos, (1.0, 1.0), "jittered", surfaces=False)


@functools.lru_cache(maxsize=None)
def _rhs(opt):
    return jax.jit(make_system(opt)[1])


def _rhs_with(opt, y, idx, m, h0, eos):
    f = jnp.asarray
    return _rhs(opt)(0.0, y, Args(idx, y[0], h0, m, eos, f(1.0), f(2.0), f(0.3), f(1.0)))


def _periodic_case(momentum):
    p = _jittered_periodic()
    st = p.state
    k = sph.KERNELS["m4"]
    opt = Options(k, momentum, lists.Domain(2, (), (1.0, 1.0)), st.n, k.eta)
    h0 = sph.smoothing_length(st, k.eta)
    y = (st.x, st.u, p.eos.internal_energy(st.P, st.V))
    nset = neighbours.allocate(st.x, 1.2 * k.support * float(h0.max()), box=(1.0, 1.0), periodic=True)
    neighbours.check(nset, st.x)
    return p, opt, y, h0, _pad(nset.idx, st.n, st.n)


def _pad(idx, width, fill):
    """idx padded to ``width`` columns (the all-pairs shape: one compile for both)."""
    return jnp.concatenate([idx, jnp.full((idx.shape[0], width - idx.shape[1]), fill, idx.dtype)], axis=1)


def test_cell_list_rhs_equals_all_pairs_rhs():
    p, opt, y, h0, idx = _periodic_case("symmetric")
    n = p.state.n
    every = jnp.where(jnp.eye(n, dtype=bool), n, jnp.arange(n)[None, :])
    fast = _rhs_with(opt, y, idx, p.state.m, h0, p.eos)
    slow = _rhs_with(opt, y, every, p.state.m, h0, p.eos)
    for a, b in zip(fast, slow):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * float(jnp.max(jnp.abs(b))))


def test_1d_window_and_mirror_images_equal_all_pairs():
    p = riemann_problem(*SOD, n=40, layout="equal-mass")
    st = p.state
    k = sph.KERNELS["m4"]
    dom = lists.domain_1d(p.boundary)
    opt = Options(k, "symmetric", dom, st.n, k.eta)
    x, u = st.x[:, None], st.u[:, None] + 0.1 * jnp.sin(7 * st.x)[:, None]
    y = (x, u, p.eos.internal_energy(st.P, st.V))
    h0 = sph.smoothing_length(st, k.eta)
    x_ext, _ = lists.extend(x, x, dom)
    ne = x_ext.shape[0]
    reach = 1.3 * k.support * float(h0.max())
    idx, full, _ = lists.window_1d(x_ext[:, 0], st.n, reach, 32)
    assert not full
    every = jnp.broadcast_to(jnp.arange(ne)[None, :], (st.n, ne))
    every = jnp.where(every == jnp.arange(st.n)[:, None], ne, every)
    fast = _rhs_with(opt, y, _pad(idx, ne, ne), st.m, h0, p.eos)
    slow = _rhs_with(opt, y, every, st.m, h0, p.eos)
    for a, b in zip(fast, slow):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * float(jnp.max(jnp.abs(b))))
    # a window too small is reported, never truncated silently
    assert lists.window_1d(x_ext[:, 0], st.n, reach, 2)[1]


def test_2d_wall_images_are_the_mirrors_and_equal_all_pairs():
    """Solid walls (lists.wall_images): the closed unit box has four mirrors and four
    corner images, each the reflection of every particle; the rhs from the cell list over
    the extended set equals the one with every extended particle a candidate."""
    p = gas_in_box(8)
    imgs = lists.wall_images(p.walls)
    assert len(imgs) == 8
    xy = np.array([0.1, 0.3])
    images = {tuple(np.round(np.asarray(a) * xy + np.asarray(b), 12)) for a, b in imgs}
    assert images == {(-0.1, 0.3), (1.9, 0.3), (0.1, -0.3), (0.1, 1.7),
                      (-0.1, -0.3), (-0.1, 1.7), (1.9, -0.3), (1.9, 1.7)}
    st = p.state
    k = sph.KERNELS["m4"]
    dom = lists.Domain(2, imgs, None)
    opt = Options(k, "symmetric", dom, st.n, k.eta)
    rng = np.random.default_rng(3)
    y = (st.x, st.u + 0.1 * jnp.asarray(rng.normal(size=st.u.shape)), p.eos.internal_energy(st.P, st.V))
    h0 = sph.smoothing_length(st, k.eta)
    x_ext, _ = lists.extend(st.x, st.x, dom)
    ne = x_ext.shape[0]
    nset = neighbours.allocate(x_ext, 1.2 * k.support * float(h0.max()))
    neighbours.check(nset, x_ext)
    every = jnp.broadcast_to(jnp.arange(ne)[None, :], (st.n, ne))
    every = jnp.where(every == jnp.arange(st.n)[:, None], ne, every)
    fast = _rhs_with(opt, y, _pad(nset.idx[:st.n], ne, ne), st.m, h0, p.eos)
    slow = _rhs_with(opt, y, every, st.m, h0, p.eos)
    for a, b in zip(fast, slow):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * float(jnp.max(jnp.abs(b))))


def test_2d_walls_hold_gas_at_rest_and_reflect_a_shock():
    """Gas at rest in a closed box stays at rest to round-off (the mirrors complete every
    wall particle's neighbourhood; without walls the same gas expands at order c). Gas at
    u = -1 against the wall x = 0 (problems_nd.wall_reflection, 40 per unit length,
    t = 0.15): the reflected shock's density plateau is within 2% of the exact 1.576
    (measured -0.4%), the gas at the wall is stopped (1.6e-4), the shock is within 1.5
    spacings of the exact one (0.4) and the mirror walls do no work (energy to 1e-4, the
    integrator's error: 4e-6)."""
    box = gas_in_box(12)
    r = sph.run(box, 0.1)
    assert float(jnp.max(jnp.abs(r.state.u))) < 1e-12
    free = sph.run(ProblemND(box.state, box.eos, None, "free", surfaces=True), 0.1)
    assert float(jnp.max(jnp.abs(free.state.u))) > 0.1
    n, t = 40, 0.15
    res = sph.run(wall_reflection(n), t)
    ex = ExactRiemannSolver(Side(1.0, 1.0, 3.0), Side(1.0, -1.0, 3.0), 1.4)
    x = np.asarray(res.state.x[:, 0])
    rho, ux = 1.0 / np.asarray(res.state.V), np.asarray(res.state.u[:, 0])
    rho_star = float(ex.solution(np.array([1e-3]), t, 0.0)[0][0])
    xe = np.linspace(0.0, 0.45, 4001)
    x_shock = float(xe[np.argmax(ex.solution(xe, t, 0.0)[0] < 0.5 * (1.0 + rho_star))])
    star = (x > 0.05) & (x < x_shock - 0.05)
    assert abs(np.median(rho[star]) / rho_star - 1) < 0.02
    assert np.max(np.abs(ux[x < 1.0 / n])) < 0.01
    rows = (x > 0.0) & (x < 0.45)
    order = np.argsort(x[rows])
    xs, rs = x[rows][order], rho[rows][order]
    assert abs(xs[np.argmax(rs < 0.5 * (1.0 + rho_star))] - x_shock) < 1.5 / n
    assert abs(res.conservation["energy_rel_change"]) < 1e-4


def test_powder_trough_stops_with_a_diagnostic_not_nans():
    """Where standard SPH breaks: on the quick powder trough (walls, gravity, a free
    surface) the summation density of the surface row is 25% low, the surface expands and
    a surface particle's internal energy falls below the powder EOS's floor within the
    first 60 us. The run stops naming the step, time and particle (no LP ladder wording),
    never returning NaNs."""
    from lpjax.errors import NonPhysicalStateError
    from lpjax.problems_nd import powder_trough
    p = powder_trough(10)
    with pytest.raises(NonPhysicalStateError, match=r"P below the EOS floor \(e < 0\)\) at step \d+, t = ") as exc:
        sph.run(p, 2e-4)
    assert "order 0" not in str(exc.value)
    assert float(p.state.x[exc.value.particle, 1]) > 0.009  # a particle of the surface row
    assert exc.value.time < 1e-4


@pytest.mark.parametrize("momentum", sph.MOMENTUM_FORMS)
def test_semi_discrete_conservation_of_the_momentum_forms(momentum):
    """sum_i m_i dv_i/dt = 0 and sum_i m_i (v_i . dv_i/dt + de_i/dt) = 0 to round-off for the
    symmetric forms (viscosity included); the seminar's form [1] conserves neither."""
    p, opt, y, h0, idx = _periodic_case(momentum)
    m = np.asarray(p.state.m)
    _, acc, de = (np.asarray(a) for a in _rhs_with(opt, y, idx, p.state.m, h0, p.eos))
    scale_p = np.sum(m[:, None] * np.abs(acc))
    dE = np.sum(m * (np.sum(np.asarray(y[1]) * acc, axis=1) + de))
    scale_e = np.sum(m * (np.abs(np.sum(np.asarray(y[1]) * acc, axis=1)) + np.abs(de)))
    dP = np.abs(np.sum(m[:, None] * acc, axis=0)).max()
    if momentum == "difference":
        assert dP > 1e-3 * scale_p and abs(dE) > 1e-3 * scale_e
    else:
        assert dP <= 1e-14 * scale_p and abs(dE) <= 1e-14 * scale_e


def test_balsara_switch_is_off_in_rotation_and_on_in_compression():
    from lpjax.sph import forces
    x, h = lattice((12, 12), (-0.5, -0.5), (0.5, 0.5))
    n = len(x)
    k = sph.KERNELS["m4"]
    hh = jnp.full(n, k.eta * h[0])
    xj = jnp.asarray(x)
    idx = jnp.where(jnp.eye(n, dtype=bool), n, jnp.arange(n)[None, :])
    d, r, mask = lists.offsets(xj, xj, idx, lists.Domain(2))
    inner = np.max(np.abs(x), axis=1) < 0.5 - 2 * k.support * k.eta * h[0]  # full neighbourhoods
    one = jnp.ones(n)
    for v, want in ((np.stack([-x[:, 1], x[:, 0]], 1), 0.0), (-x, 1.0)):
        v = jnp.asarray(v)
        fl = forces.Fluid(one * h.prod(), hh, one, one, one, one, v, one)
        f = np.asarray(forces.balsara(k, 2, d, r, mask, fl, jnp.broadcast_to(fl.m[None, :], r.shape), v[idx % n]))
        np.testing.assert_allclose(f[inner], want, atol=1e-3)


def test_2d_periodic_run_conserves_mass_and_momentum_exactly():
    r = sph.run(_jittered_periodic(), 0.02)
    c = r.conservation
    assert r.steps > 1 and r.t == pytest.approx(0.02, abs=1e-12)
    assert abs(c["mass_change"]) <= 1e-14 * c["initial"]["mass"]
    # exact to round-off for any Runge-Kutta step (momentum is a linear invariant)
    assert abs(c["momentum_x_rel_drift"]) <= 1e-13 and abs(c["momentum_y_rel_drift"]) <= 1e-13
    assert abs(c["energy_rel_change"]) <= 1e-5


def test_energy_error_is_the_integrators():
    """The semi-discrete system conserves energy (mirror walls do no work), so what a run
    loses is the integrator's error: Heun is second order, halving dt divides it by ~4."""
    p = riemann_problem(*SOD, n=100, layout="equal-mass")
    drift = [abs(sph.run(p, 0.05, cfl=cfl).conservation["energy_rel_change"]) for cfl in (0.4, 0.2)]
    assert drift[0] <= 1e-5
    assert drift[1] <= drift[0] / 3.0


def test_sod_l1_error_and_convergence():
    """M4, symmetric form with grad-h, alpha = 1, beta = 2, equal-mass particles, t = 0.2.
    Measured: L1 density error 1.51e-2 (n = 100), 8.0e-3 (200), 4.2e-3 (400; docs/sph.md)."""
    ex = ExactRiemannSolver(Side(*SOD[0]), Side(*SOD[1]))
    ns, errs = (100, 200), []
    for n in ns:
        r = sph.run(riemann_problem(*SOD, n=n, layout="equal-mass"), 0.2)
        assert r.t == pytest.approx(0.2, abs=1e-12)
        assert abs(r.conservation["energy_rel_change"]) <= 1e-5  # walls do no work
        rho_e, _, _ = ex.solution(r.x, 0.2, 0.5)
        errs.append(l1_density_error(r.rho, rho_e, r.m))
    assert errs[0] <= 0.016 and errs[1] <= 0.0085
    assert fitted_order(ns, errs) >= 0.8


def test_non_finite_state_stops_the_run_naming_step_and_particle():
    p = riemann_problem(*SOD, n=100, layout="equal-mass")
    st = p.state
    bad = Particles(st.x, st.V, st.u.at[37].set(jnp.nan), st.P, st.m)
    p.state = bad
    with pytest.raises(NonFiniteStateError) as err:
        sph.run(p, 0.2)
    assert err.value.step == 1 and abs(err.value.particle - 37) <= 4 and err.value.time > 0


@pytest.mark.parametrize("kw,match", [
    (dict(kernel="gauss"), "unknown SPH kernel 'gauss'"),
    (dict(momentum="lagrangian"), "unknown SPH momentum form 'lagrangian'"),
    (dict(cfl=1.5), "CFL must lie in"),
    (dict(cfl=0.0), "CFL must lie in"),
    (dict(eta=-1.0), "eta must be finite and > 0"),
    (dict(alpha=-1.0), "alpha must be finite and >= 0"),
    (dict(integrator="rk99"), "unknown SPH time integrator 'rk99'"),
    (dict(chunk=0), "chunk must be a positive integer"),
    (dict(switch="cullen"), "unknown viscosity switch 'cullen'"),
])
def test_bad_input_is_named(kw, match):
    with pytest.raises(ValueError, match=match):
        sph.run(riemann_problem(*SOD, n=16), 0.1, **kw)


def test_bad_scenes_and_smoothing_lengths_are_named():
    with pytest.raises(ValueError, match="right boundary 'outflow' is not implemented"):
        sph.run(riemann_problem(*SOD, n=16, boundary=("wall", "outflow")), 0.1)
    walled = gas_in_box(8)
    with pytest.raises(ValueError, match="solid walls in a periodic box are not implemented"):
        sph.run(ProblemND(walled.state, walled.eos, (1.0, 1.0), "walls-and-box", walls=walled.walls), 0.1)
    st = riemann_problem(*SOD, n=16).state
    with pytest.raises(ValueError, match="smoothing length h must be finite and > 0"):
        sph.density_of(st, "m4", h=0.0)
    with pytest.raises(ValueError, match="t_end must be finite and > 0"):
        sph.run(riemann_problem(*SOD, n=16), -1.0)
