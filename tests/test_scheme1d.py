"""The jitted 1D step against the equations by hand, conservation, and the fallback ladder."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import lpjax
from lpjax import scheme1d
from lpjax.boundary import Boundary
from lpjax.state import Particles, totals


def _random_periodic(n=24, seed=0):
    rng = np.random.default_rng(seed)
    w = 1.0 / n * (1 + 0.3 * rng.uniform(-1, 1, n))
    w *= 1.0 / w.sum()
    x = np.cumsum(w) - 0.5 * w
    rho = 1 + 0.3 * rng.uniform(-1, 1, n)
    u = 0.2 * rng.normal(size=n)
    P = 1 + 0.3 * rng.uniform(-1, 1, n)
    s = Particles(jnp.asarray(x), jnp.asarray(1 / rho), jnp.asarray(u), jnp.asarray(P), jnp.asarray(rho * w))
    return s, lpjax.PolytropicGas(1.4), Boundary("periodic", "periodic", 0.0, 1.0)


def test_first_order_conservative_step_matches_hand_computation():
    s, eos, bnd = _random_periodic()
    dt = 0.3 * float(scheme1d.stable_dt(s, eos, bnd, 1.0))
    new, level, _ = scheme1d.advance(s, eos, bnd, dt, "conservative", 1, "extremum")
    x, V, u, P, m = (np.asarray(a) for a in (s.x, s.V, s.u, s.P, s.m))
    g, n = 1.4, len(x)
    rho, c = 1 / V, np.sqrt(g * P * V)
    Pst, ust = np.zeros(n), np.zeros(n)  # interface i+1/2 between i and i+1 (periodic)
    for i in range(n):
        j = (i + 1) % n
        du = max(u[i] - u[j], 0.0)
        Zl, Zr = rho[i] * (c[i] + 0.5 * (g + 1) * du), rho[j] * (c[j] + 0.5 * (g + 1) * du)
        Pst[i] = (Zr * P[i] + Zl * P[j] + Zl * Zr * (u[i] - u[j])) / (Zl + Zr)
        ust[i] = (Zl * u[i] + Zr * u[j] + P[i] - P[j]) / (Zl + Zr)
    V1, u1, P1 = np.zeros(n), np.zeros(n), np.zeros(n)
    for i in range(n):
        k = (i - 1) % n
        V1[i] = V[i] + dt / m[i] * (ust[i] - ust[k])
        u1[i] = u[i] - dt / m[i] * (Pst[i] - Pst[k])
        E = P[i] * V[i] / (g - 1) + 0.5 * u[i] ** 2 - dt / m[i] * (Pst[i] * ust[i] - Pst[k] * ust[k])
        P1[i] = (g - 1) * (E - 0.5 * u1[i] ** 2) / V1[i]
    np.testing.assert_allclose(np.asarray(new.V), V1, rtol=1e-13)
    np.testing.assert_allclose(np.asarray(new.u), u1, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(np.asarray(new.P), P1, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(new.x), x + 0.5 * dt * (u + u1), rtol=1e-14)
    assert np.all(np.asarray(level) == 1)


def test_first_order_pressure_form_matches_the_published_equations():
    """V_t, u_t, P_t of the first-order LP scheme (seminar slide 'Upwinding ... 1st order')."""
    s, eos, bnd = _random_periodic(seed=1)
    dt = 0.2 * float(scheme1d.stable_dt(s, eos, bnd, 1.0))
    new, _, _ = scheme1d.advance(s, eos, bnd, dt, "pressure", 1, "extremum")
    x, V, u, P = (np.asarray(a) for a in (s.x, s.V, s.u, s.P))
    n = len(x)
    K = 1.4 * P / V  # (c / V)^2
    for i in range(n):
        l, r = (i - 1) % n, (i + 1) % n
        xl = x[l] - (1.0 if l > i else 0.0)
        xr = x[r] + (1.0 if r < i else 0.0)
        uxl, uxr = (u[i] - u[l]) / (x[i] - xl), (u[r] - u[i]) / (xr - x[i])
        Pxl, Pxr = (P[i] - P[l]) / (x[i] - xl), (P[r] - P[i]) / (xr - x[i])
        sK = np.sqrt(K[i])
        Vt = V[i] / 2 * (uxr + uxl) - V[i] / (2 * sK) * (Pxr - Pxl)
        ut = V[i] * sK / 2 * (uxr - uxl) - V[i] / 2 * (Pxr + Pxl)
        Pt = -V[i] * K[i] / 2 * (uxr + uxl) + V[i] * sK / 2 * (Pxr - Pxl)
        np.testing.assert_allclose(float(new.V[i]), V[i] + dt * Vt, rtol=1e-12)
        np.testing.assert_allclose(float(new.u[i]), u[i] + dt * ut, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(float(new.P[i]), P[i] + dt * Pt, rtol=1e-12)


@pytest.mark.parametrize("order", [1, 2])
def test_conservative_scheme_conserves_mass_momentum_energy(order):
    s, eos, bnd = _random_periodic(seed=2)
    step = jax.jit(lambda s_, dt: scheme1d.advance(s_, eos, bnd, dt, "conservative", order, "extremum")[0])
    t0 = {k: float(v) for k, v in totals(s, eos).items()}
    for _ in range(100):
        s = step(s, scheme1d.stable_dt(s, eos, bnd, 0.5))
    t1 = {k: float(v) for k, v in totals(s, eos).items()}
    assert t1["mass"] == t0["mass"]
    assert abs(t1["momentum"] - t0["momentum"]) < 1e-13
    assert abs(t1["energy"] / t0["energy"] - 1) < 1e-13


def test_pressure_form_does_not_conserve_energy_at_a_shock():
    """The published scheme's known defect, kept measurable (docs/shocks.md)."""
    p = lpjax.riemann_problem((1, 0, 1), (0.125, 0, 0.1), n=200)
    r = lpjax.run(p, 0.2, scheme="pressure")
    assert abs(r.conservation["energy_rel_change"]) > 1e-3
    rc = lpjax.run(p, 0.2)
    assert abs(rc.conservation["energy_rel_change"]) < 1e-12


def test_fallback_ladder_keeps_particles_physical():
    """A step five times too long: the second-order update goes non-physical somewhere;
    the ladder redoes those particles at lower order and reports it."""
    p = lpjax.riemann_problem((1, 0, 1000), (1, 0, 0.01), n=100)
    s, eos, bnd = p.state, p.eos, p.boundary
    dt = 5 * float(scheme1d.stable_dt(s, eos, bnd, 1.0))
    V1, u1, P1, level, _ = scheme1d.conservative_step(s, eos, bnd, dt, 2, "extremum")
    level = np.asarray(level)
    assert np.any(level < 2)
    ok = level >= 0
    assert np.all(np.asarray(V1)[ok] > 0) and np.all(np.asarray(P1)[ok] >= 0)


def test_float32_run_stays_float32_and_close_to_float64():
    p64 = lpjax.riemann_problem((1, 0, 1), (0.125, 0, 0.1), n=100)
    p32 = lpjax.riemann_problem((1, 0, 1), (0.125, 0, 0.1), n=100, precision="float32")
    r64, r32 = lpjax.run(p64, 0.2), lpjax.run(p32, 0.2)
    assert r32.state.P.dtype == jnp.float32
    assert np.max(np.abs(r32.rho - r64.rho)) < 1e-3


@pytest.mark.parametrize("bnd", [("wall", "wall"), ("outflow", "outflow"), ("wall", "vacuum")])
def test_boundary_input_accounts_for_every_change(bnd):
    """With walls and open ends momentum and energy change; all of it is what the ends put
    in, so the drift of the conservative scheme stays at round-off."""
    p = lpjax.riemann_problem((1, 0.5, 1), (0.125, -0.3, 0.1), n=100, boundary=bnd)
    r = lpjax.run(p, 0.3)
    c = r.conservation
    assert abs(c["momentum_rel_change"]) > 1e-3
    assert abs(c["momentum_rel_drift"]) < 1e-12
    assert abs(c["energy_rel_drift"]) < 1e-12
