"""Materials of the target applications: liquid mercury with tension and cavitation, tungsten
powder as a continuum, and per-particle EOS for several materials in one scene.

lp-method.md ("Materials used in the applications"): the authors' mercury decks use a
stiffened gas with rho0 = 13534 kg/m^3, c0 = 1451.4 m/s and P_inf = c0^2 rho0 / gamma, and a
cavitation algorithm that lets particles separate when the pressure drops below a critical
value; the tungsten powder is a continuum with "a nonlinear modification of the polytropic
EOS" (gamma = 10 and a P_inf-like offset in the 2017 deck), whose coefficients are to be
calibrated against the splash experiments.

Every EOS here has the interface of :class:`lpjax.eos.EOS`; its parameters are JAX array
leaves (``jax.grad`` with respect to them works, also per particle: arrays of shape (N,))
and they are validated when concrete, not while traced.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .eos import EOS, PolytropicGas, StiffenedGas, _concrete
from .eos import check_parameter as _check

# gamma = 1 + B/A for a stiffened gas (B/A = rho0^2 P''(rho0) / (rho0 c0^2) of the isentrope
# P + P_inf ~ rho^gamma), with Beyer's nonlinearity parameter of liquid mercury B/A = 7.8 at
# 30 C (R. T. Beyer, J. Acoust. Soc. Am. 32 (1960) 719; A. B. Coppens et al., J. Acoust. Soc.
# Am. 41 (1967) 1443). The same rule gives water gamma = 6.0 from B/A = 5.0, close to the
# usual stiffened-gas fits of water (gamma about 6.1).
MERCURY_GAMMA = 8.8
MERCURY_RHO0 = 13534.0  # kg/m^3, the authors' deck
MERCURY_C0 = 1451.4  # m/s, the authors' deck
# Critical (cavitation) pressure. The measured tensile strength of mercury ranges from
# about 0.1 MPa (technical liquid with gas nuclei) to 42.5 MPa (L. J. Briggs, J. Appl. Phys.
# 24 (1953) 488, clean capillaries); the default is the technical end, to be calibrated.
MERCURY_P_CAVITATION = -1.0e5  # Pa
TUNGSTEN_RHO = 19300.0  # kg/m^3, solid tungsten
POWDER_PACKING = 0.5  # volume fraction of a packed powder bed (assumed)


class Cavitation(NamedTuple):
    """The outcome of :meth:`Mercury.cavitate` for each particle."""

    P: jnp.ndarray  # pressure after the release
    e: jnp.ndarray  # internal energy e(P, V) consistent with it
    de: jnp.ndarray  # internal energy per unit mass the release added (0 where not cavitated)
    mask: jnp.ndarray  # True where the particle cavitated


class Mercury(EOS):
    """Liquid mercury: a stiffened gas that holds tension down to a cavitation pressure.

    e = (P + gamma P_inf) V / (gamma - 1),  P = (gamma - 1) e / V - gamma P_inf,
    c^2 = gamma (P + P_inf) V,  P_inf = c0^2 rho0 / gamma,

    so that c = c0 at rest (P = 0, rho = rho0). Defaults (SI): rho0 = 13534 kg/m^3 and c0 =
    1451.4 m/s from the authors' decks (lp-method.md); gamma = 8.8 = 1 + B/A from Beyer's
    nonlinearity parameter of mercury (``MERCURY_GAMMA``), giving P_inf = 3.24 GPa; critical
    pressure p_cavitation = -0.1 MPa and vapour pressure p_vapour = 0 (mercury's is 0.2 Pa at
    20 C), both assumptions to calibrate.

    ``pressure_floor`` is the limit of the EOS, -P_inf (c^2 = 0 there), which the solvers'
    admissibility test uses. The cavitation model has two halves: :meth:`cavitate`, a pure
    function of (P, V) the sweep applies after each update (a particle below the critical
    pressure is released to p_vapour), and ``interface_floor`` = p_cavitation, the floor of
    the interface pressure P* (an interface that would carry more tension opens, and its
    particles separate: a free surface inside the liquid).

    Args:
        gamma: stiffened-gas exponent, > 1.
        p_cavitation: critical pressure, -P_inf < p_cavitation < 0 (Pa).
        p_vapour: pressure a cavitated particle is released to, p_cavitation < p_vapour
            and >= 0 (Pa).
        rho0, c0: reference density (kg/m^3) and sound speed at P = 0 (m/s), > 0.
    """

    gamma: jnp.ndarray
    p_cavitation: jnp.ndarray
    p_vapour: jnp.ndarray
    rho0: jnp.ndarray
    c0: jnp.ndarray

    def __init__(self, gamma=MERCURY_GAMMA, p_cavitation=MERCURY_P_CAVITATION, p_vapour=0.0,
                 rho0=MERCURY_RHO0, c0=MERCURY_C0):
        self.gamma = jnp.asarray(gamma)
        self.p_cavitation = jnp.asarray(p_cavitation)
        self.p_vapour = jnp.asarray(p_vapour)
        self.rho0 = jnp.asarray(rho0)
        self.c0 = jnp.asarray(c0)

    def __check_init__(self):
        g = _check("Mercury: gamma", self.gamma, lambda v: v > 1.0, "> 1")
        r = _check("Mercury: rho0 (reference density)", self.rho0, lambda v: v > 0.0, "> 0")
        c = _check("Mercury: c0 (sound speed at rest)", self.c0, lambda v: v > 0.0, "> 0")
        pc = _check("Mercury: p_cavitation (critical pressure)", self.p_cavitation,
                    lambda v: v < 0.0, "< 0 (a tension)")
        _check("Mercury: p_vapour", self.p_vapour, lambda v: v >= 0.0, ">= 0")
        if all(a is not None for a in (g, r, c, pc)):
            p_inf = c**2 * r / g
            if not np.all(pc > -p_inf):
                raise ValueError(f"Mercury: p_cavitation must be > -P_inf = {-np.max(p_inf):.4g} "
                                 f"Pa (the EOS limit, c^2 = 0 there); got {pc}")

    @property
    def p_inf(self):
        """P_inf = c0^2 rho0 / gamma (the authors' decks)."""
        return self.c0**2 * self.rho0 / self.gamma

    @property
    def liquid(self) -> StiffenedGas:
        """The stiffened gas (gamma, P_inf) this liquid is, for the EOS relations."""
        return StiffenedGas(self.gamma, self.p_inf)

    def internal_energy(self, P, V):
        return self.liquid.internal_energy(P, V)

    def pressure(self, e, V):
        return self.liquid.pressure(e, V)

    def sound_speed_sq(self, P, V):
        return self.liquid.sound_speed_sq(P, V)

    @property
    def pressure_floor(self):
        return -self.p_inf

    @property
    def shock_coefficient(self):
        return self.liquid.shock_coefficient

    @property
    def interface_floor(self):
        """The floor of the interface pressure P* in the solvers (lpjax.eos.EOS.interface_floor):
        the cavitation pressure. The interface half of the cavitation model: an interface
        cannot carry more tension than the liquid holds, so where the acoustic P* would fall
        below p_cavitation the interface opens (each side sees p_cavitation with its own
        edge velocity, lpjax.acoustic.solve) and the particles separate; :meth:`cavitate`
        releases the particles' own tension."""
        return self.p_cavitation

    def cavitate(self, P, V) -> Cavitation:
        """Release the tension of particles below the critical pressure (a cut-off model).

        Where P < p_cavitation the liquid no longer holds tension: P is set to p_vapour at
        fixed V and e is taken from the EOS, e = e(p_vapour, V). Elsewhere P and e are
        returned unchanged, bit for bit (``jnp.where``, no arithmetic on them).

        Conserved: mass, momentum and volume (V and the particle's position are not
        touched). Not conserved: energy. Releasing the pressure at fixed V raises the
        internal energy by de = (p_vapour - P) V / (gamma - 1) > 0 per unit mass, returned
        as ``de`` for a caller's energy ledger. Physically the elastic energy stored in the
        stretched liquid (about P^2 V^2 / (2 c^2) per unit mass) goes into the growth of
        the cavity and sound, which a one-phase particle does not represent; the alternative
        that keeps e (the liquid relaxing to V_l = V (P + gamma P_inf) / (p_vapour +
        gamma P_inf) < V and leaving the rest of the particle void) needs a state that
        carries a void fraction, which the LP state (x, V, u, P) does not.

        Differentiable in P, V and the parameters (d P_new / d p_vapour = 1 where
        cavitated, d P_new / d P = 0 there); the threshold itself is a discontinuity, so
        the derivative with respect to p_cavitation is zero almost everywhere.
        """
        return release_tension(self, P, V, self.p_cavitation, self.p_vapour)


def release_tension(eos: EOS, P, V, threshold, release_to) -> Cavitation:
    """Where P < threshold, P := release_to at fixed V and e := e(release_to, V); elsewhere
    P and e unchanged, bit for bit. The shared step of :meth:`Mercury.cavitate` and
    :meth:`TungstenPowder.cavitate`."""
    mask = P < threshold
    P_new = jnp.where(mask, release_to, P)
    e_old = eos.internal_energy(P, V)
    e_new = jnp.where(mask, eos.internal_energy(P_new, V), e_old)
    return Cavitation(P_new, e_new, jnp.where(mask, e_new - e_old, 0.0), mask)


class TungstenPowder(EOS):
    """Tungsten powder as a continuum: a polytropic EOS with a density-dependent offset.

    e = (P + gamma P_inf(V)) V / (gamma - 1),   P_inf(V) = p_inf0 (V0 / V)^n,  V0 = 1/rho0,

    a stiffened gas (n = 0) whose offset stiffens as the bed compacts: the "nonlinear
    modification of the polytropic EOS" of the seminar. Along an isentrope (de = -P dV,
    first law), with e_P = V / (gamma - 1) and e_V = (P + gamma (1 - n) P_inf) / (gamma - 1),

    (dP/dV)_s = -(P + e_V) / e_P = -gamma (P + (1 - n) P_inf) / V,
    c^2 = -V^2 (dP/dV)_s = gamma V (P + (1 - n) P_inf(V)).

    A powder bed holds no tension: ``pressure_floor`` = 0, so the acoustic solver separates
    particles where P* would go negative (a free surface opens: the splash). c^2 > 0 for
    every admissible state (P >= 0, V > 0) requires (1 - n) p_inf0 > 0, hence n < 1 and
    p_inf0 > 0, which are checked.

    Defaults (assumptions, to be calibrated in issue 5): gamma = 10 (the 2017 deck); rho0 =
    0.5 x 19300 = 9650 kg/m^3, the bulk density of a bed packed to a volume fraction of 0.5
    of solid tungsten; n = 0.5; p_inf0 chosen so that the sound speed at rest (P = 0, rho =
    rho0) is c0 = 100 m/s, p_inf0 = c0^2 rho0 / (gamma (1 - n)) = 1.93e7 Pa. Loose granular
    beds carry sound at tens to a few hundred m/s at low confinement; 100 m/s is a
    representative value, not a measurement of this powder.

    Args:
        gamma: > 1.
        rho0: reference (bulk) density, kg/m^3, > 0.
        n: compaction exponent of the offset, < 1.
        p_inf0: offset at rho0 (Pa), > 0; if None it is set from c0 as above.
        c0: sound speed at rest (m/s), > 0; used only when p_inf0 is None.
    """

    gamma: jnp.ndarray
    p_inf0: jnp.ndarray
    rho0: jnp.ndarray
    n: jnp.ndarray

    def __init__(self, gamma=10.0, rho0=POWDER_PACKING * TUNGSTEN_RHO, n=0.5, p_inf0=None,
                 c0=100.0):
        self.gamma = jnp.asarray(gamma)
        self.rho0 = jnp.asarray(rho0)
        self.n = jnp.asarray(n)
        if p_inf0 is None:
            _check("TungstenPowder: c0 (sound speed at rest)", c0, lambda v: v > 0.0, "> 0")
            p_inf0 = jnp.asarray(c0) ** 2 * self.rho0 / (self.gamma * (1.0 - self.n))
        self.p_inf0 = jnp.asarray(p_inf0)

    def __check_init__(self):
        _check("TungstenPowder: gamma", self.gamma, lambda v: v > 1.0, "> 1")
        _check("TungstenPowder: rho0 (bulk density)", self.rho0, lambda v: v > 0.0, "> 0")
        _check("TungstenPowder: n (compaction exponent)", self.n, lambda v: v < 1.0,
               "< 1 (c^2 = gamma V (P + (1 - n) P_inf(V)) must be > 0 at P = 0)")
        _check("TungstenPowder: p_inf0", self.p_inf0, lambda v: v > 0.0,
               "> 0 (c^2 = gamma V (1 - n) p_inf0 at rest)")

    def offset(self, V):
        """P_inf(V) = p_inf0 (V0 / V)^n = p_inf0 (rho0 V)^(-n)."""
        return self.p_inf0 * (self.rho0 * V) ** (-self.n)

    @property
    def c0(self):
        """Sound speed at rest (P = 0, rho = rho0): sqrt(gamma (1 - n) p_inf0 / rho0)."""
        return jnp.sqrt(self.gamma * (1.0 - self.n) * self.p_inf0 / self.rho0)

    def internal_energy(self, P, V):
        return (P + self.gamma * self.offset(V)) * V / (self.gamma - 1.0)

    def pressure(self, e, V):
        return (self.gamma - 1.0) * e / V - self.gamma * self.offset(V)

    def sound_speed_sq(self, P, V):
        return self.gamma * V * (P + (1.0 - self.n) * self.offset(V))

    def cavitate(self, P, V) -> Cavitation:
        """A bed holds no tension: where an update leaves P < 0 the grains separate, P is
        set to 0 at fixed V and e = e(0, V) (the energy raised by de, as for
        :meth:`Mercury.cavitate`; the sweep applies it, lpjax.sweep)."""
        return release_tension(self, P, V, 0.0, 0.0)

    @property
    def pressure_floor(self):
        return jnp.zeros_like(self.gamma)

    @property
    def shock_coefficient(self):
        """(gamma + 1) / 2, the stiffened-gas value of Dukowicz's A (an approximation here)."""
        return 0.5 * (self.gamma + 1.0)


def _as_stiffened(eos):
    return StiffenedGas(eos.gamma, jnp.zeros_like(eos.gamma)) if type(eos) is PolytropicGas else eos


def per_particle(mask, where_true: EOS, where_false: EOS) -> EOS:
    """One EOS with per-particle parameters: ``where_true``'s where mask, else ``where_false``'s.

    Both must be the same EOS class; a PolytropicGas next to a StiffenedGas is first
    written as StiffenedGas(gamma, p_inf=0), which is the same EOS. The result's leaves
    have the shape of mask (N,) and carry gradients to both inputs' parameters.
    """
    a, b = where_true, where_false
    if type(a) is not type(b):
        a, b = _as_stiffened(a), _as_stiffened(b)
    if type(a) is not type(b):
        raise ValueError("per-particle EOS: both materials must be the same EOS class (or a "
                         f"PolytropicGas with a StiffenedGas); got {type(where_true).__name__} "
                         f"and {type(where_false).__name__}")
    mask = jnp.asarray(mask)
    return jax.tree.map(lambda x, y: jnp.where(mask, x, y), a, b)


class Mixture(EOS):
    """Several materials in one scene, each particle its own (a material index).

    ``index`` (N,) picks each particle's material from ``materials`` (EOS of any classes,
    scalar parameters: mercury with its cavitation model next to air, a powder next to a
    gas). Every relation is the particle's own material's, ``jnp.where`` over the
    materials; the per-particle ``shock_coefficient``, ``interface_floor`` and
    ``pressure_floor`` are what the 2D sweep takes per side of a pair (the larger floor, each
    side its own A), as for :func:`per_particle`. Build it with :func:`mixture`, which adds
    the cavitation model (:meth:`_CavitatingMixture.cavitate`) only when a material has one,
    so a scene whose materials all hold no tension compiles no release step.
    """

    index: jnp.ndarray
    materials: tuple

    def __init__(self, index, materials):
        self.index = jnp.asarray(index, jnp.int32)
        self.materials = tuple(materials)

    def __check_init__(self):
        if len(self.materials) < 1 or not all(isinstance(m, EOS) for m in self.materials):
            raise ValueError(f"Mixture: materials must be EOS; got {[type(m).__name__ for m in self.materials]}")
        idx = _concrete(self.index)
        if idx is not None and (idx.ndim != 1 or idx.min(initial=0) < 0 or idx.max(initial=0) >= len(self.materials)):
            raise ValueError(f"Mixture: index must be a 1D array of material numbers in [0, {len(self.materials)}); "
                             f"got values {np.unique(idx)[:8].tolist()}")

    def _pick(self, values):
        out = jnp.broadcast_to(values[-1], self.index.shape) if jnp.ndim(values[-1]) == 0 else values[-1]
        for k in range(len(values) - 2, -1, -1):
            out = jnp.where(self.index == k, values[k], out)
        return out

    def internal_energy(self, P, V):
        return self._pick([m.internal_energy(P, V) for m in self.materials])

    def pressure(self, e, V):
        return self._pick([m.pressure(e, V) for m in self.materials])

    def sound_speed_sq(self, P, V):
        return self._pick([m.sound_speed_sq(P, V) for m in self.materials])

    @property
    def pressure_floor(self):
        return self._pick([jnp.asarray(m.pressure_floor) for m in self.materials])

    @property
    def interface_floor(self):
        return self._pick([jnp.asarray(m.interface_floor) for m in self.materials])

    @property
    def shock_coefficient(self):
        return self._pick([jnp.asarray(m.shock_coefficient) for m in self.materials])

    @property
    def rho0(self):
        """Each particle's reference density, where its material has one (else nan)."""
        return self._pick([jnp.asarray(getattr(m, "rho0", jnp.nan)) for m in self.materials])


class _CavitatingMixture(Mixture):
    """A :class:`Mixture` with a material that releases tension (``cavitate``)."""

    def cavitate(self, P, V) -> Cavitation:
        """Each particle's own material's release (:meth:`Mercury.cavitate`,
        :meth:`TungstenPowder.cavitate`); particles of a material without one are
        returned unchanged, bit for bit."""
        Pn, en = P, self.internal_energy(P, V)
        de, mask = jnp.zeros_like(P), jnp.zeros(P.shape, bool)
        for k, m in enumerate(self.materials):
            if hasattr(m, "cavitate"):
                c, mine = m.cavitate(P, V), self.index == k
                Pn, en = jnp.where(mine, c.P, Pn), jnp.where(mine, c.e, en)
                de, mask = jnp.where(mine, c.de, de), mask | (mine & c.mask)
        return Cavitation(Pn, en, de, mask)


def mixture(index, *materials) -> Mixture:
    """The :class:`Mixture` of ``materials`` by particle ``index``; with the cavitation
    model exactly when one of the materials has it."""
    cls = _CavitatingMixture if any(hasattr(m, "cavitate") for m in materials) else Mixture
    return cls(index, materials)


def same_material(eos: EOS, j):
    """(N, K) True where particle i and its partner j (indices ``j``, (N, K)) are of one
    material: every per-particle (1D) leaf of the EOS equal on both (a :class:`Mixture`'s
    index, :func:`per_particle`'s parameters). None for an EOS with scalar parameters only
    (one material). The 2D sweep's one-sided fits take only such pairs, so that a
    reconstruction does not reach across a material interface (lpjax.sweep)."""
    leaves = [a for a in jax.tree_util.tree_leaves(eos) if jnp.ndim(a) == 1]
    if not leaves:
        return None
    same = None
    for a in leaves:
        s = a[j] == a[:, None]
        same = s if same is None else same & s
    return same
