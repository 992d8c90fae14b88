"""GFD least-squares derivatives: exactness on polynomials, convergence, degenerate stencils,
and the vmapped operator against a plain per-particle loop."""
import jax.numpy as jnp
import numpy as np
import pytest

from lpjax import gfd


def _poly(d, dim):
    """A quadratic with known derivatives at 0: returns values and [grad, hess entries]."""
    rng = np.random.default_rng(dim)
    g = rng.normal(size=dim)
    H = rng.normal(size=(dim, dim))
    H = H + H.T
    vals = d @ g + 0.5 * np.einsum("ki,ij,kj->k", d, H, d)
    second = [H[a, a] for a in range(dim)] + [H[a, b] for a in range(dim) for b in range(a + 1, dim)]
    return vals, np.concatenate([g, second])


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_order2_fit_is_exact_for_quadratics(dim):
    rng = np.random.default_rng(0)
    k = gfd.n_unknowns(dim, 2) + 4
    d = rng.uniform(-1, 1, size=(k, dim)) * 0.1
    vals, theta = _poly(d, dim)
    C, ok = gfd.operator(jnp.asarray(d), jnp.ones(k, bool), 2)
    assert bool(ok)
    np.testing.assert_allclose(np.asarray(gfd.apply(C, jnp.asarray(vals))), theta, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_order1_gradient_is_exact_for_linear_fields(dim):
    rng = np.random.default_rng(1)
    d = rng.uniform(-1, 1, size=(dim + 3, dim))
    g = rng.normal(size=dim)
    C, ok = gfd.operator(jnp.asarray(d), jnp.ones(dim + 3, bool), 1)
    np.testing.assert_allclose(np.asarray(C @ jnp.asarray(d @ g)), g, rtol=1e-12)


def test_one_sided_second_order_convergence_1d():
    """The two-neighbour one-sided derivative of sin converges at second order."""
    errs = []
    hs = [0.1 / 2**i for i in range(5)]
    for h in hs:
        d = jnp.array([[-h], [-2 * h]])
        f = jnp.sin(0.3 + d[:, 0]) - np.sin(0.3)
        C, _ = gfd.operator(d, jnp.ones(2, bool), 2)
        errs.append(abs(float((C @ f)[0]) - np.cos(0.3)))
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 1.9 < order < 2.2


def test_masked_rows_are_ignored():
    rng = np.random.default_rng(2)
    d = rng.uniform(-1, 1, size=(8, 2))
    vals, theta = _poly(d, 2)
    mask = np.ones(8, bool)
    mask[[1, 6]] = False
    junk = vals.copy()
    junk[[1, 6]] = 1e6  # values in empty rows must not matter
    C, ok = gfd.operator(jnp.asarray(d), jnp.asarray(mask), 2)
    np.testing.assert_allclose(np.asarray(C @ jnp.asarray(junk)), theta, rtol=1e-9, atol=1e-9)


def test_rank_deficient_stencil_is_flagged_and_gives_no_nan():
    # collinear points in 2D cannot determine the y derivatives
    d = jnp.array([[0.1 * i, 0.0] for i in range(1, 7)])
    C, ok = gfd.operator(d, jnp.ones(6, bool), 2)
    assert not bool(ok)
    assert np.all(np.isfinite(np.asarray(C)))
    # too few rows for the unknowns: also flagged
    C, ok = gfd.operator(d[:3], jnp.array([True, True, False]), 2)
    assert not bool(ok)


def test_vmapped_operators_match_a_plain_loop():
    rng = np.random.default_rng(3)
    d = rng.uniform(-1, 1, size=(20, 9, 2))
    mask = rng.uniform(size=(20, 9)) > 0.15
    mask[:, :6] = True
    Cs, oks = gfd.operators(jnp.asarray(d), jnp.asarray(mask), 2)
    for i in range(20):
        C, ok = gfd.operator(jnp.asarray(d[i]), jnp.asarray(mask[i]), 2)
        np.testing.assert_allclose(np.asarray(Cs[i]), np.asarray(C), rtol=1e-12, atol=1e-12)
        assert bool(oks[i]) == bool(ok)


def test_bad_order_is_refused():
    with pytest.raises(ValueError, match="order must be 1 or 2"):
        gfd.operator(jnp.ones((3, 1)), jnp.ones(3, bool), 3)


@pytest.mark.parametrize("dim,order", [(1, 2), (2, 1), (2, 2), (3, 2)])
def test_operator_matches_numpy_weighted_lstsq(dim, order):
    """The hand-written QR path against numpy's least-squares solve (the slow exact twin)."""
    rng = np.random.default_rng(10 + dim)
    p = gfd.n_unknowns(dim, order)
    k = p + 5
    d = rng.uniform(-1, 1, size=(k, dim)) * 1e-2
    w = rng.uniform(0.2, 1.0, size=k)
    C, ok = gfd.operator(jnp.asarray(d), jnp.ones(k, bool), order, jnp.asarray(w))
    A = np.asarray(gfd.monomials(jnp.asarray(d), order))
    sw = np.sqrt(w)
    ref = np.linalg.pinv(A * sw[:, None]) * sw[None, :]
    assert bool(ok)
    np.testing.assert_allclose(np.asarray(C), ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max())


def test_small_qr_is_a_qr_factorisation():
    rng = np.random.default_rng(5)
    A = jnp.asarray(rng.normal(size=(12, 9)))
    Q, R = gfd.small_qr(A)
    np.testing.assert_allclose(np.asarray(Q @ R), np.asarray(A), atol=1e-12)
    np.testing.assert_allclose(np.asarray(Q.T @ Q), np.eye(9), atol=1e-12)
    assert np.allclose(np.tril(np.asarray(R), -1), 0)
