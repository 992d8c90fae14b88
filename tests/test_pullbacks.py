"""The hand-written pullbacks of lpjax.geometry (the cone fits and the closure's Jacobi
loop) against their slow exact twins: reverse mode of the plain formulas, and central
finite differences of the primal."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lpjax import geometry, problems_nd
from lpjax.pairs import all_pairs, search_radius


def _cloud(dim, n, seed=0):
    """A lattice jittered by 20% of its spacing with a free edge (not periodic), so that
    edge particles have empty cones; one particle is moved far away (isolated: all its
    fits degenerate)."""
    rng = np.random.default_rng(seed)
    x, h = problems_nd.lattice((n,) * dim, (0,) * dim, (1,) * dim)
    x = x + 0.2 * h[0] * rng.uniform(-1, 1, x.shape)
    x[0] = -5.0
    vol = jnp.full(len(x), h.prod())
    return jnp.asarray(x), search_radius(vol, dim), rng


def _plain_cone_fit(w, d, f, j, axis):
    return geometry._cone_fit(w, d, f[j] - f[:, None, :], axis)[0]


def _fast_cone_fit(w, d, f, j, axis):
    return geometry.cone_fit(w, d, f[j] - f[:, None, :], axis)[0]


@pytest.mark.parametrize("dim", [2, 3])
def test_cone_fit_pullback_is_reverse_mode_of_the_fit(dim):
    x, r, rng = _cloud(dim, 8 if dim == 2 else 5)
    p = all_pairs(x, r)
    f = jnp.asarray(rng.normal(size=(x.shape[0], 3)))
    degenerate = 0
    for axis in range(dim):
        for side in (-1, 1):
            w = jnp.where(geometry.cone_mask(p, axis, side), p.w, 0.0)
            D, ok = geometry.cone_fit(w, p.d, geometry.field_differences(p, f), axis)
            np.testing.assert_array_equal(np.asarray(D), np.asarray(_plain_cone_fit(w, p.d, f, p.j, axis)))
            degenerate += int(np.sum(~np.asarray(ok)))
            ct = jnp.asarray(rng.normal(size=D.shape))
            slow = jax.vjp(lambda *a: _plain_cone_fit(*a, p.j, axis), w, p.d, f)[1](ct)
            fast = jax.vjp(lambda *a: _fast_cone_fit(*a, p.j, axis), w, p.d, f)[1](ct)
            for name, s, q in zip(("w", "d", "f"), slow, fast):
                np.testing.assert_allclose(np.asarray(q), np.asarray(s), rtol=1e-9,
                                           atol=1e-9 * float(jnp.max(jnp.abs(s))), err_msg=name)
            D_bad = np.asarray(D)[~np.asarray(ok)]
            assert np.all(D_bad == 0.0)
    assert degenerate >= 2 * dim  # the isolated particle's fits (and edge ones) took the ok = False path


def test_cone_fit_pullback_matches_central_differences():
    """Directional derivative <ct, dD> along a random (w, d, f) direction: the pullback's
    <bar, direction> against a central difference of the primal (step 1e-6)."""
    x, r, rng = _cloud(2, 7, seed=1)
    p = all_pairs(x, r)
    f = jnp.asarray(rng.normal(size=(x.shape[0], 2)))
    w = jnp.where(geometry.cone_mask(p, 1, +1), p.w, 0.0)
    ct = jnp.asarray(rng.normal(size=f.shape))
    dirs = [jnp.where(w > 0, jnp.asarray(rng.normal(size=w.shape)), 0.0),
            jnp.where(p.mask[..., None], jnp.asarray(rng.normal(size=p.d.shape)), 0.0) * 0.1,
            jnp.asarray(rng.normal(size=f.shape))]
    bars = jax.vjp(lambda *a: _fast_cone_fit(*a, p.j, 1), w, p.d, f)[1](ct)

    def J(eps):
        a = [v + eps * dv for v, dv in zip((w, p.d, f), dirs)]
        return float(jnp.sum(ct * _fast_cone_fit(*a, p.j, 1)))

    eps = 1e-6
    fd = (J(eps) - J(-eps)) / (2 * eps)
    adj = sum(float(jnp.sum(b * dv)) for b, dv in zip(bars, dirs))
    assert abs(adj - fd) <= 1e-6 * abs(fd)


def _plain_jacobi(w, Sinv, b, j, iters):
    return jax.lax.fori_loop(0, iters, lambda _, lam: Sinv * (b + jnp.sum(w * lam[j], axis=1)), jnp.zeros_like(b))


@pytest.mark.parametrize("dim", [2, 3])
def test_jacobi_pullback_is_reverse_mode_of_the_loop(dim):
    x, r, rng = _cloud(dim, 9 if dim == 2 else 5, seed=2)
    p = all_pairs(x, r)
    w = jnp.where(p.mask, p.w, 0.0)
    S = jnp.sum(w, axis=1)
    fixed = jnp.asarray(rng.uniform(size=S.shape) < 0.2) | (S == 0)  # Sinv = 0 there, as in close
    Sinv = jnp.where(fixed, 0.0, 1.0 / jnp.where(S > 0, S, 1.0))
    b = jnp.where(fixed, 0.0, jnp.asarray(rng.normal(size=S.shape)))
    lam = geometry.jacobi(w, Sinv, b, p.j, 20)
    np.testing.assert_array_equal(np.asarray(lam), np.asarray(_plain_jacobi(w, Sinv, b, p.j, 20)))
    ct = jnp.asarray(rng.normal(size=S.shape))
    slow = jax.vjp(lambda *a: _plain_jacobi(*a, p.j, 20), w, Sinv, b)[1](ct)
    fast = jax.vjp(lambda *a: geometry.jacobi(*a, p.j, 20), w, Sinv, b)[1](ct)
    for name, s, q in zip(("w", "Sinv", "b"), slow, fast):
        np.testing.assert_allclose(np.asarray(q), np.asarray(s), rtol=1e-10,
                                   atol=1e-12 * float(jnp.max(jnp.abs(s))), err_msg=name)


def test_jacobi_pullback_matches_central_differences():
    """<ct, d lam> along a random (w, Sinv, b) direction: the pullback against a central
    difference of the primal (step 1e-6)."""
    x, r, rng = _cloud(2, 8, seed=3)
    p = all_pairs(x, r)
    w = jnp.where(p.mask, p.w, 0.0)
    S = jnp.sum(w, axis=1)
    Sinv = jnp.where(S > 0, 1.0 / jnp.where(S > 0, S, 1.0), 0.0)
    b = jnp.asarray(rng.normal(size=S.shape))
    ct = jnp.asarray(rng.normal(size=S.shape))
    dirs = [jnp.where(w > 0, jnp.asarray(rng.normal(size=w.shape)), 0.0) * 0.1,
            jnp.asarray(rng.normal(size=S.shape)) * 0.1 * Sinv, jnp.asarray(rng.normal(size=S.shape))]
    bars = jax.vjp(lambda *a: geometry.jacobi(*a, p.j, 20), w, Sinv, b)[1](ct)

    def J(eps):
        a = [v + eps * dv for v, dv in zip((w, Sinv, b), dirs)]
        return float(jnp.sum(ct * geometry.jacobi(*a, p.j, 20)))

    eps = 1e-6
    fd = (J(eps) - J(-eps)) / (2 * eps)
    adj = sum(float(jnp.sum(bar * dv)) for bar, dv in zip(bars, dirs))
    assert abs(adj - fd) <= 1e-6 * abs(fd)


@pytest.mark.parametrize("dim,periodic", [(2, False), (2, True), (3, False)])
def test_cell_list_pairs_are_symmetric_so_the_closure_pullback_may_gather(dim, periodic):
    """The closure's pullback takes W^T as a gather over each particle's own partners
    (geometry.jacobi), which is exact when the pair set is symmetric: j is a pair of i
    exactly when i is a pair of j, with the same weight. The step's pairs (compacted from
    a cell list, radii following unequal volumes, minimum image in a periodic box) are,
    slot for slot; and on them the pullback equals reverse mode of the plain loop, whose
    transpose is the scatter-add."""
    from lpjax import neighbours
    from lpjax.pairs import STEP_SLACK, compact

    n = 16 if dim == 2 else 6  # a periodic box at least three cells wide
    rng = np.random.default_rng(4)
    x, h = problems_nd.lattice((n,) * dim, (0,) * dim, (1,) * dim)
    x = jnp.asarray(np.mod(x + 0.2 * h[0] * rng.uniform(-1, 1, x.shape), 1.0))
    vol = jnp.asarray(h.prod() * rng.uniform(0.6, 1.6, len(x)))
    box = (1.0,) * dim if periodic else None
    r = search_radius(vol, dim, box=box) * STEP_SLACK
    ns = neighbours.allocate(x, r, box=1.0 if periodic else None, periodic=periodic)
    p = compact(x, r, neighbours.candidates(ns), 96, box)
    assert int(jnp.max(p.count)) <= 96
    j, m, w = np.asarray(p.j), np.asarray(p.mask), np.asarray(jnp.where(p.mask, p.w, 0.0))
    assert m.sum() > 8 * len(x)
    for i, k in zip(*np.nonzero(m)):
        back = np.nonzero(m[j[i, k]] & (j[j[i, k]] == i))[0]
        assert len(back) == 1, f"pair ({i}, {j[i, k]}) is not in {j[i, k]}'s row once"
        assert w[j[i, k], back[0]] == w[i, k]
    S = w.sum(axis=1)
    Sinv = jnp.asarray(np.where(rng.uniform(size=S.shape) < 0.15, 0.0, 1.0 / S))
    b = jnp.asarray(rng.normal(size=S.shape)) * (Sinv > 0)
    ct = jnp.asarray(rng.normal(size=S.shape))
    w = jnp.asarray(w)
    slow = jax.vjp(lambda *a: _plain_jacobi(*a, p.j, 20), w, Sinv, b)[1](ct)
    fast = jax.vjp(lambda *a: geometry.jacobi(*a, p.j, 20), w, Sinv, b)[1](ct)
    for name, s, q in zip(("w", "Sinv", "b"), slow, fast):
        np.testing.assert_allclose(np.asarray(q), np.asarray(s), rtol=1e-10,
                                   atol=1e-12 * float(jnp.max(jnp.abs(s))), err_msg=name)
