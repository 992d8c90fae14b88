"""XLA compiler options of lpjax's top-level compiled programs.

On CPU, XLA (jaxlib 0.10) hands reductions, elementwise fusions and dots to the YNNPACK
library by default. lpjax's arrays are many small ones: (N, K) pair arrays whose last
axis is a few dozen pairs, or the 2 or 3 components of an offset. For those each YNNPACK
call costs more than XLA's own loop fusion, so lpjax compiles its programs with these
fusions off (``CPU_OPTIONS``). At 1e4 particles that made the 2D and 3D steps 1.4 to 1.8
times faster; docs/performance.md, "YNNPACK fusions off", has the measurements and the
commands.

JAX takes compiler options only on a top-level ``jax.jit``. A jit inside another traced
function must not carry them: JAX raises there. So only the entry points that lpjax
calls from Python take :func:`options`: the solvers' chunks and the calibration's Jacobian.
A user who wraps lpjax functions in their own ``jax.jit`` (a gradient through
:func:`lpjax.adjoint.rollout`, say) can pass ``compiler_options=lpjax.compiler.options()``
to it.

``CPU_OPTIONS`` is a plain dict. ``lpjax.compiler.CPU_OPTIONS.clear()`` followed by
:func:`lpjax.clear_caches` gives XLA's defaults to the programs built after it, for an
A/B comparison; :func:`override` does the same for a block of code.
"""
from __future__ import annotations

import contextlib

import jax

CPU_OPTIONS = {"xla_cpu_experimental_ynn_fusion_type": ""}  # "": no YNNPACK fusion type enabled


def options():
    """``compiler_options`` for a top-level ``jax.jit``: a copy of ``CPU_OPTIONS`` on the
    CPU backend (None when it is empty), None on other backends. It looks up the backend,
    so call it when a program is built, not at import."""
    if jax.default_backend() != "cpu" or not CPU_OPTIONS:
        return None
    return dict(CPU_OPTIONS)


def jit(fun, **kwargs):
    """``jax.jit(fun, compiler_options=options(), **kwargs)``: for top-level programs only."""
    return jax.jit(fun, compiler_options=options(), **kwargs)


@contextlib.contextmanager
def override(**opts):
    """Within the block, lpjax's programs compile with ``opts`` added to ``CPU_OPTIONS``
    (for example ``xla_backend_optimization_level=2``). The compiled programs are dropped
    (:func:`lpjax.clear_caches`) on entry and on exit, so that none built with one set of
    options is run under the other."""
    from .caches import clear_caches

    saved = dict(CPU_OPTIONS)
    CPU_OPTIONS.update(opts)
    clear_caches()
    try:
        yield
    finally:
        CPU_OPTIONS.clear()
        CPU_OPTIONS.update(saved)
        clear_caches()
