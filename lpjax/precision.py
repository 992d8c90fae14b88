"""Floating-point precision as a run setting.

lpjax never changes JAX's global precision on import. A run (or a user) asks for
``"float64"`` (the default on CPU) or ``"float32"``; :func:`set_precision` then enables
or leaves JAX's 64-bit mode, and :func:`dtype` names the array dtype to build states in.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

_VALID = ("float64", "float32")


def set_precision(precision: str = "float64") -> None:
    """Enable 64-bit arrays for ``"float64"``; ``"float32"`` leaves the mode as it is.

    Float32 runs build every array in float32 explicitly, so they are float32 whether or
    not 64-bit mode is on.
    """
    check(precision)
    if precision == "float64" and not jax.config.read("jax_enable_x64"):
        jax.config.update("jax_enable_x64", True)


def check(precision: str) -> str:
    if precision not in _VALID:
        raise ValueError(f"precision must be one of {', '.join(_VALID)}; got {precision!r}")
    return precision


def dtype(precision: str = "float64"):
    """The array dtype for a precision setting (64-bit mode must be on for float64)."""
    check(precision)
    if precision == "float64" and not jax.config.read("jax_enable_x64"):
        raise RuntimeError(
            "float64 requested but JAX 64-bit mode is off: call lpjax.set_precision('float64') "
            "before building the problem"
        )
    return jnp.float64 if precision == "float64" else jnp.float32
