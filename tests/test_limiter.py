import jax.numpy as jnp
import numpy as np

from lpjax.limiter import blend_factor, phi_factor, smooth_curvature, van_leer_slope


def test_lp_blend_of_the_central_slope_is_van_leer():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=200), rng.normal(size=200)
    vl = np.where(a * b > 0, 2 * a * b / (a + b), 0.0)
    np.testing.assert_allclose(np.asarray(van_leer_slope(jnp.asarray(a), jnp.asarray(b))), vl,
                               rtol=1e-12, atol=1e-14)


def test_blend_factor_limits_extrema_and_keeps_equal_slopes():
    a = jnp.array([1.0, 1.0, 1.0, 0.0, 2.0])
    b = jnp.array([1.0, -1.0, 0.0, 1.0, 1.0])
    phi = np.asarray(blend_factor(a, b))
    np.testing.assert_allclose(phi, [1.0, 0.0, 0.0, 0.0, 2 * 0.8 / 1.8], rtol=1e-12)
    assert np.all((phi >= 0) & (phi <= 1))


def test_smooth_extremum_is_relaxed_but_a_step_is_not():
    x = jnp.linspace(0, 1, 41)
    for f, expect in ((jnp.sin(2 * jnp.pi * x), True), (jnp.where(x < 0.5, 1.0, 0.0), False)):
        a = ((f[1:-1] - f[:-2]) / (x[1:-1] - x[:-2]))[:, None]
        b = ((f[2:] - f[1:-1]) / (x[2:] - x[1:-1]))[:, None]
        s = np.asarray(smooth_curvature(x, a, b))[:, 0]
        i_ext = 10 - 1 if expect else 19  # index of the extremum / the jump in inner numbering
        assert bool(s[i_ext]) == expect
        phi = np.asarray(phi_factor(x, a, b, "extremum"))[:, 0]
        assert (phi[i_ext] == 1.0) == expect
