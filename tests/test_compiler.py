"""lpjax's XLA compiler options (lpjax.compiler): they reach the compiled programs, they
can be switched off, and they change results by round-off only."""
import jax
import jax.numpy as jnp
import numpy as np

import lpjax
from lpjax import compiler


def _reduction(x):
    return jnp.sum(x * x, axis=-1) + 1.0


def test_options_reach_the_program_and_can_be_cleared():
    assert jax.default_backend() == "cpu"
    assert compiler.options() == compiler.CPU_OPTIONS
    x = jnp.ones((64, 8, 2))
    text = compiler.jit(_reduction).lower(x).compile().as_text()
    assert "ynn" not in text  # no YNNPACK fusion in lpjax's program
    saved = dict(compiler.CPU_OPTIONS)
    try:
        compiler.CPU_OPTIONS.clear()
        assert compiler.options() is None  # XLA's defaults
    finally:
        compiler.CPU_OPTIONS.update(saved)
    assert compiler.options() == saved


def test_options_change_a_run_by_round_off_only():
    """1D Sod, second order, with lpjax's options and with XLA's defaults: the same steps
    and the same fields to round-off."""
    prob = lpjax.riemann_problem((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), gamma=1.4, n=200, x0=0.5,
                                 domain=(0.0, 1.0), boundary=("wall", "wall"), precision="float64")
    ours = lpjax.run(prob, 0.1, order=2)
    saved = dict(compiler.CPU_OPTIONS)
    try:
        compiler.CPU_OPTIONS.clear()
        lpjax.clear_caches()
        defaults = lpjax.run(prob, 0.1, order=2)
    finally:
        compiler.CPU_OPTIONS.update(saved)
        lpjax.clear_caches()
    assert ours.steps == defaults.steps
    for f in ("x", "rho", "u", "P"):
        np.testing.assert_allclose(getattr(ours, f), getattr(defaults, f), rtol=1e-11, atol=1e-13, err_msg=f)


def test_llvm_optimisation_level_changes_a_run_by_round_off_only():
    """The suite compiles at LLVM's level 0 (tests/conftest.py). A 2D LP run, second order,
    compiled at level 0 and at XLA's default level 2 takes the same steps to the same
    fields, to round-off (measured: after 10 steps x, V and P differ by at most 1.4e-15
    relative, u by 6e-16: XLA's CPU backend does not reassociate floating point, and
    presumably the contraction into fused multiply-adds differs), so what the suite checks is what
    users run."""
    from lpjax import problems_nd, solver_nd

    prob = problems_nd.acoustic_wave_2d(16)
    runs = {}
    for level in (0, 2):
        with compiler.override(xla_backend_optimization_level=level):
            runs[level] = solver_nd.run(prob, 0.2, order=2)
    assert compiler.CPU_OPTIONS == {"xla_cpu_experimental_ynn_fusion_type": ""}  # restored
    assert runs[0].steps == runs[2].steps > 5
    for f in ("x", "V", "u", "P"):
        np.testing.assert_allclose(np.asarray(getattr(runs[0].state, f)), np.asarray(getattr(runs[2].state, f)),
                                   rtol=1e-11, atol=1e-13, err_msg=f)
