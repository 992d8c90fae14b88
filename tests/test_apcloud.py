"""AP-Cloud (lpjax.apcloud): GFD Laplacian, tree, deposition, Krylov/FFT solves, gradients,
Vlasov-Poisson. Small sizes (the whole file is meant to run in about a minute on 2 cores);
the larger studies are ``lpjax verify apcloud-*`` and experiments/apcloud_study.py."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lpjax.apcloud import cloud, deposit, laplacian, pic, poisson, problems, tree, vlasov
from lpjax.apcloud.verify import _order

GAUSS = problems.Gaussians(1.0, 0.3, [[0.05, 0.02]])


def _gauss_cloud(q, min_level, max_level, prob=GAUSS, lo=-2.0, size=4.0):
    dim = prob.dim
    grid = tree.charge_grid([lo] * dim, size, dim, max_level, density=lambda p: prob.rho(p, np))
    tr = tree.build([lo] * dim, size, dim, grid, q, min_level, max_level)
    return cloud.from_tree(tr), tr


@pytest.fixture(scope="module")
def small2d():
    return _gauss_cloud(1e-3, 3, 8)


@pytest.fixture(scope="module")
def small3d():
    return _gauss_cloud(1e-2, 2, 4, prob=problems.Plummer(1.0, 0.5))[0]


@jax.jit
def _free_solve_arrays(st, xb, xi, V, f):
    g = poisson.direct_sum(xb, xi, f * V)
    return poisson.solve(st, f, g, 1e-12, 5000)


def _free_solve(cl, prob):
    return _free_solve_arrays(cl.st, cl.boundary, cl.interior, cl.volume, prob.f(cl.interior))


# ------------------------------------------------------------------------------ tree
def test_tree_is_2to1_balanced_and_tiles_the_box(small2d):
    cl, tr = small2d
    assert tree.is_balanced(tr)
    assert len(set(tr.level.tolist())) >= 3          # it did adapt
    assert np.isclose(np.sum(tr.h ** 2), 16.0)       # leaves tile [-2, 2]^2
    # the finest leaves sit on the charge: the mean |x - c| of the finest level is smallest
    fine = tr.level == tr.level.max()
    coarse = tr.level == tr.level.min()
    c = GAUSS.c[0]
    assert np.linalg.norm(tr.centre[fine] - c, axis=1).mean() < np.linalg.norm(tr.centre[coarse] - c, axis=1).mean()
    # an unbalanced tree is detected: one coarse leaf next to level-3 leaves
    leaves = {(1, 0, 0), (1, 0, 1), (1, 1, 0)}
    leaves |= {(3, 4 + i, 4 + j) for i in range(4) for j in range(4)}
    bad = tree.make_tree([0, 0], 1.0, 2, leaves, 3)
    assert not tree.is_balanced(bad)
    good = tree.make_tree([0, 0], 1.0, 2, tree.balance(leaves, 2), 3)
    assert tree.is_balanced(good)


def test_octree_balanced_3d():
    pl = problems.Plummer(1.0, 0.4)
    grid = tree.charge_grid([-2] * 3, 4.0, 3, 5, density=lambda p: pl.rho(p, np))
    tr = tree.build([-2] * 3, 4.0, 3, grid, 1e-3, 1, 5)
    assert tree.is_balanced(tr) and len(set(tr.level.tolist())) >= 3
    assert np.isclose(np.sum(tr.h ** 3), 64.0)


# ------------------------------------------------------------------------------ GFD Laplacian
def _loop_operator(d, mask, dim):
    """Plain-loop numpy twin: weighted least squares by lstsq, one stencil."""
    d = d[mask]
    r2 = np.sum(d * d, axis=1)
    w = np.maximum((np.exp(-r2 / (0.49 * 2 * r2.mean())) - np.exp(-4)) / (1 - np.exp(-4)), 0)
    rows = []
    for off in d:
        row = list(off) + [0.5 * off[a] ** 2 for a in range(dim)]
        row += [off[a] * off[b] for a in range(dim) for b in range(a + 1, dim)]
        rows.append(row)
    A = np.array(rows)
    sw = np.sqrt(w)
    # C = argmin ||sqrt(W)(A C - I)||: solve column by column with lstsq
    C = np.linalg.lstsq(A * sw[:, None], np.diag(sw), rcond=None)[0]
    lap = C[dim:2 * dim].sum(axis=0)
    return lap


@pytest.mark.parametrize("dim", [2, 3])
def test_gfd_laplacian_matches_plain_loop_lstsq(dim, small2d, small3d):
    cl = small2d[0] if dim == 2 else small3d
    x = np.asarray(cl.x)
    nbr, mask, lap = (np.asarray(a) for a in (cl.st.nbr, cl.st.mask, cl.st.lap))
    for i in np.linspace(0, cl.n_int - 1, 25).astype(int):
        ref = _loop_operator(x[nbr[i]] - x[i], mask[i], dim)
        np.testing.assert_allclose(lap[i][mask[i]], ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max())
    # stencils are orthant balanced away from the box corners
    assert mask.shape[1] == laplacian.default_per_orthant(dim) * 2 ** dim


@pytest.mark.parametrize("dim", [2, 3])
def test_laplacian_exact_on_quadratics(dim, small2d, small3d):
    cl = small2d[0] if dim == 2 else small3d
    x = cl.x
    coef = jnp.arange(1.0, dim + 1.0)
    u = jnp.sum(coef * x ** 2, axis=1) + x[:, 0] * x[:, -1] + 3 * x[:, 0]
    Lu = laplacian.apply(cl.st.lap, cl.st.nbr, u)
    np.testing.assert_allclose(np.asarray(Lu), 2 * float(jnp.sum(coef)) + 0 * np.asarray(Lu), rtol=1e-9)


# ------------------------------------------------------------------------------ Poisson
def test_apcloud_gaussian_second_order():
    errs, ns = [], []
    for k in range(3):
        cl, _ = _gauss_cloud(1e-3 / 64.0 ** k, 3 + k, 8)
        u, (it, res) = _free_solve(cl, GAUSS)
        assert float(res) < 1e-11
        ex = GAUSS.phi(np.asarray(cl.interior))
        errs.append(np.max(np.abs(np.asarray(u) - ex)) / np.max(np.abs(ex)))
        ns.append(cl.n_int)
    order = _order(ns, errs, 2)
    assert order >= 1.6, (ns, errs, order)


def test_pic_sine_transform_solve_is_exact_for_the_discrete_problem():
    rng = np.random.default_rng(0)
    for dim, n in ((2, 12), (3, 6)):
        ms = pic.mesh([-1.0] * dim, 2.0, dim, n)
        u = jnp.asarray(rng.standard_normal((n + 1,) * dim))
        us = jax.jit(lambda f, g: pic.solve(ms, f, g))(pic.laplacian(u, ms.h), u)
        np.testing.assert_allclose(np.asarray(us), np.asarray(u), atol=1e-12)


def test_pic_gaussian_second_order():
    errs, ns = [], []
    for n in (16, 32, 64):
        ms = pic.mesh([-2.0, -2.0], 4.0, 2, n)
        f = GAUSS.f(ms.interior())
        u = jax.jit(lambda f: pic.solve(ms, f, pic.boundary_values("free", ms, f)))(f)
        ex = GAUSS.phi(np.asarray(ms.nodes().reshape(-1, 2))).reshape(u.shape)
        errs.append(np.max(np.abs(np.asarray(u) - ex)) / np.max(np.abs(ex)))
        ns.append((n - 1) ** 2)
    assert _order(ns, errs, 2) >= 1.8


def test_dirichlet_boundary_reproduces_harmonic_function(small2d):
    cl = small2d[0]
    def harm(p):
        return p[:, 0] ** 2 - p[:, 1] ** 2 + 0.5 * p[:, 0] * p[:, 1]
    g = poisson.boundary_values("dirichlet", cl.boundary, value=harm)
    u, _ = poisson.solve(cl.st, jnp.zeros(cl.n_int), g, 1e-13, 5000)
    np.testing.assert_allclose(np.asarray(u), np.asarray(harm(cl.interior)), atol=1e-9)


# ------------------------------------------------------------------------------ deposition
def test_deposition_conserves_charge_and_interpolation_is_quadratic_exact(small2d):
    cl = small2d[0]
    rng = np.random.default_rng(1)
    xp = jnp.asarray(rng.uniform(-1.9, 1.9, (3000, 2)))
    qp = jnp.asarray(rng.uniform(0.5, 1.5, 3000))
    Q = jax.jit(lambda x, q: deposit.deposit(cl, x, q))(xp, qp)
    np.testing.assert_allclose(float(jnp.sum(Q)), float(jnp.sum(qp)), rtol=1e-13)
    out = jnp.asarray([[5.0, 0.0]])
    assert float(jnp.sum(deposit.deposit(cl, out, 1.0))) == 0.0   # outside the box: nothing
    def uq(p):
        return 1 + p[:, 0] - 2 * p[:, 1] + p[:, 0] ** 2 + 0.3 * p[:, 0] * p[:, 1]
    val, grad = jax.jit(lambda u, x: deposit.interpolate(cl, u, x))(uq(cl.x), xp)
    np.testing.assert_allclose(np.asarray(val), np.asarray(uq(xp)), atol=1e-10)
    gx = 1 + 2 * xp[:, 0] + 0.3 * xp[:, 1]
    gy = -2 + 0.3 * xp[:, 0]
    np.testing.assert_allclose(np.asarray(grad), np.stack([gx, gy], 1), atol=1e-9)
    ms = pic.mesh([-2.0, -2.0], 4.0, 2, 32)
    np.testing.assert_allclose(float(jnp.sum(pic.deposit(ms, xp, qp))), float(jnp.sum(qp)), rtol=1e-13)


def test_deposited_density_is_exact_for_uniform_density(small2d):
    """Linear deposition: a leaf-uniform lattice of particles of a uniform density gives
    rho_i = rho on the leaves far from the box edge (first moment of the shares vanishes
    on each leaf and the shares sum to one)."""
    cl, tr = small2d
    m = 2 ** tr.max_level
    hf = 4.0 / m
    ax = -2 + hf * (np.arange(m) + 0.5)
    xp = jnp.asarray(np.stack(np.meshgrid(ax, ax, indexing="ij"), -1).reshape(-1, 2))
    Q = deposit.deposit(cl, xp, hf * hf)
    rho = np.asarray(deposit.density(cl, Q))
    inner = np.all(np.abs(np.asarray(cl.interior)) < 1.0, axis=1)
    np.testing.assert_allclose(rho[inner], 1.0, atol=1e-10)


# ------------------------------------------------------------------------------ gradients
def test_gradient_through_solve_matches_finite_differences(small2d):
    cl = small2d[0]
    probe = jnp.asarray([[0.3, -0.2], [-0.5, 0.4]])
    delta = jnp.asarray(np.random.default_rng(2).uniform(-1, 1, (cl.n_int, 2)))

    def J(params):
        s, eps = params
        g = problems.Gaussians(1.0, 1.0, [[0.05, 0.02]])
        xi = cl.interior + eps * 1e-2 * jnp.asarray(tree_h(cl))[:, None] * delta
        x_all = jnp.concatenate([xi, cl.boundary])
        st = laplacian.stencils(x_all, cl.st.nbr, cl.st.mask)
        r2 = jnp.sum((xi - g.c[0]) ** 2, axis=1)
        f = -jnp.exp(-r2 / (2 * s * s)) / (2 * jnp.pi * s * s)
        gb = poisson.direct_sum(cl.boundary, xi, f * cl.volume)
        u, _ = poisson.solve(st, f, gb, 1e-13, 5000)
        c2 = cl._replace(x=x_all, st=st)
        val, _ = deposit.interpolate(c2, jnp.concatenate([u, gb]), probe)
        return jnp.sum(val * jnp.asarray([1.0, 0.7]))

    p0 = jnp.asarray([0.3, 0.0])
    gr = np.asarray(jax.jit(jax.grad(J))(p0))
    J = jax.jit(J)
    for i, h in enumerate((1e-5, 1e-4)):
        e = np.zeros(2)
        e[i] = h
        fd = (float(J(p0 + e)) - float(J(p0 - e))) / (2 * h)
        np.testing.assert_allclose(gr[i], fd, rtol=1e-5, atol=1e-9)


def tree_h(cl):
    return np.asarray(cl.volume) ** 0.5


def test_gradient_through_pic_matches_finite_differences():
    ms = pic.mesh([-2.0, -2.0], 4.0, 2, 24)
    x = ms.interior()

    def J(s):
        f = -jnp.exp(-jnp.sum(x ** 2, axis=-1) / (2 * s * s)) / (2 * jnp.pi * s * s)
        u = pic.solve(ms, f, pic.boundary_values("free", ms, f))
        return u[12, 12] + 0.5 * u[5, 17]

    g = float(jax.jit(jax.grad(J))(0.4))
    J = jax.jit(J)
    fd = (float(J(0.4 + 1e-5)) - float(J(0.4 - 1e-5))) / 2e-5
    np.testing.assert_allclose(g, fd, rtol=1e-6)


# ------------------------------------------------------------------------------ Vlasov
def test_isothermal_cylinder_stays_in_equilibrium():
    cyl = problems.IsothermalCylinder(1.0, 1.0)
    x, v = cyl.sample(4000, np.random.default_rng(3))
    m = cyl.M * 0.99 / 4000
    cl, _ = cloud.adaptive([-32.0, -32.0], 64.0, 2, m, min_level=3, max_level=8, x=x, charge=m)
    field = vlasov.apcloud_field(cl, m)
    s, h = jax.jit(lambda s0: vlasov.run(s0, m, field, 0.05, 60))(vlasov.State(jnp.asarray(x), jnp.asarray(v)))
    radii = np.asarray(h["radii"])
    # half-mass and 90 % radii kept to 5 % over 3 dynamical times (the 10 % radius holds only
    # 400 of the 4000 particles: sampling noise; the verify case runs 20000 for 20 times)
    assert np.max(np.abs(radii[:, 1:] / radii[0, 1:] - 1)) < 0.05
    vir = 2 * np.asarray(h["K"]) / -np.asarray(h["virial"])
    assert np.max(np.abs(vir - 1)) < 0.05
    # the sampled half-mass and 90 % radii match the exact ones of the truncated profile
    np.testing.assert_allclose(radii[0, 1:], cyl.mass_radius(np.array([0.5, 0.9]) * 0.99), rtol=0.03)


# ------------------------------------------------------------------------------ bad input
def test_bad_input_fails_clearly(small2d):
    cl = small2d[0]
    with pytest.raises(ValueError, match="n >= 2"):
        pic.mesh([0, 0], 1.0, 2, -4)
    with pytest.raises(ValueError, match="unknown boundary 'periodic'"):
        poisson.boundary_values("periodic", cl.boundary)
    with pytest.raises(ValueError, match="unknown boundary"):
        pic.boundary_values("neumann", pic.mesh([0, 0], 1.0, 2, 8))
    with pytest.raises(ValueError, match="min_level <= max_level"):
        tree.build([0, 0], 1.0, 2, np.zeros((4, 4)), 1.0, 3, 2)
    with pytest.raises(ValueError, match="positive"):
        tree.build([0, 0], 1.0, 2, np.zeros((4, 4)), -1.0, 1, 2)
    with pytest.raises(ValueError, match="dimension must be 2 or 3"):
        tree.build([0], 1.0, 1, np.zeros(4), 1.0, 1, 2)
    with pytest.raises(ValueError, match="degenerate stencil"):
        laplacian.select_neighbours(np.zeros((4, 2)), 1)
    # collinear nodes: a quadratic 2D fit is rank deficient
    xs = np.stack([np.linspace(0, 1, 30), np.zeros(30)], 1)
    nbr, mask = laplacian.select_neighbours(xs, 30)
    with pytest.raises(ValueError, match="degenerate stencil"):
        laplacian.check(laplacian.stencils(jnp.asarray(xs), nbr, mask))
    with pytest.raises(ValueError, match="widths must be positive"):
        problems.Gaussians(1.0, -0.1, [[0, 0]])
