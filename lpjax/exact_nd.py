"""Analytic reference solutions for 2D/3D compressible-flow verification (host-side numpy).

Plain numpy, float64, no JAX: these are references to compare a run against, not part of
the solver. All problems are for a polytropic ideal gas, ``P = (gamma - 1) rho e``.

* :func:`sedov_alpha`, :func:`sedov_shock_radius`, :func:`sedov_profile`: the Sedov-Taylor point blast
  (L. I. Sedov, *Similarity and Dimensional Methods in Mechanics*, 1959, ch. IV;
  J. R. Kamm & F. X. Timmes, "On efficient generation of numerically robust Sedov
  solutions", LA-UR-07-2849, 2007).
* :func:`gresho_state`: the Gresho-Chan vortex (R. Liska & B. Wendroff, SIAM J. Sci.
  Comput. 25 (2003) 995).
* :func:`yee_state`: the isentropic vortex (H. C. Yee, N. D. Sandham & M. J. Djomehri,
  J. Comput. Phys. 150 (1999) 199).
* :func:`noh_state`: Noh's implosion (W. F. Noh, J. Comput. Phys. 72 (1987) 78).
* :func:`vacuum_front_speed`: the escape speed of a gas expanding into vacuum (Toro,
  *Riemann Solvers and Numerical Methods for Fluid Dynamics*, 3rd ed., sec. 4.6).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

__all__ = [
    "sedov_alpha", "sedov_shock_radius", "sedov_profile", "gresho_state", "yee_state", "noh_state",
    "vacuum_front_speed",
]

# Sedov integration: RK4 in s = ln(r/R) from the shock (s = 0) to r/R = exp(_S_MIN), on a
# grid graded towards the shock (see sedov_alpha).
_S_MIN = -20.0
_BETA = 6.0
_N_STEPS = 2000


def _sedov_rhs(lnq: float, lnG: float, lnP: float, s: float, gamma: float, dim: int):
    """d/ds of (ln q, ln G, ln P, energy integral), s = ln xi, xi = r/R, q = gamma V - 1.

    Similarity form u = (delta r/t) V, rho = rho0 G, p = rho0 Rdot^2 P, c^2 = (delta r/t)^2 Z
    with R = R0 t^delta, delta = 2/(dim+2) (Sedov 1959, ch. IV). Mass, momentum and
    entropy conservation give, with U = xi V,

        dU/dxi = [Z (dim-1) V - dim Z/gamma + (dim/2) V (V-1)] / ((V-1)^2 - Z),
        xi G'/G = -(dU/dxi + (dim-1) V)/(V-1),   xi P'/P = dim/(V-1) + gamma xi G'/G,

    and Z is eliminated with Sedov's exact energy integral (the energy flux through a
    surface xi = const balances the growth of the energy inside it; Sedov ch. IV,
    Landau & Lifshitz, *Fluid Mechanics*, "strong explosion"):

        Z = gamma (gamma-1) V^2 (1-V) / (2 q),   q = gamma V - 1.

    That leaves, without cancellation as q -> 0 at the centre (V -> 1/gamma),

        dV/ds = q V [dim q - (dim-2) V - 2] / (2 q (1-V) - gamma (gamma-1) V^2),
        d ln G/ds = (dV/ds + dim V)/(1-V),   d ln P/ds = (dim q + gamma dV/ds)/(1-V).

    On the energy-integral curve the inward integration is stable, q ~ xi^kappa with
    kappa = (dim + 2 gamma - 2)/(gamma - 1); ln q is smooth in s (the full (V, Z) system
    is unstable inward).
    """
    q = math.exp(lnq)
    V = (1.0 + q) / gamma
    dlnq = (gamma * V * (dim * q - (dim - 2) * V - 2.0)
            / (2.0 * q * (1.0 - V) - gamma * (gamma - 1.0) * V * V))
    dV = q * dlnq / gamma
    dlnG = (dV + dim * V) / (1.0 - V)
    dlnP = (dim * q + gamma * dV) / (1.0 - V)
    xi = math.exp(s)
    # energy density rho u^2/2 + p/(gamma-1) in units of rho0 Rdot^2, times xi^(dim-1) dxi/ds
    dI = (0.5 * math.exp(lnG) * V * V * xi * xi + math.exp(lnP) / (gamma - 1.0)) * xi ** dim
    return dlnq, dlnG, dlnP, dI


@lru_cache(maxsize=None)
def sedov_alpha(gamma: float, dim: int) -> float:
    """Energy constant alpha of the Sedov-Taylor blast: ``E = alpha rho0 R^(dim+2) / t^2``.

    Self-similar strong point explosion in a uniform cold gas of density ``rho0``
    (Sedov 1959, ch. IV; Kamm & Timmes 2007, "standard" case, omega = 0). ``dim`` = 1
    (planar), 2 (cylindrical), 3 (spherical); ``R`` is the shock radius and

        E = sigma_dim int_0^R (rho u^2/2 + p/(gamma-1)) r^(dim-1) dr,
        alpha = sigma_dim (2/(dim+2))^2 int_0^1 (G U^2/2 + P/(gamma-1)) xi^(dim-1) dxi,

    with sigma = 4 pi, 2 pi, 1 for dim = 3, 2, 1. So ``E`` is the total energy for dim=3,
    the energy per unit length for dim=2, and for dim=1 the energy per unit area *on one
    side* of the symmetry plane, x >= 0 (Kamm & Timmes, and their code sedov3.f, use
    ``dV = dx``): a symmetric slab blast holding ``E_tot`` per unit area in -R < x < R has
    ``E = E_tot/2``, equivalently the full-slab constant is ``2 alpha``.

    The similarity ODEs (see ``_sedov_rhs``) are integrated with classical RK4 in
    ln(r/R) from the strong-shock state ``U = 2/(gamma+1)``, ``G = (gamma+1)/(gamma-1)``,
    ``P = 2/(gamma+1)`` down to r/R = e^-20, plus the constant-pressure core below it,
    on 2000 steps graded towards the shock. Relative accuracy ~1e-11 for gamma in
    1.1 .. 5 (checked against a quadrature of Sedov's closed form as written by Kamm,
    LA-UR-00-6055, 2000, and coded in Timmes' sedov3.f; that form is singular at
    gamma = 2, this integration is not).
    Values: gamma = 1.4 -> 0.53874, 0.98407, 0.85107 (dim 1, 2, 3); gamma = 5/3 ->
    0.30147, 0.56428, 0.49359.

    Raises ``ValueError`` outside the standard case (``dim`` not 1-3, ``gamma <= 1`` or so
    large that a vacuum forms at the centre: ``4/((dim+2)(gamma+1)) >= 2/(dim (gamma-1)
    + 2)``, i.e. gamma >= 7 for dim = 3).
    """
    _, _, _, lnP, energy = _sedov_curve(float(gamma), dim)
    # -energy[-1]: integrated from s = 0 downwards; add the core xi < xi_min at its pressure.
    integral = -energy[-1] + math.exp(lnP[-1]) / (gamma - 1.0) * math.exp(dim * _S_MIN) / dim
    sigma = {1: 1.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}[dim]
    return sigma * (2.0 / (dim + 2)) ** 2 * integral


@lru_cache(maxsize=None)
def _sedov_curve(gamma: float, dim: int):
    """The similarity curve of :func:`sedov_alpha` from the shock inwards: arrays of s =
    ln(r/R), ln q, ln G, ln P and the energy integral, at the 2001 points of its RK4 grid
    (read-only numpy arrays; cached per (gamma, dim))."""
    if dim not in (1, 2, 3):
        raise ValueError(f"dim must be 1, 2 or 3, got {dim!r}")
    if not gamma > 1.0:
        raise ValueError(f"gamma must be > 1, got {gamma!r}")
    if not 4.0 / ((dim + 2) * (gamma + 1.0)) < 2.0 / (dim * (gamma - 1.0) + 2.0):
        raise ValueError(f"gamma={gamma} dim={dim} is not the standard Sedov case (vacuum)")
    # strong shock: V = U = 2/(gamma+1), so q = (gamma-1)/(gamma+1)
    y = (math.log((gamma - 1.0) / (gamma + 1.0)), math.log((gamma + 1.0) / (gamma - 1.0)),
         math.log(2.0 / (gamma + 1.0)), 0.0)
    # RK4 on a uniform grid in tau in [0, 1], s(tau) = _S_MIN expm1(_BETA tau)/expm1(_BETA):
    # steps ~400 times finer at the shock (thin shell for gamma -> 1) than at the centre.
    scale = _S_MIN / math.expm1(_BETA)

    def f(tau, y):
        ds = scale * _BETA * math.exp(_BETA * tau)
        s = scale * math.expm1(_BETA * tau)
        return tuple(ds * k for k in _sedov_rhs(*y[:3], s, gamma, dim))

    def axpy(y, a, k):
        return tuple(yi + a * ki for yi, ki in zip(y, k))

    h = 1.0 / _N_STEPS
    out = [y]
    for i in range(_N_STEPS):
        tau = i * h
        k1 = f(tau, y)
        k2 = f(tau + 0.5 * h, axpy(y, 0.5 * h, k1))
        k3 = f(tau + 0.5 * h, axpy(y, 0.5 * h, k2))
        k4 = f(tau + h, axpy(y, h, k3))
        y = tuple(yi + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
                  for yi, a, b, c, d in zip(y, k1, k2, k3, k4))
        out.append(y)
    arr = np.array(out).T
    s = scale * np.expm1(_BETA * np.linspace(0.0, 1.0, _N_STEPS + 1))
    curve = (s, *arr)
    for a in curve:
        a.flags.writeable = False
    return curve


def sedov_shock_radius(t, E, rho0, gamma, dim):
    """Sedov-Taylor shock radius ``R = (E t^2 / (alpha rho0))^(1/(dim+2))``.

    ``E`` follows the convention of :func:`sedov_alpha` (for dim=1: the energy per unit
    area in x >= 0, half that of a symmetric slab blast). Vectorised over ``t`` and ``E``.
    """
    alpha = sedov_alpha(gamma, dim)
    return (np.asarray(E, float) * np.asarray(t, float) ** 2 / (alpha * rho0)) ** (1.0 / (dim + 2))


def sedov_profile(r, t, E, rho0, gamma, dim):
    """(rho, u_r, p) of the Sedov-Taylor blast at radii ``r`` and time ``t``.

    From the similarity curve of :func:`sedov_alpha`, interpolated in ln(r/R) (its grid is
    finest at the shock): with xi = r/R and Rdot = (2/(dim+2)) R/t,

        rho = rho0 G(xi),   u_r = Rdot xi V(xi),   p = rho0 Rdot^2 P(xi),   V = (1 + q)/gamma,

    and the undisturbed cold gas (rho0, 0, 0) outside the shock, xi > 1. Below the curve's
    last point (xi = e^-20) the core holds its pressure and G, u -> 0.
    """
    s_, lnq, lnG, lnP, _ = _sedov_curve(float(gamma), dim)
    R = sedov_shock_radius(t, E, rho0, gamma, dim)
    Rdot = 2.0 / (dim + 2) * R / t
    xi = np.asarray(r, float) / R
    inside = xi <= 1.0
    s = np.log(np.clip(xi, np.exp(s_[-1]), 1.0))
    # np.interp needs increasing abscissae: the curve runs from s = 0 down to _S_MIN
    G = np.exp(np.interp(s, s_[::-1], lnG[::-1]))
    V = (1.0 + np.exp(np.interp(s, s_[::-1], lnq[::-1]))) / gamma
    P = np.exp(np.interp(s, s_[::-1], lnP[::-1]))
    small = xi < np.exp(s_[-1])
    rho = np.where(inside, rho0 * np.where(small, 0.0, G), rho0)
    u = np.where(inside, Rdot * xi * V, 0.0)
    p = np.where(inside, rho0 * Rdot ** 2 * P, 0.0)
    return rho, u, p


def gresho_state(r, gamma=5.0 / 3.0, rho0=1.0, P0=None):
    """Gresho-Chan vortex (Liska & Wendroff 2003): ``(v_phi, P)`` at radius ``r``.

    Uniform density ``rho0``, azimuthal velocity

        v_phi = 5 r          (r < 0.2),     2 - 5 r   (0.2 <= r < 0.4),     0   (r >= 0.4),

    and the pressure that balances the centrifugal force, ``dP/dr = rho0 v_phi^2 / r``:

        P = P0 + rho0 * { 12.5 r^2                               (r < 0.2)
                          12.5 r^2 - 20 r + 4 ln(5 r) + 4         (0.2 <= r < 0.4)
                          4 ln 2 - 2                              (r >= 0.4) },

    with ``P0 = 5`` by default (Liska & Wendroff's value; rho0 = 1 there). The vortex is a
    steady solution of the Euler equations for any ``gamma``, which is accepted for a
    uniform signature only and does not enter. Vectorised over ``r`` (``r >= 0``).
    """
    del gamma
    P0 = 5.0 if P0 is None else float(P0)
    r = np.asarray(r, float)
    inner, mid = r < 0.2, (r >= 0.2) & (r < 0.4)
    v = np.where(inner, 5.0 * r, np.where(mid, 2.0 - 5.0 * r, 0.0))
    r_mid = np.where(mid, r, 0.2)  # keeps log() finite off the middle ring
    dp = np.where(inner, 12.5 * r**2,
                  np.where(mid, 12.5 * r_mid**2 - 20.0 * r_mid + 4.0 * np.log(5.0 * r_mid) + 4.0,
                           4.0 * math.log(2.0) - 2.0))
    return v, P0 + rho0 * dp


def yee_state(dx, dy, gamma=1.4, beta=5.0):
    """Isentropic vortex (Yee, Sandham & Djomehri 1999): ``(rho, ux, uy, P)``.

    Perturbation of the state rho = P = T = 1 (T = P/rho) at offsets ``(dx, dy)`` from the
    vortex centre, r^2 = dx^2 + dy^2:

        (ux, uy) = beta/(2 pi) exp((1 - r^2)/2) (-dy, dx),
        T = 1 - (gamma - 1) beta^2 / (8 gamma pi^2) exp(1 - r^2),
        rho = T^(1/(gamma-1)),   P = rho T = rho^gamma.

    No background flow is added, so the vortex is stationary and the solution steady
    (radial balance dP/dr = rho v_phi^2/r, isentropic P/rho^gamma = 1). Vectorised.
    """
    dx, dy = np.asarray(dx, float), np.asarray(dy, float)
    r2 = dx * dx + dy * dy
    amp = beta / (2.0 * math.pi) * np.exp(0.5 * (1.0 - r2))
    T = 1.0 - (gamma - 1.0) * beta**2 / (8.0 * gamma * math.pi**2) * np.exp(1.0 - r2)
    rho = T ** (1.0 / (gamma - 1.0))
    return rho, -amp * dy, amp * dx, rho * T


def noh_state(r, t, dim, gamma=5.0 / 3.0, rho0=1.0, u0=1.0):
    """Noh's implosion (Noh 1987): ``(rho, u_r, P)`` at radius ``r`` and time ``t``.

    Cold gas (P = 0) of density ``rho0`` moving at ``u_r = -u0`` towards the origin
    (plane, axis or point for dim = 1, 2, 3); a shock reflects from it at speed
    D = (gamma - 1) u0 / 2, so r_s = (gamma - 1) u0 t / 2.

    Outside (r > r_s), converging free flow: rho = rho0 (1 + u0 t / r)^(dim-1),
    u_r = -u0, P = 0. Inside (r < r_s), gas at rest:

        rho_in = rho0 ((gamma+1)/(gamma-1))^dim,   u_r = 0,   P_in = (gamma-1)/2 rho_in u0^2.

    From Rankine-Hugoniot in the shock frame with the pre-shock density
    rho_1 = rho0 ((gamma+1)/(gamma-1))^(dim-1): mass rho_1 (u0 + D) = rho_in D gives rho_in;
    momentum gives P_in = rho_1 (u0 + D) u0 = (gamma-1)/2 rho_in u0^2; the energy flux is then
    balanced, with specific internal energy e_in = u0^2/2 behind the shock. For gamma = 5/3:
    rho_in = 4, 16, 64 and P_in = 4/3, 16/3, 64/3 (dim = 1, 2, 3). At r = r_s exactly the
    outer (pre-shock) state is returned. Vectorised over ``r`` (``r >= 0``, ``t >= 0``).
    """
    r = np.asarray(r, float)
    r_s = 0.5 * (gamma - 1.0) * u0 * t
    inside = r < r_s
    rho_in = rho0 * ((gamma + 1.0) / (gamma - 1.0)) ** dim
    ratio = np.where(r > 0.0, u0 * t / np.where(r > 0.0, r, 1.0), 0.0)
    rho = np.where(inside, rho_in, rho0 * (1.0 + ratio) ** (dim - 1))
    u = np.where(inside, 0.0, -u0)
    P = np.where(inside, 0.5 * (gamma - 1.0) * rho_in * u0**2, 0.0)
    return rho, u, P


def vacuum_front_speed(c0, gamma):
    """Escape speed ``2 c0 / (gamma - 1)`` of a gas at rest (sound speed ``c0``) expanding
    into vacuum: the Riemann invariant u + 2c/(gamma-1) is constant across the rarefaction
    and c = 0 at the front (Toro 2009, sec. 4.6.1)."""
    return 2.0 * np.asarray(c0, float) / (gamma - 1.0)
