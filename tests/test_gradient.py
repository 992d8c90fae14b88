"""jax.grad through a whole LP rollout matches central finite differences."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import lpjax
from lpjax.solver import rollout

N, T_END = 100, 0.1


def _problem(gamma, ratio):
    # Sod-like tube; the left pressure is ratio * the right one (0.1).
    return lpjax.riemann_problem((1.0, 0.0, 0.1 * ratio), (0.125, 0.0, 0.1), gamma=gamma, n=N)


@pytest.mark.parametrize("scheme,order,limiter", [("conservative", 2, "extremum"),
                                                  ("conservative", 1, "extremum")])
def test_grad_right_half_momentum_matches_finite_differences(scheme, order, limiter):
    g0, r0 = 1.4, 10.0
    fwd = lpjax.run(_problem(g0, r0), T_END, scheme=scheme, order=order, limiter=limiter)
    n_steps = fwd.steps + 5  # extra steps are no-ops once t_end is reached

    def momentum_right(params):
        p = _problem(params[0], params[1])
        s = rollout(p.state, p.eos, p.boundary, T_END, n_steps, scheme=scheme, order=order,
                    limiter=limiter)
        right = jnp.arange(N) >= N // 2
        return jnp.sum(jnp.where(right, s.m * s.u, 0.0))

    f = jax.jit(momentum_right)
    x0 = jnp.array([g0, r0])
    grad = np.asarray(jax.grad(momentum_right)(x0))
    # the rollout reproduces the forward run
    np.testing.assert_allclose(float(f(x0)), float(np.sum((fwd.m * fwd.u)[N // 2:])), rtol=1e-12)
    fd = []
    for i, h in enumerate((1e-5, 1e-4)):
        e = np.zeros(2)
        e[i] = h
        fd.append((float(f(x0 + e)) - float(f(x0 - e))) / (2 * h))
    assert np.all(np.isfinite(grad))
    np.testing.assert_allclose(grad, fd, rtol=1e-4)
    assert abs(grad[0]) > 1e-3 and abs(grad[1]) > 1e-3  # both sensitivities are real


def test_pressure_form_gradient_is_finite():
    """The published pressure form is oscillatory at a shock: its limiter switches and
    min/max choices flip under a finite-difference step, so FD is no reference there
    (measured: 0.5% apart). Its gradient must still be finite (no NaN from the limiter's
    divisions of underflowing slopes, see lpjax.limiter.blend_factor)."""
    fwd = lpjax.run(_problem(1.4, 10.0), T_END, scheme="pressure")

    def momentum(params):
        p = _problem(params[0], params[1])
        s = rollout(p.state, p.eos, p.boundary, T_END, fwd.steps, scheme="pressure")
        return jnp.sum(s.m * s.u * (jnp.arange(N) >= N // 2))

    g = np.asarray(jax.grad(momentum)(jnp.array([1.4, 10.0])))
    assert np.all(np.isfinite(g)) and np.all(g != 0)
