"""Initial states of the 2D/3D verification problems (docs/verification.md, issue "2D and 3D
LP solver"): lattices, the Yee and Gresho vortices, Sod along an axis and along the
lattice diagonal, Sedov and Noh, gas disks and balls expanding into vacuum.

All lattices are square/cubic with spacing h, so every particle's volume is h^d and the
mass is rho h^d. Builders validate what they are given and say what is wrong.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from . import exact_nd
from . import precision as _precision
from .eos import PolytropicGas, StiffenedGas
from .problems import check_state
from .solver_nd import ProblemND, Pulse
from .state import Particles
from .walls import Walls

MIN_PER_AXIS = 8


def _n(n, name="n"):
    if not isinstance(n, (int, np.integer)) or n < MIN_PER_AXIS:
        raise ValueError(f"{name} must be an integer >= {MIN_PER_AXIS} particles per axis; got {n!r}")
    return int(n)


def lattice(n_per_axis, lower, upper, *, centred: bool = True):
    """Cell-centred points of a box split into n_per_axis[a] cells per axis: (N, d), h (d,)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    h = (upper - lower) / np.asarray(n_per_axis)
    axes = [lower[a] + (np.arange(n_per_axis[a]) + (0.5 if centred else 0.0)) * h[a] for a in range(len(h))]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1), h


def make_state(x, rho, u, P, cell_volume, precision="float64", eos=None, name="problem"):
    check_state(name, rho, u, P, eos)
    dt = _precision.dtype(precision)
    rho = np.asarray(rho, float)
    return Particles(jnp.asarray(x, dt), jnp.asarray(1.0 / rho, dt), jnp.asarray(u, dt),
                     jnp.asarray(P, dt), jnp.asarray(rho * cell_volume, dt))


def acoustic_wave_2d(n=32, *, amplitude=1e-6, gamma=1.4, angle=0.0, precision="float64"):
    """A right-moving linear acoustic wave in the periodic unit square, rho0 = P0 = 1,
    travelling along (cos angle, sin angle) with one wavelength across the box (angle 0 or
    45 degrees, where the box is periodic for the wave)."""
    n = _n(n)
    x, h = lattice((n, n), (0, 0), (1, 1))
    e = np.array([np.cos(angle), np.sin(angle)])
    k = 2 * np.pi * (1.0 if angle == 0.0 else np.sqrt(2.0))
    c0 = np.sqrt(gamma)
    s = np.sin(k * x @ e)
    u = (amplitude * c0 * s)[:, None] * e[None, :]
    eos = PolytropicGas(gamma)
    st = make_state(x, 1 + amplitude * s, u, 1 + gamma * amplitude * s, h.prod(), precision, eos)
    return ProblemND(st, eos, (1.0, 1.0), "acoustic-2d", surfaces=False,
                     meta={"k": k, "c0": c0, "amplitude": amplitude, "direction": e.tolist()})


def yee_vortex(n=32, *, gamma=1.4, beta=5.0, half_width=5.0, precision="float64"):
    """The isentropic (Yee) vortex, stationary, centred in the periodic box [0, 2L)^2, L = 5."""
    n = _n(n)
    L = half_width
    x, h = lattice((n, n), (0, 0), (2 * L, 2 * L))
    rho, ux, uy, P = exact_nd.yee_state(x[:, 0] - L, x[:, 1] - L, gamma=gamma, beta=beta)
    eos = PolytropicGas(gamma)
    st = make_state(x, rho, np.stack([ux, uy], 1), P, h.prod(), precision, eos)
    box = (2 * L, 2 * L)
    return ProblemND(st, eos, box, "yee", surfaces=False,
                     meta={"gamma": gamma, "beta": beta, "centre": (L, L), "shift": L})


def gresho_vortex(n=32, *, gamma=5.0 / 3.0, P0=5.0, precision="float64"):
    """The Gresho-Chan vortex in the periodic unit square, centre (0.5, 0.5), rho = 1,
    background pressure P0 (5, Liska & Wendroff's; exact_nd.gresho_state), gamma 5/3 as
    PyClaw's comparison run. v_phi does not depend on P0; the Mach number does."""
    n = _n(n)
    x, h = lattice((n, n), (0, 0), (1, 1))
    dx, dy = x[:, 0] - 0.5, x[:, 1] - 0.5
    r = np.hypot(dx, dy)
    vphi, P = exact_nd.gresho_state(r, gamma=gamma, P0=P0)
    rs = np.where(r > 0, r, 1.0)
    u = np.stack([-vphi * dy / rs, vphi * dx / rs], 1)
    eos = PolytropicGas(gamma)
    st = make_state(x, np.ones(len(x)), u, P, h.prod(), precision, eos)
    return ProblemND(st, eos, (1.0, 1.0), "gresho", surfaces=False, meta={"gamma": gamma})


def sod_2d(n=100, *, rows=32, diagonal=False, gamma=1.4, precision="float64"):
    """Sod's shock tube along x in a periodic strip [0, 2) x [0, rows h): the right state on
    [0.5, 1.5) and the left state elsewhere, so [0, 1] holds one Sod problem (diaphragm at
    0.5, exact until the mirrored shock from x = 1.5 arrives at x = 1, after t = 0.28). n particles per unit
    length along x. ``diagonal``: the lattice is turned by 45 degrees, so the flow runs
    along the lattice diagonal (a centred square lattice, spacing h sqrt 2 along the axes)."""
    n = _n(n)
    h = 1.0 / n
    if diagonal:
        a = h * np.sqrt(2.0)
        nx, ny = int(round(2.0 / a)), rows
        base, _ = lattice((nx, ny), (0, 0), (nx * a, ny * a))
        x = np.concatenate([base, base + a / 2])
        Lx, Ly = nx * a, ny * a
        cell = a * a / 2
    else:
        x, hh = lattice((2 * n, rows), (0, 0), (2.0, rows * h))
        Lx, Ly = 2.0, rows * h
        cell = h * h
    left = ~((x[:, 0] >= 0.5 * Lx / 2.0) & (x[:, 0] < 1.5 * Lx / 2.0))
    rho = np.where(left, 1.0, 0.125)
    P = np.where(left, 1.0, 0.1)
    eos = PolytropicGas(gamma)
    st = make_state(x, rho, np.zeros_like(x), P, cell, precision, eos)
    return ProblemND(st, eos, (Lx, Ly), "sod-2d-diagonal" if diagonal else "sod-2d", surfaces=False,
                     meta={"gamma": gamma, "x0": 0.5 * Lx / 2.0, "scale": Lx / 2.0})


def sedov(n=41, *, dim=2, gamma=1.4, energy=1.0, P0=1e-6, half_width=1.2, precision="float64"):
    """Sedov-Taylor blast: energy E deposited in the particles within 2 spacings of the
    origin (weights of a smooth kernel), rho0 = 1, cold gas P0, in a periodic box [-L, L]^d
    large enough that the shock never reaches it (R(t) from exact_nd.sedov_shock_radius)."""
    n = _n(n)
    if n % 2 == 0:
        raise ValueError(f"sedov needs an odd number of particles per axis (a particle at the origin); got {n}")
    L = half_width
    x, h = lattice((n,) * dim, (0,) * dim, (2 * L,) * dim)
    r = np.linalg.norm(x - L, axis=1)
    hh = h[0]
    wgt = np.clip(1 - r / (2.0 * hh), 0, None) ** 2
    vol = hh ** dim
    e_spec = energy * wgt / wgt.sum() / vol  # energy per volume, rho = 1
    P = P0 + (gamma - 1) * e_spec
    eos = PolytropicGas(gamma)
    st = make_state(x, np.ones(len(x)), np.zeros_like(x), P, vol, precision, eos)
    box = (2 * L,) * dim
    return ProblemND(st, eos, box, f"sedov-{dim}d", surfaces=False,
                     meta={"gamma": gamma, "energy": energy, "centre": (L,) * dim, "dim": dim})


def noh(n=50, *, dim=2, gamma=5.0 / 3.0, P0=1e-6, radius=1.0, precision="float64"):
    """Noh's implosion: a gas disk (ball) of radius 1 moving inwards at unit speed, rho = 1,
    cold; a free surface outside (the outer gas is pressureless, so the vacuum does not
    reach the shock in time). n particles per unit length."""
    n = _n(n)
    m = 2 * int(np.ceil(radius * n))
    x, h = lattice((m,) * dim, (-radius,) * dim, (radius,) * dim)
    r = np.linalg.norm(x, axis=1)
    x, r = x[r <= radius], r[r <= radius]
    u = -x / r[:, None]
    eos = PolytropicGas(gamma)
    st = make_state(x, np.ones(len(x)), u, np.full(len(x), P0), h.prod(), precision, eos)
    return ProblemND(st, eos, None, f"noh-{dim}d", surfaces=True, meta={"gamma": gamma, "dim": dim})


def vacuum_ball(n=24, *, dim=2, gamma=1.4, radius=0.5, precision="float64"):
    """A gas disk (2D) or ball (3D) at rest, rho = P = 1, expanding into vacuum: its front
    approaches the escape speed 2 c0 / (gamma - 1) (exact_nd.vacuum_front_speed)."""
    n = _n(n)
    x, h = lattice((n,) * dim, (-radius,) * dim, (radius,) * dim)
    x = x[np.linalg.norm(x, axis=1) <= radius]
    eos = PolytropicGas(gamma)
    st = make_state(x, np.ones(len(x)), np.zeros_like(x), np.ones(len(x)), h.prod(), precision, eos)
    return ProblemND(st, eos, None, "vacuum-disk" if dim == 2 else "vacuum-ball", surfaces=True,
                     meta={"gamma": gamma, "c0": float(np.sqrt(gamma)), "radius": radius, "dim": dim})


def gas_in_box(n=20, *, gamma=1.4, p_inf=0.0, precision="float64"):
    """Gas (stiffened, rho = P = 1) at rest in the unit square closed by four solid walls
    (lpjax.walls): it must stay at rest. The residual motion measures the wall faces."""
    n = _n(n)
    x, h = lattice((n, n), (0.0, 0.0), (1.0, 1.0))
    eos = StiffenedGas(gamma, p_inf)
    st = make_state(x, np.ones(len(x)), np.zeros_like(x), np.ones(len(x)), h.prod(), precision, eos)
    return ProblemND(st, eos, None, "gas-in-box", surfaces=False, walls=Walls.box((0.0, 0.0), (1.0, 1.0)),
                     meta={"gamma": gamma, "p_inf": p_inf})


def line_sod(n=100, *, gamma=1.4, precision="float64"):
    """Sod's shock tube on a single row of n particles between walls at x = 0 and x = 1,
    the diaphragm at 0.5, no free surfaces: every fit matrix is rank one (all pairs on the
    line), the degenerate neighbourhood of tests/test_sweep.py's fallback test."""
    n = _n(n)
    h = 1.0 / n
    x, _ = lattice((n, 1), (0, 0), (1, h))
    left = x[:, 0] < 0.5
    eos = PolytropicGas(gamma)
    st = make_state(x, np.where(left, 1.0, 0.125), np.zeros_like(x), np.where(left, 1.0, 0.1),
                    h * h, precision, eos)
    return ProblemND(st, eos, None, "line-sod", surfaces=False,
                     walls=Walls.box((0.0, 0.0), (1.0, h), sides=["x-", "x+"]), meta={"gamma": gamma})


def wall_reflection(n=40, *, rows=10, u0=1.0, rho0=1.0, P0=3.0, gamma=1.4, precision="float64"):
    """Gas moving at -u0 in a closed channel [0, 1] x [0, rows / n]: a shock reflects off
    the wall x = 0 (the Riemann problem of the state against its mirror image, exact in
    lpjax.riemann_exact), a rarefaction leaves the wall x = 1. n particles per unit length."""
    n = _n(n)
    Ly = rows / n
    x, h = lattice((n, rows), (0.0, 0.0), (1.0, Ly))
    eos = PolytropicGas(gamma)
    u = np.zeros_like(x)
    u[:, 0] = -u0
    st = make_state(x, np.full(len(x), rho0), u, np.full(len(x), P0), h.prod(), precision, eos)
    return ProblemND(st, eos, None, "wall-reflection", surfaces=False, walls=Walls.box((0.0, 0.0), (1.0, Ly)),
                     meta={"gamma": gamma, "u0": u0, "rho0": rho0, "P0": P0})


def stream_collision(n=40, *, rows=10, u0=1.0, rho0=1.0, P0=3.0, gamma=1.4, precision="float64"):
    """Two streams at +-u0 meeting in the periodic strip [0, 2) x [0, rows / n]: gas on
    x < 1 moves right, on x > 1 left, so two planar shocks leave x = 1. Each is the
    reflection of wall_reflection: star state of the exact Riemann problem, rho* 1.576 and
    P* 5.73 for the defaults (docs/verification.md, "2D shocks: the volume equation"). At
    x = 0 (= 2) the streams part: a double rarefaction, whose centre is at rest at rho
    0.598 and P 1.46 for the defaults (docs/method_nd.md, "Which particles at a jump
    leave the closure"). n particles per unit length."""
    n = _n(n)
    Ly = rows / n
    x, h = lattice((2 * n, rows), (0.0, 0.0), (2.0, Ly))
    eos = PolytropicGas(gamma)
    u = np.zeros_like(x)
    u[:, 0] = np.where(x[:, 0] < 1.0, u0, -u0)
    st = make_state(x, np.full(len(x), rho0), u, np.full(len(x), P0), h.prod(), precision, eos)
    return ProblemND(st, eos, (2.0, Ly), "stream-collision", surfaces=False,
                     meta={"gamma": gamma, "u0": u0, "rho0": rho0, "P0": P0})


TROUGH_LENGTH = 0.04  # m: the powder trough's length along the beam (the seminar's 4 cm)


def powder_trough(n=10, *, width=0.02, depth=0.01, sigma=0.002, protons_per_pulse=3e11,
                  energy_per_proton=1e-12, gruneisen=1.7, g=9.81, amplitude=0.0, wavelength=None,
                  seed=None, eos=None, transverse=None, longitudinal=None, section_z=None, pulse_length=0.0,
                  air_gap=0.0, air=(1.2, 1.0e5, 1.4), precision="float64"):
    """Tungsten powder in a trough hit by a proton pulse: the 2D cross-section (SI units).

    The trough is ``width`` wide (walls at x = +-width/2 and a floor at y = 0, open top);
    the powder (lpjax.materials.TungstenPowder) fills it to ``depth`` at rest under
    gravity g, with the hydrostatic pressure rho g (depth - y). The beam runs along z,
    through the middle of the bed: a Gaussian transverse profile of ``sigma``
    (lpjax.beam.GaussianProfile at (0, depth / 2)), uniform along the 4 cm trough; the
    pulse is instantaneous and raises P by Gamma_G q (lpjax.beam.PressureSource), q the
    deposited energy density. ``amplitude`` > 0 perturbs the initial surface: a cosine of
    ``wavelength`` or, with ``seed``, random heights. n particles across the depth.

    ``transverse`` replaces the Gaussian: a profile in the scene's coordinates (x from the
    trough's middle, y from its floor, m), such as a FLUKA table
    (lpjax.beam.TableProfile.from_csv). With ``energy_per_proton=None`` the energy comes
    from the table's absolute values (lpjax.beam.BeamDeposition.from_table); a number
    makes the table a shape only. ``longitudinal`` replaces the uniform profile over the
    trough's 4 cm (lpjax.beam.TableLongitudinal.from_csv); the section lies at
    ``section_z`` along the beam (m from the profile's origin; None: the middle of the
    uniform length, or the table's peak), where the deposit is N_p E_p T(x, y) L(section_z).
    ``pulse_length`` > 0 delivers the rise over that many seconds (solver_nd.Pulse)
    instead of at t = 0.

    ``air_gap`` > 0 closes the container with a lid that height above the surface and
    fills the gap with air, ``air`` = (rho, P, gamma) (an ideal gas at the particles'
    spacing, so each air particle has rho_air / rho of a bed particle's mass): two
    materials, a material-index EOS (lpjax.materials.mixture; the bed's cavitation model
    kept), the bed's surface an interface instead of a free surface. The bed's pressure is
    the air's plus its own weight's; only the bed is heated (the air's deposit is smaller by
    the density ratio); ``meta["bed"]`` marks the bed's particles, ``meta["lid"]`` is the
    lid's height (None: an open top).

    The trough size, sigma, intensity and energy per proton are assumptions (the
    seminar gives no cross-section; docs/method_nd.md), the defaults chosen to give splash
    velocities of the experiment's order (0.1 to 0.5 m/s).
    """
    from .beam import GaussianProfile, UniformLongitudinal, section_pressure_rise
    from .materials import TungstenPowder

    n = _n(n)
    eos = TungstenPowder() if eos is None else eos
    if not air_gap >= 0:
        raise ValueError(f"air_gap must be >= 0 (m; 0: an open top); got {air_gap!r}")
    h = depth / n
    nx = int(round(width / h))
    x, _ = lattice((nx, n), (-0.5 * width, 0.0), (0.5 * width, depth))
    if amplitude > 0:  # a perturbed surface: particles below the height top(x) only
        if seed is not None:
            rng = np.random.default_rng(seed)
            k = np.arange(1, 6)
            phase = rng.uniform(0, 2 * np.pi, len(k))
            wgt = rng.normal(size=len(k)) / k
            wgt = wgt / np.abs(wgt).sum()
            top_of = lambda xc: depth + amplitude * np.cos(2 * np.pi * np.outer(xc, k) / width + phase) @ wgt  # noqa: E731
        else:
            lam = width if wavelength is None else wavelength
            top_of = lambda xc: depth + amplitude * np.cos(2 * np.pi * xc / lam)  # noqa: E731
        rows = n + int(np.ceil(amplitude / h)) + 1
        x, _ = lattice((nx, rows), (-0.5 * width, 0.0), (0.5 * width, rows * h))
        x = x[x[:, 1] < top_of(x[:, 0])]
        top = top_of(x[:, 0])
    else:
        top_of = lambda xc: np.full(len(xc), depth)  # noqa: E731
        top = top_of(x[:, 0])
    rho0 = float(eos.rho0)
    p_top = 0.0
    bed = np.ones(len(x), bool)
    lid = depth + amplitude + air_gap if air_gap > 0 else None  # the closing wall's height
    if air_gap > 0:  # the gap above the surface, up to the lid, filled with air at the same spacing
        rho_air, p_top, gamma_air = (float(a) for a in air)
        if not (rho_air > 0 and p_top > 0 and gamma_air > 1):
            raise ValueError(f"air = (rho, P, gamma) must have rho > 0, P > 0 and gamma > 1; got {air!r}")
        rows = int(np.ceil(lid / h - 1e-9))
        xa, _ = lattice((nx, rows), (-0.5 * width, 0.0), (0.5 * width, rows * h))
        xa = xa[(xa[:, 1] >= top_of(xa[:, 0])) & (xa[:, 1] < lid)]
        x = np.concatenate([x, xa])
        bed = np.concatenate([bed, np.zeros(len(xa), bool)])
        top = np.concatenate([top, np.full(len(xa), np.nan)])  # a surface height of the bed only
    P = np.where(bed, p_top + rho0 * g * (np.where(bed, top, 0.0) - x[:, 1]), p_top)
    profile = GaussianProfile(sigma, sigma, 0.0, 0.5 * depth) if transverse is None else transverse
    along = UniformLongitudinal(TROUGH_LENGTH) if longitudinal is None else longitudinal
    deposition, dP = section_pressure_rise(profile, along, protons_per_pulse, energy_per_proton, gruneisen, x[bed],
                                           "the bed", section_z)
    dP = _scatter(bed, dP)
    rho = np.where(bed, rho0, float(air[0]))
    if air_gap > 0:
        from .materials import mixture
        eos = mixture(np.where(bed, 0, 1), eos, PolytropicGas(float(air[2])))
    st = make_state(x, rho, np.zeros_like(x), P + (0.0 if pulse_length else dP), h * h, precision, eos)
    sides = ["x-", "x+", "y-"] + (["y+"] if lid is not None else [])
    walls = Walls.box((-0.5 * width, 0.0), (0.5 * width, depth if lid is None else lid), sides=sides)
    return ProblemND(st, eos, None, "powder-trough", surfaces=True, walls=walls, gravity=(0.0, -g),
                     pulse=Pulse(dP, float(pulse_length)) if pulse_length else None,
                     meta={"depth": depth, "width": width, "peak_dP": float(dP.max()), "g": g,
                           "energy_per_proton": float(deposition.energy_per_proton),
                           "section_z": along.peak if section_z is None else float(section_z),
                           "surface_height": top, "bed": bed, "air_gap": float(air_gap), "lid": lid})


def _scatter(mask, values):
    """An array of zeros with ``values`` where ``mask``."""
    out = np.zeros(mask.shape, np.asarray(values).dtype)
    out[mask] = values
    return out


def two_material_strip(n=50, *, rows=6, left=(1000.0, 0.0, 1e9), right=(50.0, 0.0, 1e5),
                       water=(4.4, 6e8), gamma_air=1.4, x0=0.7, liquid=None, precision="float64"):
    """The water-air shock tube of ``lpjax verify two-material`` (lpjax.verify.WATER_AIR)
    as a 2D strip [0, 1] x [0, rows / n], walls at x = 0 and 1, periodic along y (the box
    along x is 1.5 long, the gap never crossed): stiffened gas left of x0, ideal gas right,
    one EOS with per-particle parameters (lpjax.materials.per_particle).

    ``liquid``: another EOS for the left side, such as lpjax.materials.Mercury with its
    cavitation model; the two materials are then a material-index
    :func:`lpjax.materials.mixture` (mercury against air: :func:`mercury_air_strip`)."""
    from .materials import mixture, per_particle

    n = _n(n)
    Ly = rows / n
    x, h = lattice((n, rows), (0.0, 0.0), (1.0, Ly))
    water_side = x[:, 0] < x0
    if liquid is None:
        eos = per_particle(jnp.asarray(water_side), StiffenedGas(*water), PolytropicGas(gamma_air))
    else:
        eos = mixture(np.where(water_side, 0, 1), liquid, PolytropicGas(gamma_air))
    rho = np.where(water_side, left[0], right[0])
    P = np.where(water_side, left[2], right[2])
    st = make_state(x, rho, np.zeros_like(x), P, h.prod(), precision)
    return ProblemND(st, eos, (1.5, Ly), "two-material-2d", surfaces=False,
                     walls=Walls.box((0.0, 0.0), (1.0, Ly), sides=["x-", "x+"]),
                     meta={"x0": x0, "n_left": int(water_side.sum())})


MERCURY_AIR = ((13534.0, 0.0, 1e9), (1.2, 0.0, 1e5))  # lpjax.stability's 1D tube: density ratio 1.1e4


def mercury_air_strip(n=200, *, rows=6, x0=0.5, precision="float64"):
    """Mercury (lpjax.materials.Mercury, its cavitation model included) at 1e9 Pa against
    air at 1e5 Pa, density ratio 1.1e4: lpjax.stability's 1D mercury-air tube as a 2D
    strip (:func:`two_material_strip`), the exact solution that of the stiffened gas
    Mercury().liquid against the ideal gas."""
    from .materials import Mercury
    return two_material_strip(n, rows=rows, left=MERCURY_AIR[0], right=MERCURY_AIR[1], x0=x0,
                              liquid=Mercury(), precision=precision)


def mercury_jet(n=16, *, radius=0.005, sigma_x=0.0015, sigma_y=0.0008, x0=0.0, y0=0.0,
                protons_per_pulse=1e13, energy_per_proton=1e-10, length=0.3, gruneisen=2.7,
                eos=None, transverse=None, longitudinal=None, section_z=None, pulse_length=0.0,
                precision="float64"):
    """A mercury jet hit by a proton pulse: its 2D cross-section (SI units).

    The jet (diameter 2 ``radius``, 1 cm as MERIT's) is a disk of mercury
    (lpjax.materials.Mercury: tension down to the cavitation pressure, released below it)
    at rest in its own frame, in vacuum: every boundary is a free surface, no walls, no
    gravity (the jet's 20 m/s along its axis is perpendicular to the section and a
    free-falling frame removes g). The beam runs along the jet axis, as in MERIT where it
    crosses the jet at 33 mrad over ~30 cm: an elliptical Gaussian of (sigma_x, sigma_y)
    centred at (x0, y0), uniform over ``length``, the pulse instantaneous (the 2 us
    MERIT pulse is short against the ~10 us the jet takes to disrupt), dP = Gamma_G q.
    Unequal sigmas make the disruption velocities along the two axes differ (the
    seminar's ~110 and ~40 m/s for the muon collider's elliptical beam).

    ``transverse`` replaces the Gaussian (a table in the section's coordinates, m; see
    :func:`powder_trough` for ``energy_per_proton=None``, ``longitudinal``, ``section_z``
    and ``pulse_length``; the uniform profile is over ``length``).

    ``n`` particles across the diameter. Defaults: assumptions, docs/applications.md
    (Gamma_G = beta c^2 / c_p = 1.81e-4 * 1450^2 / 139.5 = 2.7 from mercury's
    thermodynamic data; the energy per proton chosen to give peak depositions of tens of
    J/g at 1e13 protons, MERIT's order).
    """
    from .beam import GaussianProfile, UniformLongitudinal, section_pressure_rise
    from .materials import Mercury

    n = _n(n)
    if not radius > 0:
        raise ValueError(f"jet radius must be > 0; got {radius}")
    eos = Mercury() if eos is None else eos
    x, h = lattice((n, n), (-radius, -radius), (radius, radius))
    x = x[np.linalg.norm(x, axis=1) <= radius]
    profile = GaussianProfile(sigma_x, sigma_y, x0, y0) if transverse is None else transverse
    along = UniformLongitudinal(length) if longitudinal is None else longitudinal
    deposition, dP = section_pressure_rise(profile, along, protons_per_pulse, energy_per_proton, gruneisen, x,
                                           "the jet", section_z)
    rho0 = float(eos.rho0)
    st = make_state(x, np.full(len(x), rho0), np.zeros_like(x), 0.0 * dP if pulse_length else dP, h.prod(),
                    precision, eos)
    return ProblemND(st, eos, None, "mercury-jet", surfaces=True,
                     pulse=Pulse(dP, float(pulse_length)) if pulse_length else None,
                     meta={"radius": radius, "peak_dP": float(dP.max()),
                           "energy_per_proton": float(deposition.energy_per_proton),
                           "section_z": along.peak if section_z is None else float(section_z),
                           "peak_deposition_J_per_g": float(dP.max() / gruneisen / rho0 / 1e3)})
