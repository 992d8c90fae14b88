"""Particle state: each particle is a Lagrangian cell of fixed mass.

The LP method evolves (V, u, P) per particle (lp-method.md, "State and equations"); the
conservative default scheme also needs the total energy, which is derived from (u, P)
through the EOS, so the state stays (x, V, u, P, m) for every scheme.
"""
from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp


class Particles(eqx.Module):
    """A named pytree of per-particle arrays.

    Attributes:
        x: positions, (N,) in 1D or (N, d) in d = 2, 3 dimensions.
        V: specific volume (1/rho), (N,).
        u: velocity, shaped like x.
        P: pressure, (N,).
        m: mass (constant in time), (N,).
    """

    x: jnp.ndarray
    V: jnp.ndarray
    u: jnp.ndarray
    P: jnp.ndarray
    m: jnp.ndarray

    @property
    def rho(self):
        return 1.0 / self.V

    @property
    def width(self):
        """Cell width (the 1D volume m V) of each particle."""
        return self.m * self.V

    @property
    def volume(self):
        """Particle volume m V (a width in 1D, an area in 2D)."""
        return self.m * self.V

    @property
    def dim(self) -> int:
        return 1 if self.x.ndim == 1 else self.x.shape[1]

    @property
    def n(self) -> int:
        return self.x.shape[0]

    def astype(self, dtype) -> "Particles":
        return Particles(*(jnp.asarray(a, dtype) for a in (self.x, self.V, self.u, self.P, self.m)))


def totals(state: Particles, eos) -> dict:
    """Mass, momentum (per axis in 2D/3D) and total energy sum_i m_i (e_i + |u_i|^2 / 2)."""
    e = eos.internal_energy(state.P, state.V)
    if state.u.ndim == 1:
        return {
            "mass": jnp.sum(state.m),
            "momentum": jnp.sum(state.m * state.u),
            "energy": jnp.sum(state.m * (e + 0.5 * state.u**2)),
        }
    out = {"mass": jnp.sum(state.m)}
    for a, name in zip(range(state.dim), "xyz"):
        out[f"momentum_{name}"] = jnp.sum(state.m * state.u[:, a])
    out["energy"] = jnp.sum(state.m * (e + 0.5 * jnp.sum(state.u**2, axis=-1)))
    return out
