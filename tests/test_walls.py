"""Solid walls (lpjax.walls): mirror ghosts and the closing wall face, against the 1D
reflection of a shock and the rest state they must keep."""
import numpy as np
import pytest

from lpjax import problems_nd, solver_nd
from lpjax.riemann_exact import ExactRiemannSolver, Side
from lpjax.walls import Walls


def test_walls_reject_bad_descriptions():
    with pytest.raises(ValueError, match="unit vectors"):
        Walls(((2.0, 0.0),), (0.0,))
    with pytest.raises(ValueError, match="axis-aligned"):
        Walls(((0.6, 0.8),), (0.0,))
    with pytest.raises(ValueError, match="one offset per normal"):
        Walls(((1.0, 0.0),), (0.0, 1.0))
    with pytest.raises(ValueError, match="unknown sides"):
        Walls.box((0, 0), (1, 1), sides=["x-", "top"])
    w = Walls.box((0, 0), (1, 2), sides=["x-", "y+"])
    assert bool(w.outside(np.array([-0.1, 1.0]))) and bool(w.outside(np.array([0.5, 2.1])))
    assert not bool(w.outside(np.array([0.5, 1.0])))


def test_gas_at_rest_in_a_closed_box_stays_at_rest():
    """The wall face closes each wall particle exactly, so a uniform pressure exerts no
    force on it. Under reference_pressure="zero" what moves is the closure residual of
    the rows behind it, a force P times O(1) of the area: the Mach number it makes scales
    with P / (rho c^2). Measured (docs/method_nd.md): 2.0e-3 for the ideal gas
    (P / rho c^2 = 0.71), 2.0e-5 with p_inf = 100 (7.1e-3). Under the default, P_ref is
    the uniform pressure itself (the flow is smooth and meets no vacuum), the residual
    carries no force, and the gas stays at rest to round-off."""
    mach = {}
    for p_inf in (0.0, 100.0):
        prob = problems_nd.gas_in_box(20, p_inf=p_inf)
        c = float(np.sqrt(1.4 * (1.0 + p_inf)))
        res = solver_nd.run(prob, 0.2 / c, reference_pressure="zero")
        assert res.conservation["mass_rel_drift"] == 0.0
        mach[p_inf] = float(np.abs(np.asarray(res.state.u)).max()) / c
        rest = solver_nd.run(prob, 0.2 / c)
        assert float(np.abs(np.asarray(rest.state.u)).max()) / c < 1e-13
        assert rest.conservation["mass_rel_drift"] == 0.0
    ratio = mach[0.0] / mach[100.0]
    assert 0.8 * 101.0 < ratio < 1.2 * 101.0, mach
    assert mach[100.0] < 5e-5, mach
    assert mach[0.0] > 1e-4, mach  # the residual's force, which the default takes away


def test_shock_reflects_off_a_wall_as_off_its_mirror_image():
    """Gas at u = -1 against the wall x = 0: the reflected shock and its post-shock state
    are the Riemann problem of the state against its mirror image (u = +1). Measured at
    n = 40 (docs/method_nd.md, "Solid walls"): post-shock density 2.6% low, the first
    column at |u| <= 0.011, the shock 1.4 spacings behind; behind the shock the gas keeps
    |u| up to 0.05 (0.14 in the rows along the channel walls), a known defect."""
    n, t = 40, 0.15
    prob = problems_nd.wall_reflection(n)
    res = solver_nd.run(prob, t)
    ex = ExactRiemannSolver(Side(1.0, 1.0, 3.0), Side(1.0, -1.0, 3.0), 1.4)
    x = np.asarray(res.state.x[:, 0])
    rho, ux = np.asarray(res.state.rho), np.asarray(res.state.u[:, 0])
    rho_star = float(ex.solution(np.array([1e-3]), t, 0.0)[0][0])
    xe = np.linspace(0.0, 0.45, 4001)
    x_shock = float(xe[np.argmax(ex.solution(xe, t, 0.0)[0] < 0.5 * (1.0 + rho_star))])
    star = (x > 0.05) & (x < x_shock - 0.05)
    assert abs(np.median(rho[star]) / rho_star - 1) < 0.03
    assert np.max(np.abs(ux[x < 1.0 / n])) < 0.02  # the wall stops the gas at it
    # the shock: where the density crosses halfway, within two spacings
    rows = (x > 0.0) & (x < 0.45)
    order = np.argsort(x[rows])
    xs, rs = x[rows][order], rho[rows][order]
    half = xs[np.argmax(rs < 0.5 * (1.0 + rho_star))]
    assert abs(half - x_shock) < 2.0 / n
