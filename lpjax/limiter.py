"""Oscillation detector that blends first and second order (no artificial viscosity).

The 2017 split LP scheme (lp-method.md, "Limiter") compares the left and right one-sided
first-order derivatives a, b of a field:

    theta = 2 a b / (a^2 + b^2),   phi = 2 theta / (1 + theta) if theta > 0 else 0,

and blends result = first + phi (second - first), phi taken as the minimum over u and P.
Applied to a slope this is exactly van Leer's limiter: phi (a + b) / 2 = 2 a b / (a + b)
for a b > 0 (tests/test_limiter.py checks the identity).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp


def blend_factor(a, b):
    """phi in [0, 1]: 1 where a = b (smooth), 0 at an extremum or a jump to zero slope.

    a, b: arrays (n,) or (n, F) over particles (axis 0). They are first divided by the
    largest |a|, |b| of each field (a constant for differentiation), and slopes below
    eps^2 of that scale count as zero: the exponentially small slopes ahead of a wave
    would otherwise underflow in a^2 + b^2 and give inf/NaN gradients.
    """
    scale = jax.lax.stop_gradient(jnp.maximum(jnp.max(jnp.abs(a), axis=0, keepdims=True),
                                              jnp.max(jnp.abs(b), axis=0, keepdims=True)))
    scale = jnp.where(scale > 0, scale, 1.0)
    a, b = a / scale, b / scale
    num = 2.0 * a * b
    den = a * a + b * b
    pos = num > jnp.finfo(num.dtype).eps ** 2
    theta = jnp.where(pos, num / jnp.where(pos, den, 1.0), 0.0)
    return jnp.where(pos, 2.0 * theta / (1.0 + theta), 0.0)


def van_leer_slope(a, b):
    """Limited slope phi(a, b) (a + b) / 2 = 2ab/(a+b) where ab > 0, else 0."""
    return blend_factor(a, b) * 0.5 * (a + b)


LIMITERS = ("extremum", "vanleer", "none")
SMOOTH_THRESHOLD = 0.8


def smooth_curvature(x, a, b):
    """True where the flow is smooth enough to leave unlimited: a smooth extremum.

    van Leer's switch clips every extremum, smooth ones too, which costs accuracy on
    waves (docs/verification.md). Following the idea of extremum-preserving limiters
    (Colella & Sekora, J. Comput. Phys. 227 (2008) 7069), a particle is left unlimited
    where the curvature (b - a) / dx of the field agrees, by the same theta switch with
    theta > SMOOTH_THRESHOLD, with the curvatures at both neighbours: true at a resolved
    extremum, false at a shock, a contact, a kink or an oscillation (curvature changes
    sign or jumps there).

    Args:
        x: positions (n + 2,) of the particles and one neighbour on each side.
        a, b: left and right first-order one-sided derivatives at the n inner particles,
            shape (n, F).
    Returns:
        (n, F) bool; the first and last particle are never relaxed.
    """
    h = 0.5 * (x[2:] - x[:-2])[:, None]
    cv = (b - a) / h
    z = jnp.zeros_like(cv[:1])
    prev = jnp.concatenate([z, cv[:-1]])
    nxt = jnp.concatenate([cv[1:], z])
    return (blend_factor(prev, cv) > SMOOTH_THRESHOLD) & (blend_factor(cv, nxt) > SMOOTH_THRESHOLD)


def phi_factor(x, a, b, limiter: str):
    """Per-field blend factor phi (n, F) for the given limiter mode.

    "extremum": van Leer's switch, relaxed to 1 at smooth extrema (the default);
    "vanleer": the switch of the 2017 LP code; "none": phi = 1 (unlimited second order).
    """
    if limiter == "none":
        return jnp.ones_like(a)
    phi = blend_factor(a, b)
    if limiter == "extremum":
        phi = jnp.where(smooth_curvature(x, a, b), 1.0, phi)
    elif limiter != "vanleer":
        raise ValueError(f"limiter must be one of {', '.join(LIMITERS)}; got {limiter!r}")
    return phi
