"""Builders for 1D initial states: Riemann problems (one or two materials), smooth acoustic
waves, gas columns.

A :class:`Problem` is the initial particle state, its EOS and its boundaries. Builders
validate their input and say what is wrong (non-positive density or pressure, gamma <= 1,
too few particles, non-finite values). They are traceable in the velocities and
pressures (and in gamma), so ``jax.grad`` can differentiate a run with respect to them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import jax.numpy as jnp
import numpy as np

from . import precision as _precision
from .boundary import Boundary
from .eos import EOS, PolytropicGas
from .materials import per_particle
from .state import Particles

MIN_PARTICLES = 8
LAYOUTS = ("uniform", "equal-mass")


@dataclass
class Problem:
    """Initial state, material and boundaries of a 1D run."""

    state: Particles
    eos: EOS
    boundary: Boundary
    name: str = "problem"
    meta: dict = field(default_factory=dict)


def _concrete(v):
    try:
        return np.asarray(v, dtype=float)
    except Exception:
        return None


def _offending(c, ok) -> str:
    """What a check found: the value itself, or for an array the first offending entry,
    its index and how many offend (not the whole array)."""
    c, ok = np.asarray(c), np.asarray(ok)
    if c.size <= 1:
        return f"{c.reshape(-1)[0] if c.size else c}"
    bad = np.argwhere(~ok)
    i = tuple(int(k) for k in bad[0])
    where = i[0] if len(i) == 1 else i
    return f"{c[i]} at index {where} ({len(bad)} of {ok.size} entries)"


def check_state(name: str, rho, u, P, eos=None):
    """Raise ValueError naming a non-physical or non-finite primitive state."""
    for q, v in (("density", rho), ("velocity", u), ("pressure", P)):
        c = _concrete(v)
        if c is not None and not np.all(np.isfinite(c)):
            raise ValueError(f"{name}: {q} must be finite; got {_offending(c, np.isfinite(c))}")
    r = _concrete(rho)
    if r is not None and not np.all(r > 0):
        raise ValueError(f"{name}: density must be > 0; got {_offending(r, r > 0)}")
    p = _concrete(P)
    fl = None if eos is None else _concrete(eos.pressure_floor)
    floor = 0.0 if fl is None else float(np.min(fl))
    if p is not None and not np.all(p > floor):
        what = "> 0" if floor == 0.0 else f"> {floor:g} (the EOS floor)"
        raise ValueError(f"{name}: pressure must be {what}; got {_offending(p, p > floor)}")


def _check_n(n):
    if not isinstance(n, (int, np.integer)) or n < MIN_PARTICLES:
        raise ValueError(f"particle count n must be an integer >= {MIN_PARTICLES}; got {n!r}")


def _eos(gamma, eos):
    if eos is not None:
        return eos
    g = _concrete(gamma)
    if g is not None and not (np.isfinite(g) and g > 1.0):
        raise ValueError(f"gamma must be finite and > 1; got {g}")
    return PolytropicGas(gamma)


def riemann_problem(left, right, *, gamma=1.4, n=400, x0=0.5, domain=(0.0, 1.0),
                    boundary=("wall", "wall"), layout="uniform", eos=None,
                    precision="float64", name="riemann") -> Problem:
    """A shock tube: state ``left`` = (rho, u, P) for x < x0 and ``right`` for x > x0.

    Args:
        left, right: primitive states (rho, u, P).
        gamma: polytropic exponent (ignored when ``eos`` is given).
        n: total number of particles.
        x0: initial position of the discontinuity.
        domain: (a, b); boundary kinds at a and b (see :mod:`lpjax.boundary`).
        layout: "uniform" (equal spacing, masses rho dx) or "equal-mass" (spacing
            inversely proportional to density; needs concrete densities).
        precision: "float64" or "float32".
    """
    a, b = _check_tube(n, x0, domain, layout)
    eos = _eos(gamma, eos)
    check_state("left state", *left, eos)
    check_state("right state", *right, eos)
    state, bnd = _tube(left, right, n, x0, a, b, boundary, layout, precision)
    return Problem(state, eos, bnd, name,
                   {"left": left, "right": right, "x0": x0, "gamma": gamma, "layout": layout})


def _check_tube(n, x0, domain, layout):
    _check_n(n)
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {', '.join(LAYOUTS)}; got {layout!r}")
    a, b = float(domain[0]), float(domain[1])
    if not (a < x0 < b):
        raise ValueError(f"x0={x0} must lie inside the domain ({a}, {b})")
    return a, b


def _tube(left, right, n, x0, a, b, boundary, layout, precision):
    """Particles of a shock tube on [a, b] with the jump at x0, and its boundaries."""
    (rl, ul, pl), (rr, ur, pr) = left, right
    bnd = Boundary(boundary[0], boundary[1], a, b).validate()
    dt_ = _precision.dtype(precision)
    if layout == "uniform":
        dx = (b - a) / n
        xc = a + (np.arange(n) + 0.5) * dx
        is_left = jnp.asarray(xc < x0)
        widths = jnp.full(n, dx, dt_)
    else:
        r_l, r_r = _concrete(rl), _concrete(rr)
        if r_l is None or r_r is None:
            raise ValueError("layout 'equal-mass' needs concrete densities (not traced values)")
        ml, mr = r_l * (x0 - a), r_r * (b - x0)
        n_l = int(np.clip(round(n * ml / (ml + mr)), 1, n - 1))
        wl, wr = (x0 - a) / n_l, (b - x0) / (n - n_l)
        w = np.concatenate([np.full(n_l, wl), np.full(n - n_l, wr)])
        xc = a + np.cumsum(w) - 0.5 * w
        is_left = jnp.asarray(np.arange(n) < n_l)
        widths = jnp.asarray(w, dt_)
    rho = jnp.where(is_left, rl, rr).astype(dt_)
    state = Particles(jnp.asarray(xc, dt_), 1.0 / rho, jnp.where(is_left, ul, ur).astype(dt_),
                      jnp.where(is_left, pl, pr).astype(dt_), rho * widths)
    return state, bnd


def two_material_riemann(left, right, eos_left: EOS, eos_right: EOS, *, n=400, x0=0.5,
                         domain=(0.0, 1.0), boundary=("wall", "wall"), layout="uniform",
                         precision="float64", name="two-material") -> Problem:
    """A shock tube of two materials: ``left`` = (rho, u, P) of ``eos_left`` for x < x0,
    ``right`` of ``eos_right`` for x > x0.

    Each state is checked against its own EOS (its own pressure floor). The problem's EOS
    has per-particle parameters (:func:`lpjax.materials.per_particle`: the same EOS class
    on both sides, or a polytropic gas against a stiffened gas); the LP scheme then uses
    each particle's own impedance and shock coefficient at every interface
    (:func:`lpjax.scheme1d.interface_eos`). Other arguments as :func:`riemann_problem`.
    """
    a, b = _check_tube(n, x0, domain, layout)
    check_state("left state", *left, eos_left)
    check_state("right state", *right, eos_right)
    state, bnd = _tube(left, right, n, x0, a, b, boundary, layout, precision)
    is_left = np.asarray(state.x) < x0  # particle centres; the jump is a particle edge
    eos = per_particle(is_left, eos_left, eos_right)
    return Problem(state, eos, bnd, name, {"left": left, "right": right, "x0": x0,
                                           "layout": layout, "n_left": int(is_left.sum())})


def vacuum_column(rho=1.0, u=0.0, P=1.0, *, gamma=1.4, n=200, length=0.5, x_wall=0.0,
                  precision="float64", name="vacuum-expansion") -> Problem:
    """Uniform gas in [x_wall, x_wall + length] with a wall on the left and vacuum on the right."""
    _check_n(n)
    eos = _eos(gamma, None)
    check_state("gas column", rho, u, P, eos)
    dt_ = _precision.dtype(precision)
    dx = length / n
    xc = x_wall + (np.arange(n) + 0.5) * dx
    one = jnp.ones(n, dt_)
    state = Particles(jnp.asarray(xc, dt_), one / rho, one * u, one * P, one * rho * dx)
    bnd = Boundary("wall", "vacuum", x_wall, x_wall + length).validate()
    return Problem(state, eos, bnd, name,
                   {"left": (rho, u, P), "right": (0.0, 0.0, 0.0), "x0": x_wall + length,
                    "gamma": gamma})


def acoustic_wave(n=200, *, amplitude=1e-6, gamma=1.4, rho0=1.0, c0=1.0, wavenumber=1,
                  length=1.0, precision="float64", name="smooth-wave") -> Problem:
    """A right-moving linear acoustic wave in a periodic box.

    u = A c0 sin(k x), rho = rho0 (1 + A sin(k x)), P = P0 + rho0 c0^2 A sin(k x), with
    P0 = rho0 c0^2 / gamma; to first order in A it translates at c0 unchanged.
    """
    _check_n(n)
    eos = _eos(gamma, None)
    dt_ = _precision.dtype(precision)
    dx = length / n
    xc = (np.arange(n) + 0.5) * dx
    k = 2 * np.pi * wavenumber / length
    # cell averages of sin over each cell (exact), so the masses are exact
    s = (np.cos(k * (xc - dx / 2)) - np.cos(k * (xc + dx / 2))) / (k * dx)
    rho = rho0 * (1 + amplitude * s)
    P0 = rho0 * c0**2 / gamma
    P = P0 + rho0 * c0**2 * amplitude * s
    u = amplitude * c0 * s
    state = Particles(jnp.asarray(xc, dt_), jnp.asarray(1.0 / rho, dt_), jnp.asarray(u, dt_),
                      jnp.asarray(P, dt_), jnp.asarray(rho * dx, dt_))
    bnd = Boundary("periodic", "periodic", 0.0, length).validate()
    return Problem(state, eos, bnd, name,
                   {"amplitude": amplitude, "k": k, "c0": c0, "rho0": rho0, "P0": P0,
                    "gamma": gamma})


def _simple_wave_fields(xi, amplitude, k, gamma, rho0, c0):
    """A right-moving isentropic simple wave: J- = u - 2c/(gamma-1) uniform.

    u0 = A c0 sin(k xi), c = c0 + (gamma - 1) u / 2, rho = rho0 (c / c0)^(2/(gamma-1)),
    P = rho c^2 / gamma (Courant & Friedrichs; Toro sec. 3.1.3).
    """
    u = amplitude * c0 * np.sin(k * xi)
    c = c0 + 0.5 * (gamma - 1.0) * u
    rho = rho0 * (c / c0) ** (2.0 / (gamma - 1.0))
    return u, c, rho, rho * c**2 / gamma


def simple_wave(n=200, *, amplitude=1e-3, gamma=1.4, rho0=1.0, c0=1.0, wavenumber=1,
                length=1.0, precision="float64", name="smooth-wave") -> Problem:
    """A smooth, finite-amplitude simple wave in a periodic box (exact until it breaks).

    Use :func:`simple_wave_exact` for the solution at time t; it breaks into a shock at
    t_b = 1 / (A c0 k (gamma + 1) / 2).
    """
    _check_n(n)
    if not (0 < amplitude < 0.5):
        raise ValueError(f"amplitude must lie in (0, 0.5); got {amplitude}")
    eos = _eos(gamma, None)
    dt_ = _precision.dtype(precision)
    dx = length / n
    xc = (np.arange(n) + 0.5) * dx
    k = 2 * np.pi * wavenumber / length
    u, c, rho, P = _simple_wave_fields(xc, amplitude, k, gamma, rho0, c0)
    state = Particles(jnp.asarray(xc, dt_), jnp.asarray(1.0 / rho, dt_), jnp.asarray(u, dt_),
                      jnp.asarray(P, dt_), jnp.asarray(rho * dx, dt_))
    bnd = Boundary("periodic", "periodic", 0.0, length).validate()
    meta = {"amplitude": amplitude, "k": k, "c0": c0, "rho0": rho0, "gamma": gamma,
            "length": length, "t_break": 1.0 / (amplitude * c0 * k * 0.5 * (gamma + 1.0))}
    return Problem(state, eos, bnd, name, meta)


def simple_wave_exact(problem: Problem, x, t):
    """(rho, u, P) of :func:`simple_wave` at positions x and time t < t_break.

    Solves xi + (u0(xi) + c0(xi)) t = x for the foot xi of the C+ characteristic by
    Newton's method (the map is monotone before the wave breaks).
    """
    m = problem.meta
    if t >= m["t_break"]:
        raise ValueError(f"t={t} is past the breaking time {m['t_break']:.4g}")
    A, k, g, r0, c0 = m["amplitude"], m["k"], m["gamma"], m["rho0"], m["c0"]
    x = np.asarray(x, float)
    xi = x - c0 * t
    for _ in range(50):
        u, c, _, _ = _simple_wave_fields(xi, A, k, g, r0, c0)
        du = A * c0 * k * np.cos(k * xi)
        f = xi + (u + c) * t - x
        xi = xi - f / (1.0 + 0.5 * (g + 1.0) * du * t)
        if np.max(np.abs(f)) < 1e-15 * max(1.0, np.max(np.abs(x))):
            break
    u, _, rho, P = _simple_wave_fields(xi, A, k, g, r0, c0)
    return rho, u, P
