"""The pair sums of lpjax.geometry (the fit matrices G_i, the linear GFD gradient, the
one-sided cone fits) against their slow exact twin: a plain loop over the particles and
their pairs in numpy. In 2D they are written as products and sums component by component,
in 3D as einsums (geometry.by_components); both are checked here."""
import jax.numpy as jnp
import numpy as np
import pytest

from lpjax import geometry, problems_nd
from lpjax.pairs import all_pairs, search_radius


def _cloud(dim, n, seed=0):
    """A lattice jittered by 20% of its spacing with free edges (edge particles have empty
    cones), its pairs, and random fields."""
    rng = np.random.default_rng(seed)
    x, h = problems_nd.lattice((n,) * dim, (0,) * dim, (1,) * dim)
    x = x + 0.2 * h[0] * rng.uniform(-1, 1, x.shape)
    vol = jnp.full(len(x), h.prod())
    p = all_pairs(jnp.asarray(x), search_radius(vol, dim))
    return p, vol, rng


def _rows(p, i):
    """Particle i's pairs: (weights, offsets, partners) as numpy arrays."""
    m = np.asarray(p.mask[i])
    return np.asarray(p.w[i])[m], np.asarray(p.d[i])[m], np.asarray(p.j[i])[m]


@pytest.mark.parametrize("dim", [2, 3])
def test_moments_and_gradient_match_a_plain_loop(dim):
    p, vol, rng = _cloud(dim, 7 if dim == 2 else 4)
    f = rng.normal(size=(p.j.shape[0], 2))
    G = np.asarray(geometry.moments(p.w, p.d))
    geo = geometry.build(p, vol, search_radius(vol, dim), surfaces=False)
    g = np.asarray(geometry.gradient(p, geo, jnp.asarray(f)))
    g1 = np.asarray(geometry.gradient(p, geo, jnp.asarray(f[:, 1])))
    for i in range(p.j.shape[0]):
        w, d, j = _rows(p, i)
        Gi = np.einsum("k,ka,kb->ab", w, d, d)
        np.testing.assert_allclose(G[i], Gi, rtol=1e-13, atol=1e-15)
        gi = np.linalg.solve(Gi, np.einsum("k,ka,kf->af", w, d, f[j] - f[i]))
        np.testing.assert_allclose(g[i], gi, rtol=1e-10, atol=1e-10 * np.abs(gi).max())
        np.testing.assert_allclose(g1[i], gi[:, 1], rtol=1e-10, atol=1e-10 * np.abs(gi).max())


@pytest.mark.parametrize("dim", [2, 3])
def test_cone_fits_match_a_plain_loop(dim):
    p, _, rng = _cloud(dim, 7 if dim == 2 else 4, seed=1)
    f = rng.normal(size=(p.j.shape[0], 3))
    df = geometry.field_differences(p, jnp.asarray(f))
    empty = 0
    for axis in range(dim):
        for side in (-1, 1):
            cone = np.asarray(geometry.cone_mask(p, axis, side))
            D, ok = geometry.cone_fit(jnp.where(cone, p.w, 0.0), p.d, df, axis)
            D, ok = np.asarray(D), np.asarray(ok)
            for i in range(p.j.shape[0]):
                w, d, j = _rows(p, i)
                c = cone[i][np.asarray(p.mask[i])]
                Gi = np.einsum("k,ka,kb->ab", w[c], d[c], d[c])
                well = np.linalg.det(Gi) > geometry.COND_TOL * (np.trace(Gi) / dim) ** dim and np.trace(Gi) > 0
                assert ok[i] == well, (axis, side, i)
                if not well:
                    empty += 1
                    assert np.all(D[i] == 0.0)
                    continue
                Di = np.linalg.solve(Gi, np.einsum("k,ka,kf->af", w[c], d[c], f[j[c]] - f[i]))[axis]
                np.testing.assert_allclose(D[i], Di, rtol=1e-10, atol=1e-10 * np.abs(Di).max())
    assert empty > 0  # the free edges' outward cones took the ill-conditioned path
