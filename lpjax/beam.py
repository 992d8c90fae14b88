"""Proton-beam energy deposition and the pressure rise it causes.

The deposited energy per volume of one pulse (J/m^3) is

    q(x, y, z) = N_p E_p T(x, y) L(z),

with N_p the protons per pulse (the beam intensity), E_p the energy one proton deposits
in the target (J), T the transverse profile (1/m^2, integral 1) and L the longitudinal
profile (1/m, integral 1); x, y are transverse and z runs along the beam. T is a Gaussian
(:class:`GaussianProfile`) or a table a user brings, for example exported from FLUKA
(:class:`TableProfile`, bilinear interpolation); L is uniform over a length
(:class:`UniformLongitudinal`) or a table (:class:`TableLongitudinal`, linear).

Units: FLUKA's USRBIN scores energy density in GeV/cm^3 per primary proton;
1 GeV/cm^3 = 1.602176634e-10 J / 1e-6 m^3 = 1.602176634e-4 J/m^3 (``ENERGY_UNITS``).
A table in absolute units gives the energy a proton deposits per unit beam length,
``TableProfile.energy_per_length`` (J/m per proton), hence E_p for a given longitudinal
profile (:meth:`BeamDeposition.from_table`).

Pressure (lp-method.md, "Materials used in the applications": "converted to a pressure
rise through thermal expansion (a Grueneisen-type relation); the conversion is the least
certain step"). A pulse much shorter than the acoustic time of the heated region heats
each particle at fixed V, so (Mie-Grueneisen) dP = (dP/de)_V de = (Gamma_G / V) de =
Gamma_G q, with q = rho de and Gamma_G = V (dP/de)_V the Grueneisen parameter; from
thermal data Gamma_G = beta c^2 / c_p (:func:`gruneisen_parameter`). A pulse of length tau
is spread uniformly: dP/dt = Gamma_G q / tau for 0 <= t < tau (:class:`PressureSource`).
Note that a stiffened gas of exponent gamma has V (dP/de)_V = gamma - 1: a different
Gamma_G adds, through that EOS, an internal energy dP V / (gamma - 1) per unit mass that is
not the deposited q V.

N_p, E_p, Gamma_G, the profile widths and the tables are JAX array leaves: ``jax.grad``
with respect to them works (and is tested against finite differences).
"""
from __future__ import annotations

import math
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .eos import check_parameter as _check

GEV = 1.602176634e-10  # J
ENERGY_UNITS = {"J/m^3": 1.0, "GeV/cm^3": GEV / 1e-6}  # -> J/m^3
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}  # -> m
VALUE_COLUMN = "energy_density"


def _unit(table, name, kind):
    if name not in table:
        raise ValueError(f"unknown {kind} unit {name!r}; valid: {', '.join(table)}")
    return table[name]


def gruneisen_parameter(beta, c, cp):
    """Gamma_G = beta c^2 / c_p (thermodynamic identity Gamma = beta K_s / (rho c_p), K_s = rho c^2).

    beta: volumetric thermal expansion coefficient (1/K); c: sound speed (m/s); cp:
    specific heat at constant pressure (J/(kg K)). Mercury at 20 C (beta = 1.81e-4 1/K,
    c = 1451 m/s, c_p = 139.5 J/(kg K)) gives about 2.7.
    """
    return beta * c**2 / cp


# ----------------------------------------------------------------------------- CSV tables
def read_csv_table(path, columns) -> dict:
    """Columns of a CSV file as float arrays, checked.

    The first line that is not blank and not a ``#`` comment is the header; its names
    (case-insensitive, spaces stripped) must be exactly ``columns`` in any order. Every row
    must have one number per column, finite.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    lines = [(k + 1, ln.strip()) for k, ln in enumerate(path.read_text().splitlines())]
    lines = [(k, ln) for k, ln in lines if ln and not ln.startswith("#")]
    if not lines:
        raise ValueError(f"{path}: empty table (no header line)")
    header = [h.strip().lower() for h in lines[0][1].split(",")]
    unknown = [h for h in header if h not in columns]
    if unknown:
        raise ValueError(f"{path}: unknown column(s) {', '.join(map(repr, unknown))}; "
                         f"expected exactly {', '.join(columns)}")
    missing = [c for c in columns if c not in header]
    if missing or len(header) != len(columns):
        raise ValueError(f"{path}: missing or repeated column(s) {', '.join(missing) or header}; "
                         f"expected exactly {', '.join(columns)}")
    rows = []
    for k, ln in lines[1:]:
        fields = ln.split(",")
        if len(fields) != len(header):
            raise ValueError(f"{path}, line {k}: {len(fields)} fields, the header has {len(header)}")
        try:
            vals = [float(f) for f in fields]
        except ValueError:
            raise ValueError(f"{path}, line {k}: not a number in {ln!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f"{path}, line {k}: non-finite value in {ln!r}")
        rows.append(vals)
    if not rows:
        raise ValueError(f"{path}: no data rows")
    data = np.asarray(rows)
    return {c: data[:, header.index(c)] for c in columns}


def _check_values(where, values):
    if np.any(values < 0):
        raise ValueError(f"{where}: energy density must be >= 0 everywhere; got a minimum of "
                         f"{values.min():g}")
    if not np.any(values > 0):
        raise ValueError(f"{where}: energy density is zero everywhere (nothing is deposited)")


def _bilinear(xg, yg, F, x, y):
    """Bilinear interpolation of F[i, j] = f(xg[i], yg[j]); zero outside the grid."""
    x, y = jnp.asarray(x), jnp.asarray(y)
    i = jnp.clip(jnp.searchsorted(xg, x, side="right") - 1, 0, xg.shape[0] - 2)
    j = jnp.clip(jnp.searchsorted(yg, y, side="right") - 1, 0, yg.shape[0] - 2)
    tx = (x - xg[i]) / (xg[i + 1] - xg[i])
    ty = (y - yg[j]) / (yg[j + 1] - yg[j])
    f = ((1 - tx) * (1 - ty) * F[i, j] + tx * (1 - ty) * F[i + 1, j]
         + (1 - tx) * ty * F[i, j + 1] + tx * ty * F[i + 1, j + 1])
    inside = (x >= xg[0]) & (x <= xg[-1]) & (y >= yg[0]) & (y <= yg[-1])
    return jnp.where(inside, f, 0.0)


def _linear(zg, F, z):
    """Linear interpolation of F[k] = f(zg[k]); zero outside [zg[0], zg[-1]]."""
    z = jnp.asarray(z)
    k = jnp.clip(jnp.searchsorted(zg, z, side="right") - 1, 0, zg.shape[0] - 2)
    t = (z - zg[k]) / (zg[k + 1] - zg[k])
    return jnp.where((z >= zg[0]) & (z <= zg[-1]), (1 - t) * F[k] + t * F[k + 1], 0.0)


# ----------------------------------------------------------------------------- transverse
class GaussianProfile(eqx.Module):
    """T(x, y) = exp(-(x - x0)^2 / (2 sigma_x^2) - (y - y0)^2 / (2 sigma_y^2)) / (2 pi sigma_x sigma_y).

    Normalised: its integral over the plane is 1 (units 1/m^2). sigma_x, sigma_y > 0 (m).
    """

    sigma_x: jnp.ndarray
    sigma_y: jnp.ndarray
    x0: jnp.ndarray
    y0: jnp.ndarray

    def __init__(self, sigma_x, sigma_y, x0=0.0, y0=0.0):
        self.sigma_x, self.sigma_y = jnp.asarray(sigma_x), jnp.asarray(sigma_y)
        self.x0, self.y0 = jnp.asarray(x0), jnp.asarray(y0)

    def __check_init__(self):
        _check("GaussianProfile: sigma_x", self.sigma_x, lambda v: v > 0, "> 0")
        _check("GaussianProfile: sigma_y", self.sigma_y, lambda v: v > 0, "> 0")
        _check("GaussianProfile: x0", self.x0, lambda v: True, "real")
        _check("GaussianProfile: y0", self.y0, lambda v: True, "real")

    def __call__(self, x, y):
        ax = (jnp.asarray(x) - self.x0) / self.sigma_x
        ay = (jnp.asarray(y) - self.y0) / self.sigma_y
        return jnp.exp(-0.5 * (ax**2 + ay**2)) / (2 * jnp.pi * self.sigma_x * self.sigma_y)


class TableProfile(eqx.Module):
    """A transverse profile tabulated on a rectangular grid, bilinearly interpolated.

    ``values[i, j]`` is the energy density at (x[i], y[j]) in J/m^3 per proton (any
    positive multiple works: T is normalised by the integral of the interpolant, the
    trapezoidal rule on the grid, so that its integral is 1). Zero outside the grid.
    The interpolation error is at most (h_x^2 max|T_xx| + h_y^2 max|T_yy|) / 8 (second order
    in the table spacing h).
    """

    x: jnp.ndarray
    y: jnp.ndarray
    values: jnp.ndarray

    def __init__(self, x, y, values):
        x, y, values = (np.asarray(a, float) for a in (x, y, values))
        for name, g in (("x", x), ("y", y)):
            if g.ndim != 1 or g.size < 2 or not np.all(np.isfinite(g)) or np.any(np.diff(g) <= 0):
                raise ValueError(f"TableProfile: grid {name} must be finite and strictly increasing "
                                 f"with at least 2 points; got {g}")
        if values.shape != (x.size, y.size):
            raise ValueError(f"TableProfile: values must have shape (len(x), len(y)) = "
                             f"{(x.size, y.size)}; got {values.shape}")
        if not np.all(np.isfinite(values)):
            raise ValueError("TableProfile: values must be finite")
        _check_values("TableProfile", values)
        self.x, self.y, self.values = jnp.asarray(x), jnp.asarray(y), jnp.asarray(values)

    @classmethod
    def from_csv(cls, path, *, energy_unit="GeV/cm^3", length_unit="cm") -> "TableProfile":
        """Read columns x, y, energy_density (one row per grid point, any row order).

        The points must form a full rectangular grid: every combination of the distinct x
        and distinct y values exactly once. Energy densities are converted to J/m^3 per
        proton (``energy_unit``: "GeV/cm^3", FLUKA's, or "J/m^3") and positions to m
        (``length_unit``: "cm", FLUKA's, "mm" or "m").
        """
        ef = _unit(ENERGY_UNITS, energy_unit, "energy density")
        lf = _unit(LENGTH_UNITS, length_unit, "length")
        d = read_csv_table(path, ("x", "y", VALUE_COLUMN))
        xs, ys = np.unique(d["x"]), np.unique(d["y"])
        if xs.size < 2 or ys.size < 2:
            raise ValueError(f"{path}: the grid needs at least 2 distinct x and 2 distinct y; "
                             f"got {xs.size} x {ys.size}")
        i, j = np.searchsorted(xs, d["x"]), np.searchsorted(ys, d["y"])
        count = np.zeros((xs.size, ys.size), int)
        np.add.at(count, (i, j), 1)
        if np.any(count != 1):
            miss, dup = int(np.sum(count == 0)), int(np.sum(count > 1))
            raise ValueError(f"{path}: the grid is not rectangular: {d['x'].size} rows for "
                             f"{xs.size} x {ys.size} distinct x, y ({miss} points missing, "
                             f"{dup} repeated)")
        values = np.zeros((xs.size, ys.size))
        values[i, j] = d[VALUE_COLUMN]
        _check_values(str(path), values)
        return cls(xs * lf, ys * lf, values * ef)

    @property
    def integral(self):
        """Integral of the interpolant over the grid, J/m per proton (trapezoidal, exact)."""
        return jnp.trapezoid(jnp.trapezoid(self.values, self.y, axis=1), self.x)

    @property
    def energy_per_length(self):
        """Energy a proton deposits per unit beam length (J/m), if values are absolute."""
        return self.integral

    def __call__(self, x, y):
        return _bilinear(self.x, self.y, self.values, x, y) / self.integral


# ----------------------------------------------------------------------------- longitudinal
class UniformLongitudinal(eqx.Module):
    """L(z) = 1 / length for z0 <= z < z0 + length, else 0 (1/m; integral 1)."""

    z0: jnp.ndarray
    length: jnp.ndarray

    def __init__(self, length, z0=0.0):
        self.length, self.z0 = jnp.asarray(length), jnp.asarray(z0)

    def __check_init__(self):
        _check("UniformLongitudinal: length", self.length, lambda v: v > 0, "> 0")
        _check("UniformLongitudinal: z0", self.z0, lambda v: True, "real")

    @property
    def effective_length(self):
        """Integral of the shape scaled to a peak of 1: the length itself."""
        return self.length

    @property
    def support(self):
        """(first, last) z of the profile (m)."""
        return float(self.z0), float(self.z0 + self.length)

    @property
    def peak(self):
        """Where a 2D section lies by default: the middle of the length (m)."""
        return float(self.z0 + 0.5 * self.length)

    def __call__(self, z):
        z = jnp.asarray(z)
        inside = (z >= self.z0) & (z < self.z0 + self.length)
        return jnp.where(inside, 1.0 / self.length, 0.0)


class TableLongitudinal(eqx.Module):
    """A longitudinal shape tabulated at z[k] (weights >= 0, any scale), linear in between.

    Normalised by the integral of the interpolant (trapezoidal, exact), zero outside.
    """

    z: jnp.ndarray
    values: jnp.ndarray

    def __init__(self, z, values):
        z, values = np.asarray(z, float), np.asarray(values, float)
        if z.ndim != 1 or z.size < 2 or not np.all(np.isfinite(z)) or np.any(np.diff(z) <= 0):
            raise ValueError("TableLongitudinal: z must be finite and strictly increasing with "
                             f"at least 2 points; got {z}")
        if values.shape != z.shape or not np.all(np.isfinite(values)):
            raise ValueError(f"TableLongitudinal: values must be finite, one per z; got {values}")
        _check_values("TableLongitudinal", values)
        self.z, self.values = jnp.asarray(z), jnp.asarray(values)

    @classmethod
    def from_csv(cls, path, *, length_unit="cm") -> "TableLongitudinal":
        """Read columns z, energy_density (relative weights; rows in any order, z distinct)."""
        lf = _unit(LENGTH_UNITS, length_unit, "length")
        d = read_csv_table(path, ("z", VALUE_COLUMN))
        order = np.argsort(d["z"])
        z, v = d["z"][order], d[VALUE_COLUMN][order]
        if z.size < 2 or np.any(np.diff(z) == 0):
            raise ValueError(f"{path}: z must have at least 2 rows and no repeated value")
        _check_values(str(path), v)
        return cls(z * lf, v)

    @property
    def effective_length(self):
        """Integral of the shape scaled to a peak of 1 (m)."""
        return jnp.trapezoid(self.values, self.z) / jnp.max(self.values)

    @property
    def support(self):
        """(first, last) tabulated z (m)."""
        return float(self.z[0]), float(self.z[-1])

    @property
    def peak(self):
        """Where a 2D section lies by default: the first z of the largest value (m)."""
        return float(self.z[int(np.argmax(np.asarray(self.values)))])

    def __call__(self, z):
        return _linear(self.z, self.values, z) / jnp.trapezoid(self.values, self.z)


# ----------------------------------------------------------------------------- deposition
class BeamDeposition(eqx.Module):
    """q(x, y, z) = N_p E_p T(x, y) L(z): energy per volume deposited by one pulse (J/m^3).

    Args:
        transverse: T, integral 1 (1/m^2).
        longitudinal: L, integral 1 (1/m).
        protons_per_pulse: N_p >= 0, the beam intensity.
        energy_per_proton: E_p >= 0, energy one proton deposits in the target (J).
    """

    transverse: eqx.Module
    longitudinal: eqx.Module
    protons_per_pulse: jnp.ndarray
    energy_per_proton: jnp.ndarray

    def __init__(self, transverse, longitudinal, protons_per_pulse, energy_per_proton):
        self.transverse, self.longitudinal = transverse, longitudinal
        self.protons_per_pulse = jnp.asarray(protons_per_pulse)
        self.energy_per_proton = jnp.asarray(energy_per_proton)

    def __check_init__(self):
        _check("BeamDeposition: protons_per_pulse", self.protons_per_pulse, lambda v: v >= 0, ">= 0")
        _check("BeamDeposition: energy_per_proton", self.energy_per_proton, lambda v: v >= 0,
               ">= 0 (J)")

    @classmethod
    def from_table(cls, table: TableProfile, longitudinal, protons_per_pulse) -> "BeamDeposition":
        """E_p from an absolute table: energy per length (J/m per proton) times the
        longitudinal shape's effective length (its integral scaled to a peak of 1), i.e. the
        table is the deposition where the longitudinal shape peaks."""
        return cls(table, longitudinal, protons_per_pulse,
                   table.energy_per_length * longitudinal.effective_length)

    @property
    def total_energy(self):
        """N_p E_p (J per pulse)."""
        return self.protons_per_pulse * self.energy_per_proton

    def energy_density(self, x, y, z):
        return self.total_energy * self.transverse(x, y) * self.longitudinal(z)


def deposition_of(transverse, longitudinal, protons_per_pulse, energy_per_proton=None) -> BeamDeposition:
    """The BeamDeposition of a scene's beam: ``energy_per_proton`` None takes E_p from the
    absolute values of a :class:`TableProfile` (:meth:`BeamDeposition.from_table`); a number
    makes any profile a shape."""
    if energy_per_proton is None:
        if not isinstance(transverse, TableProfile):
            raise ValueError("energy_per_proton is needed unless a TableProfile in absolute units "
                             "(J/m^3 per proton) gives it")
        return BeamDeposition.from_table(transverse, longitudinal, protons_per_pulse)
    return BeamDeposition(transverse, longitudinal, protons_per_pulse, energy_per_proton)


class PressureSource(eqx.Module):
    """Pressure rise dP = Gamma_G q of a pulse, instantaneous or spread over tau.

    ``pulse_length`` tau = 0: the whole rise at t = 0 (the step that contains it);
    tau > 0: dP/dt = Gamma_G q / tau for 0 <= t < tau, so the rises of the steps add up to
    Gamma_G q (:meth:`increment`).
    """

    deposition: BeamDeposition
    gruneisen: jnp.ndarray
    pulse_length: jnp.ndarray

    def __init__(self, deposition, gruneisen, pulse_length=0.0):
        self.deposition = deposition
        self.gruneisen, self.pulse_length = jnp.asarray(gruneisen), jnp.asarray(pulse_length)

    def __check_init__(self):
        _check("PressureSource: gruneisen (Gamma_G)", self.gruneisen, lambda v: v > 0, "> 0")
        _check("PressureSource: pulse_length", self.pulse_length, lambda v: v >= 0, ">= 0 (s)")

    def pressure_rise(self, x, y, z):
        """Gamma_G q (Pa): the whole rise of one pulse."""
        return self.gruneisen * self.deposition.energy_density(x, y, z)

    def rate(self, x, y, z, t):
        """dP/dt = Gamma_G q / tau for 0 <= t < tau (Pa/s), else 0; tau > 0 only."""
        tau = self.pulse_length
        on = (t >= 0) & (t < tau)
        return jnp.where(on, self.pressure_rise(x, y, z) / jnp.where(tau > 0, tau, 1.0), 0.0)

    def pulse_fraction(self, t0, t1):
        """Fraction of the pulse delivered in [t0, t1): (min(t1, tau) - max(t0, 0))^+ / tau;
        for tau = 0, 1 if t0 <= 0 < t1 else 0."""
        tau = self.pulse_length
        pos = tau > 0
        spread = (jnp.clip(t1, 0.0, tau) - jnp.clip(t0, 0.0, tau)) / jnp.where(pos, tau, 1.0)
        return jnp.where(pos, spread, jnp.where((t0 <= 0) & (0 < t1), 1.0, 0.0))

    def increment(self, x, y, z, t0, t1):
        """Pressure rise over the step [t0, t1) (Pa)."""
        return self.pulse_fraction(t0, t1) * self.pressure_rise(x, y, z)


def section_pressure_rise(transverse, longitudinal, protons_per_pulse, energy_per_proton, gruneisen, x,
                          target: str, section_z=None):
    """(BeamDeposition, dP) of a 2D scene's pulse at the particles ``x`` (N, 2) of the
    section that lies at ``section_z`` along the beam (m; None: the longitudinal profile's
    :attr:`peak`, the middle of a uniform length): dP = Gamma_G q(x, y, section_z)
    (:class:`PressureSource`), the deposition from :func:`deposition_of`. A section outside
    the longitudinal profile is refused, and so is a pulse that carries energy but deposits
    none at the particles, as a table in other coordinates or units than the scene's would."""
    z = longitudinal.peak if section_z is None else float(section_z)
    lo, hi = longitudinal.support
    if not lo <= z <= hi:
        raise ValueError(f"beam: section_z = {z:g} m lies outside the longitudinal profile, which spans "
                         f"z from {lo:g} to {hi:g} m")
    deposition = deposition_of(transverse, longitudinal, protons_per_pulse, energy_per_proton)
    dP = np.asarray(PressureSource(deposition, gruneisen).pressure_rise(x[:, 0], x[:, 1], z))
    if float(deposition.total_energy) > 0 and not np.any(dP > 0):
        lo, hi = np.round(np.min(x, 0), 6).tolist(), np.round(np.max(x, 0), 6).tolist()
        if float(longitudinal(z)) == 0.0:
            raise ValueError(f"beam: the longitudinal profile is zero at section_z = {z:g} m")
        raise ValueError(f"beam: the transverse profile deposits nothing in {target} (particles span x, y "
                         f"from {lo} to {hi} m); a table's x, y are the scene's coordinates in its length unit")
    return deposition, dP
