"""The measures of a blast's front that `lpjax verify sedov` reports
(lpjax.verify_nd.sedov_fronts, sedov_half_height_radius), checked on particles that carry
the exact self-similar density (lpjax.exact_nd.sedov_profile): an exact front must be
found where it is, and a front of known shape must be read back."""

import numpy as np
import pytest

from lpjax import exact_nd, verify_nd

T, R = 0.5, float(exact_nd.sedov_shock_radius(0.5, 1.0, 1.0, 1.4, 2))


def _lattice(n=121, half=1.2):
    h = 2 * half / n
    k = (np.arange(n) + 0.5) * h - half
    x = np.stack(np.meshgrid(k, k, indexing="ij"), -1).reshape(-1, 2)
    return x, h


def test_the_exact_front_is_found_at_the_self_similar_radius_in_every_sector():
    x, h = _lattice()
    r = np.hypot(x[:, 0], x[:, 1])
    rho = exact_nd.sedov_profile(r, T, 1.0, 1.0, 1.4, 2)[0]
    fronts = verify_nd.sedov_fronts(x, rho)
    assert np.all(np.isfinite(fronts))
    # the outermost particles denser than 2 lie within 0.1 R behind the shock and inside it
    assert np.all(fronts <= R) and np.all(fronts >= R - 0.1 * R)
    # the annulus-averaged profile's half height is within one annulus of the shock
    assert abs(verify_nd.sedov_half_height_radius(r, rho, h) - R) < h


def test_a_front_of_known_shape_is_read_back_per_sector():
    # a front at R (1 + 0.1 cos 4 theta): out along the axes, in along the diagonals
    x, h = _lattice(241)
    r, th = np.hypot(x[:, 0], x[:, 1]), np.arctan2(x[:, 1], x[:, 0])
    shape = 1 + 0.1 * np.cos(4 * th)
    rho = exact_nd.sedov_profile(r / shape, T, 1.0, 1.0, 1.4, 2)[0]
    fronts = verify_nd.sedov_fronts(x, rho) / R
    # the outermost dense particles of a sector sit where its front is farthest
    th_s = np.arange(24)[:, None] * 2 * np.pi / 24 + np.linspace(-np.pi / 24, np.pi / 24, 31)[None, :]
    np.testing.assert_allclose(fronts, np.max(1 + 0.1 * np.cos(4 * th_s), axis=1), atol=0.02)
    # farthest on the axes (sectors 0, 6, 12, 18), nearest on the diagonals (3, 9, 15, 21)
    assert set(np.argsort(fronts)[-4:]) == {0, 6, 12, 18}
    assert set(np.argsort(fronts)[:4]) == {3, 9, 15, 21}


def test_an_empty_sector_has_no_front():
    x, _ = _lattice(61)
    rho = np.where(x[:, 1] > 0, 3.0, 1.0)  # dense only in the upper half-plane
    fronts = verify_nd.sedov_fronts(x, rho)
    # sectors 1 to 11 lie in it; 0 and 12 straddle its edge; 13 to 23 lie below
    assert np.all(np.isfinite(fronts[:13])) and np.all(np.isnan(fronts[13:]))
    with pytest.raises(ValueError, match="no front"):
        verify_nd.sedov_half_height_radius(np.hypot(*x.T), np.ones(len(x)), 0.1)


def test_the_energy_beyond_the_shock_and_the_volume_over_the_box_are_read_back():
    # the exact blast on a lattice filling a periodic box: no energy beyond 1.05 R, and
    # the particles' volumes m V = h^2 fill the box; then one particle beyond the shock
    # is given as much energy as all the others hold, and ten times its volume
    from types import SimpleNamespace

    x, h = _lattice(120)  # no particle at the centre, where the exact density is 0
    r = np.hypot(x[:, 0], x[:, 1])
    rho, u_r, p = exact_nd.sedov_profile(r, T, 1.0, 1.0, 1.4, 2)
    u = u_r[:, None] * x / np.where(r > 0, r, 1.0)[:, None]
    st = SimpleNamespace(x=x + 1.2, rho=rho, u=u, P=p, m=rho * h * h)
    m = verify_nd.sedov_measures(st, T, 2, h, box_volume=2.4 ** 2)
    assert m["energy_share_beyond"] == 0.0
    assert m["volume_over_box"] == pytest.approx(1.0, rel=1e-12)
    assert m["l1_density_exact"] < 1e-14 and m["thrown_ahead"] == 0  # x + 1.2 - 1.2: round-off
    k = np.argmax(r)  # a box corner, far beyond R, where the exact gas holds no energy
    e_sum = np.sum(st.m * (p / rho / 0.4 + 0.5 * np.sum(u * u, axis=1)))
    rho_k, P_k = rho.copy(), p.copy()
    rho_k[k] = rho[k] / 10  # ten times its volume
    P_k[k] = 0.4 * e_sum * rho_k[k] / st.m[k]  # m P V / (gamma - 1) = e_sum
    st = SimpleNamespace(x=st.x, rho=rho_k, u=u, P=P_k, m=st.m)
    m = verify_nd.sedov_measures(st, T, 2, h, box_volume=2.4 ** 2)
    assert m["energy_share_beyond"] == pytest.approx(0.5, rel=1e-12)
    assert m["volume_over_box"] == pytest.approx(1.0 + 9 * h * h / 2.4 ** 2, rel=1e-12)
