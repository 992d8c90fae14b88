"""Release compiled code: :func:`clear_caches`.

Every compiled XLA CPU executable keeps its machine code in memory mappings of its own
(about three per fused kernel), and JAX keeps every executable it has compiled until its
caches are cleared. A process that compiles many different programs (many scenes, sizes or
options, a long parameter study, a test suite) can therefore reach the kernel's limit on
mappings per process (``/proc/sys/vm/max_map_count``, 65530 by default on Linux); the next
compile then dies with a segmentation fault inside XLA. One worker of lpjax's own test
suite reached 64,400 mappings before it did (docs/performance.md, "Many programs in one
process").
"""
from __future__ import annotations

import importlib

import jax


def clear_caches() -> None:
    """Drop every compiled program JAX and lpjax hold, and the memory mappings of its code.

    Calls :func:`jax.clear_caches` and empties lpjax's caches of built step functions
    (``solver._chunk_fn``, ``solver_nd._chunk_fn``, ``sph.run._fns``, the jax-md list
    functions of ``neighbours``, the calibration's compiled Jacobians). Results and
    states are untouched; the next run of a program compiles it again, with the compiler
    options (:mod:`lpjax.compiler`) as they are then. Call it between unrelated batches of
    runs in one process.
    """
    from . import calibrate, neighbours, solver, solver_nd
    sph_run = importlib.import_module("lpjax.sph.run")  # the module (lpjax.sph.run is also a function)

    for cached in (solver._chunk_fn, solver_nd._chunk_fn, sph_run._fns, neighbours._list_fn):
        cached.cache_clear()
    calibrate._COMPILED.clear()
    jax.clear_caches()
