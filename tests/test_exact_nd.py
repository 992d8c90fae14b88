"""Tests of the analytic 2D/3D references (lpjax.exact_nd): published constants and the
conservation laws each solution must satisfy."""

import math

import numpy as np
import pytest

from lpjax.exact_nd import (gresho_state, noh_state, sedov_alpha, sedov_profile, sedov_shock_radius,
                            vacuum_front_speed, yee_state)
from lpjax.riemann_exact import solve


# ---------------------------------------------------------------------------
# Sedov-Taylor
# ---------------------------------------------------------------------------
# Published values, gamma = 1.4. Kamm & Timmes (LA-UR-07-2849) standard test problems, as
# distributed with their sedov3.f in LANL ExactPack (SphericalSedov, CylindricalSedov,
# PlanarSedov): E = 0.851072, 0.311357, 0.0673185 put the shock at R = 1, 0.75, 0.5 at
# t = 1 (rho0 = 1), i.e. alpha = E / R^(dim+2). For dim=1 their energy integral uses
# dV = dx (the half-space x >= 0). Their E values place R to ~4 digits only (planar:
# R = 0.49988), hence the looser tolerances for dim = 1, 2.
@pytest.mark.parametrize("dim, E, R, rtol", [
    (3, 0.851072, 1.0, 1e-5),
    (2, 0.311357, 0.75, 1e-4),
    (1, 0.0673185, 0.5, 1e-3),
])
def test_sedov_alpha_kamm_timmes_gamma_1_4(dim, E, R, rtol):
    assert sedov_alpha(1.4, dim) == pytest.approx(E / R ** (dim + 2), rel=rtol)
    assert sedov_shock_radius(1.0, E, 1.0, 1.4, dim) == pytest.approx(R, rel=rtol)


def test_sedov_alpha_classical_values():
    # Landau & Lifshitz, Fluid Mechanics (strong explosion): R = beta (E t^2/rho)^(1/5) with
    # beta = 1.033 for air (gamma = 7/5), so alpha = beta^-5 (beta given to 4 digits).
    assert sedov_alpha(1.4, 3) == pytest.approx(1.033 ** -5, rel=3e-3)
    # gamma = 5/3, spherical: Kamm & Timmes give alpha = 0.4936.
    assert sedov_alpha(5.0 / 3.0, 3) == pytest.approx(0.4936, abs=1e-4)


def _kamm_timmes_alpha(gamma, j, n=600, k=12, pieces=40):
    """Independent reference: Sedov's closed form for lambda(V), g(V), h(V) (omega = 0) and
    the energy integrals as written by Kamm (LA-UR-00-6055, 2000) and coded in Timmes'
    sedov3.f (planar: alpha = J1/2 + J2/(gamma-1)), by Gauss-Legendre on V = V0 + (V2 - V0) tau^k (integrable endpoint
    singularity at the centre V0 = 2/(gamma (j+2))). Singular at gamma = 2."""
    a, b, c = (j + 2) * (gamma + 1) / 4, (gamma + 1) / (gamma - 1), (j + 2) * gamma / 2
    d = (j + 2) * (gamma + 1) / ((j + 2) * (gamma + 1) - 2 * (2 + j * (gamma - 1)))
    e = (2 + j * (gamma - 1)) / 2
    a0, a2 = 2 / (j + 2), -(gamma - 1) / (2 * (gamma - 1) + j)
    a1 = (gamma * (j + 2) / (2 + j * (gamma - 1))
          * (2 * j * (2 - gamma) / (gamma * (j + 2) ** 2) - a2))
    a3, a4, a5 = j / (2 * (gamma - 1) + j), a1 * (j + 2) / (2 - gamma), -2 / (2 - gamma)
    V0, V2 = 2 / (gamma * (j + 2)), 4 / ((j + 2) * (gamma + 1))
    x, w = np.polynomial.legendre.leggauss(n)
    J1 = J2 = 0.0
    edges = np.linspace(0.0, 1.0, pieces + 1)
    for lo, hi in zip(edges[:-1], edges[1:]):
        tau = lo + (hi - lo) * (x + 1) / 2
        dv = (V2 - V0) * tau**k
        V = V0 + dv
        wV = (V2 - V0) * k * tau ** (k - 1) * w * (hi - lo) / 2
        x1, x2, x3, x4 = a * V, b * c * dv, d * (1 - e * V), b * (1 - c * V / gamma)
        lam = x1**-a0 * x2**-a2 * x3**-a1
        dlam = -lam * (a0 * a / x1 + a2 * b * c / x2 - a1 * d * e / x3)
        g = x2**a3 * x3**a4 * x4**a5
        h = x1 ** (a0 * j) * x3 ** (a4 - 2 * a1) * x4 ** (1 + a5)
        J1 += np.sum(b * lam ** (j + 1) * g * V * V * dlam * wV)
        J2 += np.sum(8 / ((gamma + 1) * (j + 2) ** 2) * lam ** (j - 1) * h * dlam * wV)
    if j == 1:
        return 0.5 * J1 + J2 / (gamma - 1)
    return (j - 1) * math.pi * (J1 + 2 * J2 / (gamma - 1))


@pytest.mark.parametrize("gamma", [1.2, 1.4, 5.0 / 3.0, 2.5, 3.0])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_sedov_alpha_matches_closed_form(gamma, dim):
    assert sedov_alpha(gamma, dim) == pytest.approx(_kamm_timmes_alpha(gamma, dim), rel=1e-9)


def test_sedov_alpha_smooth_through_gamma_2():
    # The closed form is singular at gamma = 2 (Book's omega_3 case); the ODE
    # integration is not: alpha(2) lies on the smooth curve through its neighbours
    # (cubic interpolation from gamma = 2 +- 0.01, 0.02, error O(0.01^4)).
    for dim in (1, 2, 3):
        a = [sedov_alpha(g, dim) for g in (1.98, 1.99, 2.0, 2.01, 2.02)]
        interp = (-a[0] + 4 * a[1] + 4 * a[3] - a[4]) / 6
        assert abs(a[2] - interp) < 1e-6 * a[2]


def test_sedov_shock_radius_scaling():
    for dim in (1, 2, 3):
        t = np.array([0.1, 0.5, 2.0])
        R = sedov_shock_radius(t, 2.0, 1.5, 1.4, dim)
        np.testing.assert_allclose(sedov_alpha(1.4, dim) * 1.5 * R ** (dim + 2) / t**2, 2.0,
                                   rtol=1e-13)
        np.testing.assert_allclose(R[1:] / R[:-1], (t[1:] / t[:-1]) ** (2.0 / (dim + 2)),
                                   rtol=1e-13)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0])
def test_sedov_profile_holds_the_swept_mass_and_the_blast_energy(gamma, dim):
    # The profile is built from the momentum, entropy and energy equations; the mass it
    # holds is an independent check: all the gas the shock swept, rho0 |ball of radius R|.
    # Its energy integral must give back E (the constant alpha was defined by it), which
    # checks the interpolation and u = Rdot xi V, p = rho0 Rdot^2 P.
    t, E, rho0 = 0.5, 1.3, 1.7
    R = sedov_shock_radius(t, E, rho0, gamma, dim)
    r = R * np.linspace(0.0, 1.0, 400_001)
    rho, u, p = sedov_profile(r, t, E, rho0, gamma, dim)
    shell = {2: 2 * np.pi * r, 3: 4 * np.pi * r ** 2}[dim]
    ball = {2: np.pi * R ** 2, 3: 4 / 3 * np.pi * R ** 3}[dim]
    assert np.trapezoid(rho * shell, r) == pytest.approx(rho0 * ball, rel=2e-6)
    assert np.trapezoid((0.5 * rho * u ** 2 + p / (gamma - 1)) * shell, r) == pytest.approx(E, rel=2e-6)


def test_sedov_profile_meets_the_strong_shock_jump_and_cold_gas_outside():
    gamma, dim, t, E, rho0 = 1.4, 2, 0.5, 1.0, 1.0
    R = sedov_shock_radius(t, E, rho0, gamma, dim)
    Rdot = 2.0 / (dim + 2) * R / t
    rho, u, p = sedov_profile(np.array([R, 1.01 * R, 3 * R]), t, E, rho0, gamma, dim)
    np.testing.assert_allclose([rho[0], u[0], p[0]],
                               [rho0 * (gamma + 1) / (gamma - 1), 2 * Rdot / (gamma + 1),
                                2 * rho0 * Rdot ** 2 / (gamma + 1)], rtol=1e-12)
    np.testing.assert_array_equal(rho[1:], rho0)
    np.testing.assert_array_equal(u[1:], 0.0)
    np.testing.assert_array_equal(p[1:], 0.0)
    # the core: rho ~ r^(dim / (gamma - 1)) (isentropic at the core's pressure, which levels
    # off), u ~ r
    rho_c, u_c, p_c = sedov_profile(np.array([1e-3 * R, 2e-3 * R]), t, E, rho0, gamma, dim)
    assert rho_c[1] / rho_c[0] == pytest.approx(2.0 ** (dim / (gamma - 1)), rel=1e-4)
    assert p_c[1] == pytest.approx(p_c[0], rel=1e-9)
    assert u_c[1] == pytest.approx(2 * u_c[0], rel=1e-6)


def test_sedov_alpha_rejects_nonstandard():
    with pytest.raises(ValueError):
        sedov_alpha(1.4, 4)
    with pytest.raises(ValueError):
        sedov_alpha(1.0, 3)
    with pytest.raises(ValueError):
        sedov_alpha(7.5, 3)  # vacuum case: gamma > 7 in 3D


# ---------------------------------------------------------------------------
# Gresho-Chan vortex
# ---------------------------------------------------------------------------
def _radial_derivative(P_of_r, r, h=1e-5):
    return (P_of_r(r + h) - P_of_r(r - h)) / (2 * h)


@pytest.mark.parametrize("rho0, P0", [(1.0, None), (2.5, 0.3)])
def test_gresho_radial_balance(rho0, P0):
    r = np.linspace(1e-3, 0.7, 2001)
    r = r[(np.abs(r - 0.2) > 1e-4) & (np.abs(r - 0.4) > 1e-4)]  # off the kinks of P''
    v, _ = gresho_state(r, rho0=rho0, P0=P0)
    dPdr = _radial_derivative(lambda x: gresho_state(x, rho0=rho0, P0=P0)[1], r)
    np.testing.assert_allclose(dPdr, rho0 * v**2 / r, rtol=0, atol=1e-6)


def test_gresho_continuity_and_values():
    for r0 in (0.2, 0.4):
        below, above = np.nextafter(r0, 0.0), np.nextafter(r0, 1.0)
        vb, Pb = gresho_state(below)
        va, Pa = gresho_state(above)
        assert abs(Pb - Pa) < 1e-12 and abs(vb - va) < 1e-12
    v, P = gresho_state(np.array([0.0, 0.2, 1.0]))
    np.testing.assert_allclose(v, [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(P, [5.0, 5.5, 3.0 + 4.0 * math.log(2.0)], rtol=1e-14)


# ---------------------------------------------------------------------------
# Isentropic (Yee) vortex
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("gamma, beta", [(1.4, 5.0), (5.0 / 3.0, 3.0)])
def test_yee_radial_balance_and_isentropy(gamma, beta):
    r = np.linspace(0.02, 6.0, 1500)
    for theta in (0.0, 0.7, 2.9):
        c, s = math.cos(theta), math.sin(theta)
        rho, ux, uy, P = yee_state(r * c, r * s, gamma, beta)
        v_phi = c * uy - s * ux
        np.testing.assert_allclose(c * ux + s * uy, 0.0, atol=1e-15)  # purely azimuthal
        dPdr = _radial_derivative(lambda x: yee_state(x * c, x * s, gamma, beta)[3], r)
        np.testing.assert_allclose(dPdr, rho * v_phi**2 / r, rtol=0, atol=1e-6)
        np.testing.assert_allclose(P / rho**gamma, 1.0, rtol=1e-12)
    rho, ux, uy, P = yee_state(10.0, -10.0, gamma, beta)  # far field: rest state
    assert abs(rho - 1.0) < 1e-12 and abs(P - 1.0) < 1e-12 and abs(ux) + abs(uy) < 1e-12


def test_yee_peak_speed():
    # v_phi = beta/(2 pi) r exp((1-r^2)/2) peaks at r = 1 with value beta/(2 pi).
    _, _, uy, _ = yee_state(np.array([0.9, 1.0, 1.1]), np.zeros(3))
    assert uy[1] == pytest.approx(5.0 / (2 * math.pi), rel=1e-14)
    assert uy[1] > uy[0] and uy[1] > uy[2]


# ---------------------------------------------------------------------------
# Noh implosion
# ---------------------------------------------------------------------------
def _shock_frame_fluxes(rho, u, P, D, gamma):
    w = u - D
    e = P / ((gamma - 1.0) * rho)
    return np.array([rho * w, rho * w * w + P, rho * w * (e + 0.5 * w * w) + P * w])


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("gamma, rho0, u0, t", [(5.0 / 3.0, 1.0, 1.0, 0.6),
                                                 (1.4, 2.0, 3.0, 0.25)])
def test_noh_rankine_hugoniot(dim, gamma, rho0, u0, t):
    r_s = 0.5 * (gamma - 1.0) * u0 * t
    D = r_s / t
    pre = [float(q) for q in noh_state(np.nextafter(r_s, np.inf), t, dim, gamma, rho0, u0)]
    post = [float(q) for q in noh_state(np.nextafter(r_s, 0.0), t, dim, gamma, rho0, u0)]
    assert pre[1] == -u0 and pre[2] == 0.0 and post[1] == 0.0 and post[2] > 0.0
    F_pre = _shock_frame_fluxes(*pre, D, gamma)
    F_post = _shock_frame_fluxes(*post, D, gamma)
    scale = np.abs(F_pre)
    np.testing.assert_allclose(F_post, F_pre, rtol=0, atol=1e-12 * scale.max())
    assert np.all(scale > 0)


@pytest.mark.parametrize("dim, rho_in", [(1, 4.0), (2, 16.0), (3, 64.0)])
def test_noh_inner_state(dim, rho_in):
    rho, u, P = noh_state(np.array([0.0, 0.1, 0.19]), 0.6, dim)  # r_s = 0.2
    np.testing.assert_allclose(rho, rho_in, rtol=1e-14)
    np.testing.assert_allclose(u, 0.0)
    np.testing.assert_allclose(P, rho_in / 3.0, rtol=1e-14)  # (gamma-1)/2 rho u0^2


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_noh_outer_flow_conserves_mass(dim):
    # rho_t + r^(1-dim) d(r^(dim-1) rho u)/dr = 0 in the converging pre-shock flow.
    r, t, h = np.linspace(0.5, 2.0, 50), 0.6, 1e-5
    rho_t = (noh_state(r, t + h, dim)[0] - noh_state(r, t - h, dim)[0]) / (2 * h)

    def flux(x):
        rho, u, _ = noh_state(x, t, dim)
        return x ** (dim - 1) * rho * u

    div = (flux(r + h) - flux(r - h)) / (2 * h) / r ** (dim - 1)
    np.testing.assert_allclose(rho_t + div, 0.0, atol=1e-8)
    rho0_t0, _, _ = noh_state(np.array([0.0, 1.0]), 0.0, dim)
    np.testing.assert_allclose(rho0_t0, 1.0)


# ---------------------------------------------------------------------------
# Expansion into vacuum
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0, 3.0])
def test_vacuum_front_speed(gamma):
    rho0, p0 = 1.3, 0.7
    c0 = math.sqrt(gamma * p0 / rho0)
    front = float(vacuum_front_speed(c0, gamma))
    rs = solve(rho0, 0.0, p0, 0.0, 0.0, 0.0, gamma)  # gas at rest on the left, vacuum right
    rho, u, p = rs.sample(np.array([front * (1 - 1e-6), front * (1 + 1e-6)]))
    assert rho[0] > 0.0 and rho[1] == 0.0  # the gas ends exactly at the front
    # Riemann invariant u + 2c/(gamma-1) across the fan equals the front speed (c = 0 there).
    xi = np.linspace(-c0 * 0.99, front * 0.99, 7)
    rho, u, p = rs.sample(xi)
    c = np.sqrt(gamma * p / rho)
    np.testing.assert_allclose(u + 2 * c / (gamma - 1), front, rtol=1e-12)
