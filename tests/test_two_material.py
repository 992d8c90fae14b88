"""Per-particle EOS in the 1D scheme: each side of an interface with its own material."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import lpjax
from lpjax import scheme1d
from lpjax.boundary import Boundary, ghost_sources, pad
from lpjax.materials import per_particle
from lpjax.problems import riemann_problem, two_material_riemann
from lpjax.riemann_exact import ExactRiemannSolver, Side
from lpjax.solver import run
from lpjax.state import Particles, totals
from lpjax.verify import WATER_AIR


@pytest.mark.parametrize("kinds", [("wall", "wall"), ("periodic", "periodic"), ("outflow", "vacuum"),
                                   ("vacuum", "wall")])
def test_ghost_sources_follow_the_ghost_rules(kinds):
    n = 11
    bnd = Boundary(*kinds, 0.0, 1.0)
    V = jnp.arange(1.0, n + 1.0)  # V is copied unchanged by every non-vacuum ghost
    p = pad(jnp.linspace(0.05, 0.95, n), V * 0, V * 0, V, V * 0 + 0.1, V * 0, bnd)
    src = ghost_sources(bnd, n)
    real = ~np.asarray(p.vacuum)
    np.testing.assert_array_equal(np.asarray(p.V)[real], np.asarray(V)[src][real])
    # vacuum ghosts carry the material of the boundary particle
    if kinds[0] == "vacuum":
        assert np.all(src[:3] == 0)
    if kinds[1] == "vacuum":
        assert np.all(src[-3:] == n - 1)


def test_per_particle_parameters_that_agree_give_the_single_material_run():
    p = riemann_problem((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), n=100)
    ref = run(p, 0.2)
    n = p.state.n
    eos = lpjax.PolytropicGas(jnp.full(n, 1.4))
    r = run(lpjax.Problem(p.state, eos, p.boundary), 0.2)
    assert r.steps == ref.steps
    for f in ("x", "V", "u", "P"):  # the same arithmetic up to XLA's operation order
        np.testing.assert_allclose(np.asarray(getattr(r.state, f)), np.asarray(getattr(ref.state, f)),
                                   rtol=1e-12, atol=1e-14)


def test_interface_uses_each_sides_shock_coefficient_and_the_larger_floor():
    n = 6
    mask = np.arange(n) < 3
    eos = per_particle(mask, lpjax.StiffenedGas(4.4, 6e8), lpjax.PolytropicGas(1.4))
    ie = scheme1d.interface_eos(eos, Boundary("wall", "wall"), n)
    # interfaces: wall|0, 0|1, 1|2, 2|3 (water|air), 3|4, 4|5, 5|wall
    np.testing.assert_array_equal(ie.A_left, [2.7, 2.7, 2.7, 2.7, 1.2, 1.2, 1.2])
    np.testing.assert_array_equal(ie.A_right, [2.7, 2.7, 2.7, 1.2, 1.2, 1.2, 1.2])
    np.testing.assert_array_equal(ie.floor, [-6e8, -6e8, -6e8, 0.0, 0.0, 0.0, 0.0])
    # a first-order step at the interface: P* of the acoustic solver with Z = rho c each side
    p = two_material_riemann((1000.0, 0.0, 1e9), (50.0, 0.0, 1e5), lpjax.StiffenedGas(4.4, 6e8),
                             lpjax.PolytropicGas(1.4), n=20, x0=0.5)
    s = p.state
    dt = 0.2 * float(scheme1d.stable_dt(s, p.eos, p.boundary, 1.0))
    new, level, _ = scheme1d.advance(s, p.eos, p.boundary, dt, "conservative", 1, "extremum")
    Zw, Za = np.sqrt(4.4 * (1e9 + 6e8) * 1000.0), np.sqrt(1.4 * 1e5 * 50.0)
    Pst = (Za * 1e9 + Zw * 1e5) / (Zw + Za)
    ust = (1e9 - 1e5) / (Zw + Za)
    m = np.asarray(s.m)
    np.testing.assert_allclose(np.asarray(new.u)[9], -dt / m[9] * (Pst - 1e9), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(new.u)[10], -dt / m[10] * (1e5 - Pst), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(new.V)[10], 1 / 50.0 - dt / m[10] * ust, rtol=1e-12)
    assert np.all(np.asarray(level) == 1)


@pytest.mark.parametrize("order", [1, 2])
def test_two_materials_conserve_mass_momentum_energy(order):
    rng = np.random.default_rng(3)
    n = 40
    w = 1.0 / n * (1 + 0.2 * rng.uniform(-1, 1, n))
    w /= w.sum()
    x = np.cumsum(w) - 0.5 * w
    water = (x > 0.3) & (x < 0.7)
    rho = np.where(water, 1000.0, 1.0) * (1 + 0.1 * rng.uniform(-1, 1, n))
    P = np.where(water, 1e7, 1e5) * (1 + 0.3 * rng.uniform(-1, 1, n))
    u = 5.0 * rng.normal(size=n)
    s = Particles(*(jnp.asarray(a) for a in (x, 1 / rho, u, P, rho * w)))
    eos = per_particle(water, lpjax.StiffenedGas(4.4, 6e8), lpjax.PolytropicGas(1.4))
    bnd = Boundary("periodic", "periodic", 0.0, 1.0)
    step = jax.jit(lambda s_, dt: scheme1d.advance(s_, eos, bnd, dt, "conservative", order, "extremum"))
    t0 = totals(s, eos)
    for _ in range(50):
        s, level, _ = step(s, scheme1d.stable_dt(s, eos, bnd, 0.4))
        assert np.all(np.asarray(level) >= 0)
    t1 = totals(s, eos)
    assert float(t1["mass"]) == float(t0["mass"])
    np.testing.assert_allclose(t1["momentum"], t0["momentum"], rtol=0,
                               atol=1e-13 * float(jnp.sqrt(2 * t0["mass"] * t0["energy"])))
    np.testing.assert_allclose(t1["energy"], t0["energy"], rtol=1e-13)


def test_two_material_builder_checks_each_side_against_its_own_eos():
    water, air = lpjax.StiffenedGas(4.4, 6e8), lpjax.PolytropicGas(1.4)
    # water under tension is admissible, air under tension is not
    p = two_material_riemann((1000.0, 0.0, -1e7), (1.0, 0.0, 1e5), water, air, n=16)
    np.testing.assert_array_equal(np.asarray(p.eos.p_inf), [6e8] * 8 + [0.0] * 8)
    with pytest.raises(ValueError, match="right state: pressure must be > 0"):
        two_material_riemann((1000.0, 0.0, 1e9), (1.0, 0.0, -1.0), water, air, n=16)
    with pytest.raises(ValueError, match=r"left state: pressure must be > -6e\+08"):
        two_material_riemann((1000.0, 0.0, -7e8), (1.0, 0.0, 1e5), water, air, n=16)


def test_per_particle_eos_in_2d_equals_the_scalar_run():
    """One material written per particle takes the per-side path of lpjax.sweep and must
    give the scalar run's state."""
    from lpjax import problems_nd, solver_nd
    from lpjax.eos import PolytropicGas as Gas

    prob = problems_nd.acoustic_wave_2d(16, amplitude=1e-3)
    a = solver_nd.run(prob, 0.05)
    prob.eos = per_particle(jnp.arange(prob.state.n) % 2 == 0, Gas(1.4), Gas(1.4))
    b = solver_nd.run(prob, 0.05)
    assert a.steps == b.steps
    for f in ("x", "V", "u", "P"):
        np.testing.assert_allclose(np.asarray(getattr(b.state, f)), np.asarray(getattr(a.state, f)),
                                   rtol=1e-12, atol=1e-14)


def test_water_air_shock_tube_in_2d():
    """The water-air tube as a 2D strip between walls (problems_nd.two_material_strip), 50
    per unit length: energy exact, the water's star density within 1% of the exact
    solution, the interface (the water's edge) within one particle width of the contact.
    Measured: star density 800-802 against 804.4; at this resolution the shocked air
    (exact 288) spans three particles."""
    from lpjax import problems_nd, solver_nd

    c = WATER_AIR
    ex = ExactRiemannSolver(Side(*c["left"], *c["water"]), Side(*c["right"], c["gamma_air"]))
    prob = problems_nd.two_material_strip(50)
    res = solver_nd.run(prob, c["t"])
    assert abs(res.conservation["energy_rel_drift"]) < 1e-12
    assert res.conservation["mass_rel_drift"] == 0.0
    x = np.asarray(res.state.x[:, 0])
    rho = np.asarray(res.state.rho)
    water = np.zeros(prob.state.n, bool)
    water[np.asarray(prob.state.x[:, 0]) < c["x0"]] = True
    x_c = c["x0"] + ex.wave_speeds()["contact"] * c["t"]
    star = water & (x > c["x0"]) & (x < x_c - 0.04)
    assert abs(np.median(rho[star]) / ex.rho_star_left - 1) < 0.01
    width = float(np.asarray(res.state.volume)[water].max() ** 0.5)
    edge = x[water].max() + 0.5 * width
    assert abs(edge - x_c) < width


def test_material_index_mixture_equals_per_particle_parameters():
    """lpjax.materials.mixture (a material index, each relation its own material's) is the
    slow twin of per_particle (one EOS class with per-particle parameters): the 2D
    water-air strip run with either gives the same state to round-off; the mixture of
    materials that hold no tension has no cavitation model, one with mercury has it."""
    from lpjax import problems_nd, solver_nd
    from lpjax.eos import PolytropicGas, StiffenedGas
    from lpjax.materials import Mercury, mixture

    c = WATER_AIR
    a = problems_nd.two_material_strip(30)
    b = problems_nd.two_material_strip(30, liquid=StiffenedGas(*c["water"]))
    assert type(b.eos).__name__ == "Mixture" and not hasattr(b.eos, "cavitate")
    ra, rb = solver_nd.run(a, 0.5 * c["t"]), solver_nd.run(b, 0.5 * c["t"])
    assert ra.steps == rb.steps
    for f in ("x", "V", "u", "P"):
        np.testing.assert_allclose(np.asarray(getattr(rb.state, f)), np.asarray(getattr(ra.state, f)),
                                   rtol=1e-12, atol=1e-12 * float(np.max(np.abs(np.asarray(getattr(ra.state, f))))))
    assert hasattr(mixture(np.array([0, 1]), Mercury(), PolytropicGas(1.4)), "cavitate")
    with pytest.raises(ValueError, match="Mixture: index must be a 1D array of material numbers in \\[0, 2\\)"):
        mixture(np.array([0, 2]), Mercury(), PolytropicGas(1.4))


def test_mercury_air_tube_in_2d():
    """Mercury (with its cavitation model) at 1e9 Pa against air at 1e5 Pa, density ratio
    1.1e4 (problems_nd.mercury_air_strip, 100 per unit length, t = 0.2 ms): each
    material's relative L1 density error against the exact stiffened-gas / ideal-gas
    solution is below 1D's stability bar of 0.008 at n = 400 (measured 8.9e-4 for the
    mercury, 3.5e-3 for the air); mass exact. The energy rises by 4.3e-5: the release of
    the tension that the first steps put into a few mercury particles at the interface
    (Mercury.cavitate adds energy; the same tube with the tension-holding stiffened gas
    conserves it to 1e-15)."""
    from lpjax import problems_nd, solver_nd
    from lpjax.materials import Mercury
    from lpjax.verify import l1_density_error

    liq = Mercury().liquid
    ex = ExactRiemannSolver(Side(*problems_nd.MERCURY_AIR[0], float(liq.gamma), float(liq.p_inf)),
                            Side(*problems_nd.MERCURY_AIR[1], 1.4))
    prob = problems_nd.mercury_air_strip(100)
    res = solver_nd.run(prob, 2e-4)
    assert res.conservation["mass_rel_change"] == 0.0
    assert 0 < res.conservation["energy_rel_drift"] < 1e-3
    x, rho, m = (np.asarray(a, float) for a in (res.state.x[:, 0], res.state.rho, res.state.m))
    rho_e = ex.solution(x, res.t, 0.5)[0]
    nl = prob.meta["n_left"]
    for s, bar in ((slice(0, nl), 2e-3), (slice(nl, None), 0.008)):
        assert l1_density_error(rho[s], rho_e[s], m[s]) / float(np.sum(rho_e[s] * m[s] / rho[s])) < bar
