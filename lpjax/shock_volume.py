"""The specific volume at a shock, projected onto the particle configuration (opt-in).

The 2D/3D volume equation m dV_i = dt sum_j A_ij (u*_ij - u_i,a) (:mod:`lpjax.sweep`)
moves V with the pair faces, and the positions move with the particles' own velocities.
The two agree only where the pair areas close, and the closure leaves out the particles
at pressure jumps (:func:`lpjax.sweep.jump`). In Noh's implosion the particles behind the
shock sit at 15 times the initial density (their mass over the area they occupy) while
their volumes claim 1.7 times that area: the median density is 9.2 against 16, and the
pressure is low with it (docs/verification.md, "The volume at a shock").

With ``shock_volume=ratio`` (:func:`lpjax.solver_nd.run`) each step ends by replacing V at
the particles with a pair across a pressure ratio above ``ratio`` by the volume of the
configuration around them, the number-density (SPH summation) volume

    Vol_i = R_i^d I_d / (1 + sum_j W(|x_j - x_i| / R_i)),   R_i = STEP_SLACK r_i,

W the Wendland C2 weight of :func:`lpjax.pairs.wendland`, I_d its integral over the unit
ball, r_i the search radius (:func:`lpjax.pairs.search_radius`). The internal energy is
kept and P = P(e, V) follows, so mass, momentum and total energy stay exactly conserved;
only the (non-conserved) total volume changes. The pair set is the step's
(:func:`lpjax.sweep.step_pairs`), refreshed at the end positions.

What it costs: a kernel sum spreads a density jump over the kernel's width, so where it
acts at a contact (Sod's diaphragm, whose pressure ratio is 10, in the first steps) it
smears it; a ratio of 3 leaves weak shocks alone. And a kernel sum over a few dozen
neighbours is not exact: on a square lattice with the default search radius it gives 0.993
of the lattice volume, on a cubic one 0.976, and on the same lattices squeezed to half
along one axis 0.982 and 0.956 (tests/test_shock_volume.py).

Particles with a pair of another material keep the volume equation's V (their kernel
would mix two densities), and so do particles with vacuum ghosts (a free surface). The pairs
of the latter do not: a shocked particle has ghosts too, where the cold gas ahead lies beyond its
compressed search radius, and leaving out the pairs of ghosted particles left Noh at
10.6. So a particle one row inside a free surface, across a pressure jump, gets a kernel
volume that misses the vacuum side (too large).
"""
from __future__ import annotations

import math

import jax.numpy as jnp

from .eos import safe_sqrt
from .pairs import STEP_SLACK, Pairs, refresh, search_radius, wendland
from .scheme1d import admissible
from .state import Particles

# int W(|y|) d^d y over the unit ball for W(q) = (1 - q)^4 (1 + 4 q): 2 pi / 14 in 2D,
# 4 pi / 42 in 3D (Beta integrals of (1 - q)^4 (q^(d-1) + 4 q^d)).
KERNEL_INTEGRAL = {2: 2.0 * math.pi / 14.0, 3: 4.0 * math.pi / 42.0}


def kernel_volume(pairs: Pairs, x, volume, kappa: float | None = None, box=None):
    """Vol_i = R_i^d I_d / (1 + sum_j W(|x_j - x_i| / R_i)) over ``pairs`` refreshed at ``x``,
    R_i = STEP_SLACK r_i, (N,), and the refreshed pairs. The step's pairs lie within
    STEP_SLACK R_ij (:func:`lpjax.pairs.pair_radius`); under min(r_i, r_j) a neighbour
    with a smaller radius than i's that lies beyond its own is not counted (a particle
    just ahead of a shock misses some of the compressed ones behind it, and its volume
    comes out large)."""
    dim = x.shape[1]
    r = search_radius(volume, dim, kappa, box=box) * STEP_SLACK
    p = refresh(pairs, x, r, box)
    q = safe_sqrt(jnp.sum(p.d * p.d, axis=-1)) / r[:, None]  # empty slots: d = 0, no NaN gradient
    total = 1.0 + jnp.sum(jnp.where(p.mask, wendland(q), 0.0), axis=1)
    return r ** dim * KERNEL_INTEGRAL[dim] / total, p


def project(state, eos, pairs: Pairs, select, surface, kappa: float | None = None, box=None):
    """``state`` with V replaced by :func:`kernel_volume` / m where ``select`` (N,) holds,
    except at ``surface`` particles, and P = P(e, V) at unchanged e there,
    where that state is admissible (:func:`lpjax.scheme1d.admissible`); returns (state,
    the particles changed)."""
    vol, p = kernel_volume(pairs, state.x, state.volume, kappa, box)
    e = eos.internal_energy(state.P, state.V)
    Vk = vol / state.m
    Pk = eos.pressure(e, Vk)
    changed = select & ~surface & admissible(Vk, Pk, state.u[:, 0], eos)  # u is unchanged
    V1 = jnp.where(changed, Vk, state.V)
    P1 = jnp.where(changed, Pk, state.P)
    return Particles(state.x, V1, state.u, P1, state.m), changed
