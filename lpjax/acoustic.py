"""Acoustic (Godunov-type) Riemann solver at the interface of two Lagrangian cells.

lp-method.md ("Measured here: the pressure form and shocks"): in 1D the first-order LP
upwind update is a Lagrangian acoustic solver with interface states

    u* = (Z_l u_l + Z_r u_r + P_l - P_r) / (Z_l + Z_r)
    P* = (Z_r P_l + Z_l P_r + Z_l Z_r (u_l - u_r)) / (Z_l + Z_r),      Z = rho c.

For compressions the impedances use the two-shock estimate Z = rho (c + A max(u_l - u_r, 0)),
A = (gamma + 1) / 2 (Dukowicz, J. Comput. Phys. 61 (1985) 119), which makes P* exact for a
strong shock. P* is never taken below the pressure floor: where the acoustic P* would be
below it (a gap opening: near-vacuum rarefaction, cavitation), the two cells separate
and each side sees the floor pressure with its own edge velocity

    u*_l = u_l + (P_l - P*) / Z_l,   u*_r = u_r + (P* - P_r) / Z_r,

which coincide with u* when P* is not clipped. A vacuum side (Z = 0, P = 0) gives the free
surface P* = 0; there the edge moves with the exact escape speed of the gas,
u*_l = u_l + 2 c_l / (gamma - 1) (Toro sec. 4.6), instead of the acoustic u_l + P_l / Z_l,
so that the front of an expansion into vacuum travels at the right speed. Momentum is conserved exactly in all cases, and
energy too since P* u*_l = P* u*_r whenever P* = 0 or the solution is not clipped.
"""
from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp


class InterfaceFlux(NamedTuple):
    P: jnp.ndarray  # interface pressure P*
    u_left: jnp.ndarray  # velocity of the interface seen by the left cell
    u_right: jnp.ndarray  # velocity of the interface seen by the right cell


def _div(a, b):
    ok = b > 0
    return jnp.where(ok, a / jnp.where(ok, b, 1.0), 0.0)


def solve(u_l, P_l, Z_l, u_r, P_r, Z_r, P_floor, esc_l=None, esc_r=None) -> InterfaceFlux:
    """Interface pressure and edge velocities from left/right states and impedances.

    esc_l, esc_r: escape speeds 2c/(gamma-1) of each side, used where the other side is
    vacuum (Z = 0); without them the acoustic edge velocity is used there too.
    """
    zsum = Z_l + Z_r
    P = _div(Z_r * P_l + Z_l * P_r + Z_l * Z_r * (u_l - u_r), zsum)
    P = jnp.where(zsum > 0, P, 0.0)
    P = jnp.maximum(P, P_floor)
    ul = u_l + _div(P_l - P, Z_l)
    ur = u_r + _div(P - P_r, Z_r)
    if esc_l is not None:
        ul = jnp.where((Z_r > 0) | (Z_l <= 0), ul, u_l + esc_l)
    if esc_r is not None:
        ur = jnp.where((Z_l > 0) | (Z_r <= 0), ur, u_r - esc_r)
    return InterfaceFlux(P, ul, ur)


def two_shock_impedance(rho, c, du_compress, A):
    """Z = rho (c + A max(u_l - u_r, 0)); zero for vacuum (rho = 0)."""
    return rho * (c + A * jnp.maximum(du_compress, 0.0))
