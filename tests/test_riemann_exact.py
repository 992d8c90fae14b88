"""Tests of the exact Riemann solver (lpjax.riemann_exact) against Toro ch. 4."""

import math

import numpy as np
import pytest

from lpjax.riemann_exact import ExactRiemannSolver, Side, solve


# ---------------------------------------------------------------------------
# helpers: conserved variables and fluxes for a stiffened gas
# ---------------------------------------------------------------------------
def conserved(rho, u, p, gamma, p_inf=0.0):
    e = (p + gamma * p_inf) / ((gamma - 1.0) * rho)  # specific internal energy
    E = rho * (e + 0.5 * u * u)
    return np.array([rho, rho * u, E])


def flux(rho, u, p, gamma, p_inf=0.0):
    U = conserved(rho, u, p, gamma, p_inf)
    return np.array([rho * u, rho * u * u + p, u * (U[2] + p)])


def assert_rankine_hugoniot(pre, post, S, gamma, p_inf=0.0, rtol=1e-10):
    """F(U_pre) - S U_pre == F(U_post) - S U_post (mass, momentum, energy)."""
    Ua, Ub = conserved(*pre, gamma, p_inf), conserved(*post, gamma, p_inf)
    Ga = flux(*pre, gamma, p_inf) - S * Ua
    Gb = flux(*post, gamma, p_inf) - S * Ub
    scale = np.maximum.reduce([np.abs(flux(*pre, gamma, p_inf)), np.abs(flux(*post, gamma, p_inf)),
                               np.abs(S * Ua), np.abs(S * Ub)])
    np.testing.assert_array_less(np.abs(Ga - Gb), rtol * scale + 1e-300)
    # the jump is genuine (not a trivial identity of equal states)
    assert abs(post[0] - pre[0]) > 1e-6 * pre[0]


def entropy(rho, p, gamma, p_inf=0.0):
    return (p + p_inf) / rho**gamma


# ---------------------------------------------------------------------------
# Toro Table 4.2 (star pressure / velocity) and star densities (Toro sec. 4.3.3)
# ---------------------------------------------------------------------------
TORO = {
    # name: (left, right, p*, u*, rho*L, rho*R, left wave, right wave)
    "test1": ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.30313, 0.92745, 0.42632, 0.26557, "rar", "shock"),
    "test2": ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 0.00189, 0.0, 0.02185, 0.02185, "rar", "rar"),
    "test3": ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 460.894, 19.5975, 0.57506, 5.99924, "rar", "shock"),
    "test4": ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), 46.0950, -6.19633, 5.99242, 0.57511, "shock", "rar"),
    "test5": ((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950), 1691.64, 8.68975,
              14.2823, 31.0426, "shock", "shock"),
}


@pytest.mark.parametrize("name", sorted(TORO))
def test_toro_table_4_2(name):
    lft, rgt, p_ref, u_ref, rl_ref, rr_ref, lw, rw = TORO[name]
    s = solve(*lft, *rgt, gamma=1.4)
    assert s.vacuum == "none"
    # table values are given to 5-6 significant digits
    assert s.p_star == pytest.approx(p_ref, rel=3e-3 if name == "test2" else 1e-4)
    assert s.u_star == pytest.approx(u_ref, rel=1e-4, abs=1e-12)
    assert s.rho_star_left == pytest.approx(rl_ref, rel=1e-4)
    assert s.rho_star_right == pytest.approx(rr_ref, rel=1e-4)
    ws = s.wave_speeds()
    assert ("left_shock" in ws) == (lw == "shock")
    assert ("left_head" in ws and "left_tail" in ws) == (lw == "rar")
    assert ("right_shock" in ws) == (rw == "shock")
    assert ("right_head" in ws and "right_tail" in ws) == (rw == "rar")
    # waves are ordered left to right
    speeds = list(ws.values())
    assert speeds == sorted(speeds)
    assert s.residual < 1e-10


def test_sod_star_densities_and_wave_speeds():
    s = solve(1.0, 0.0, 1.0, 0.125, 0.0, 0.1)
    assert s.rho_star_left == pytest.approx(0.42632, rel=1e-4)
    assert s.rho_star_right == pytest.approx(0.26557, rel=1e-4)
    ws = s.wave_speeds()
    assert ws["left_head"] == pytest.approx(-math.sqrt(1.4), rel=1e-14)
    assert ws["contact"] == pytest.approx(s.u_star)
    assert ws["right_shock"] == pytest.approx(1.75216, rel=1e-5)  # Sod shock speed
    # sampled states between the waves are the star states
    xi_l = 0.5 * (ws["left_tail"] + ws["contact"])
    xi_r = 0.5 * (ws["contact"] + ws["right_shock"])
    rho, u, p = s.sample(np.array([-5.0, xi_l, xi_r, 5.0]))
    np.testing.assert_allclose(rho, [1.0, s.rho_star_left, s.rho_star_right, 0.125], rtol=1e-14)
    np.testing.assert_allclose(u, [0.0, s.u_star, s.u_star, 0.0], atol=1e-14)
    np.testing.assert_allclose(p, [1.0, s.p_star, s.p_star, 0.1], rtol=1e-14)


# ---------------------------------------------------------------------------
# Rankine-Hugoniot across every computed shock
# ---------------------------------------------------------------------------
def _shock_cases():
    cases = []
    for name in ("test1", "test3", "test4", "test5"):
        lft, rgt = TORO[name][:2]
        cases.append((name, Side(*lft), Side(*rgt)))
    cases.append(("two-gamma", Side(1.0, 0.5, 2.0, gamma=1.67), Side(0.3, -0.4, 0.2, gamma=1.2)))
    cases.append(("stiffened-both", Side(1000.0, 50.0, 1e5, 4.4, 6e8), Side(1000.0, -50.0, 1e5, 4.4, 6e8)))
    return cases


@pytest.mark.parametrize("name,left,right", _shock_cases(), ids=[c[0] for c in _shock_cases()])
def test_rankine_hugoniot_across_shocks(name, left, right):
    s = ExactRiemannSolver(left, right)
    ws = s.wave_speeds()
    n_shocks = 0
    for side_name, side, rho_star in (("left", left, s.rho_star_left), ("right", right, s.rho_star_right)):
        key = f"{side_name}_shock"
        if key not in ws:
            continue
        n_shocks += 1
        S = ws[key]
        # states sampled just outside / inside the shock
        d = 1e-9 * (abs(S) + abs(s.u_star) + 1.0)
        sgn = -1.0 if side_name == "left" else 1.0
        out_xi, in_xi = S + sgn * d, S - sgn * d
        pre = [a.item() for a in s.sample(out_xi)]
        post = [a.item() for a in s.sample(in_xi)]
        np.testing.assert_allclose(pre, [side.rho, side.u, side.p], rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(post, [rho_star, s.u_star, s.p_star], rtol=1e-14, atol=1e-14)
        assert_rankine_hugoniot(pre, post, S, side.gamma, side.p_inf)
        # Lax entropy condition: compressive shock, p rises across it
        assert post[2] > pre[2] and post[0] > pre[0]
    assert n_shocks >= 1


# ---------------------------------------------------------------------------
# rarefaction fans: isentropic, Riemann invariant, self-similar characteristic
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "left,right",
    [
        (Side(1.0, 0.0, 1.0), Side(0.125, 0.0, 0.1)),  # Sod, left fan
        (Side(1.0, -2.0, 0.4), Side(1.0, 2.0, 0.4)),  # test 2, two fans
        (Side(1.0, 0.0, 0.01), Side(1.0, 0.0, 100.0)),  # test 4, right fan
        (Side(1000.0, 0.0, 1e9, 4.4, 6e8), Side(50.0, 0.0, 1e5, 1.4)),  # water fan
    ],
)
def test_rarefaction_fan_is_isentropic(left, right):
    s = ExactRiemannSolver(left, right)
    ws = s.wave_speeds()
    n_fans = 0
    for name, side, sgn in (("left", left, -1.0), ("right", right, 1.0)):
        if f"{name}_head" not in ws:
            continue
        n_fans += 1
        g = side.gamma
        head, tail = ws[f"{name}_head"], ws[f"{name}_tail"]
        xi = np.linspace(head, tail, 201)[1:-1]
        rho, u, p = s.sample(xi)
        c = np.sqrt(g * (p + side.p_inf) / rho)
        # p/rho^gamma (with p -> p + p_inf) is constant through the fan
        np.testing.assert_allclose(entropy(rho, p, g, side.p_inf),
                                   entropy(side.rho, side.p, g, side.p_inf), rtol=1e-12)
        # generalised Riemann invariant u -/+ 2c/(g-1) is constant ...
        np.testing.assert_allclose(u - sgn * 2 * c / (g - 1), side.u - sgn * 2 * side.c / (g - 1),
                                   rtol=1e-12, atol=1e-12 * side.c)
        # ... and the fan is centred: xi = u -/+ c on each characteristic
        np.testing.assert_allclose(u + sgn * c, xi, rtol=1e-12, atol=1e-12 * side.c)
        # fan is monotone: density decreases from the undisturbed side to the tail
        assert np.all(np.diff(rho) < 0)
        # continuity with the star state at the tail
        rho_t, u_t, p_t = s.sample(tail - sgn * 1e-12 * (abs(tail) + 1))
        rho_star = s.rho_star_left if name == "left" else s.rho_star_right
        assert rho_t == pytest.approx(rho_star, rel=1e-9)
        assert u_t == pytest.approx(s.u_star, rel=1e-9, abs=1e-9 * side.c)
        assert p_t == pytest.approx(s.p_star, rel=1e-9)
    assert n_fans >= 1


# ---------------------------------------------------------------------------
# vacuum cases (Toro sec. 4.6)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("gamma,u_l", [(1.4, 0.0), (5.0 / 3.0, 0.7)])
def test_vacuum_right_front_speed(gamma, u_l):
    left = Side(1.0, u_l, 1.0, gamma)
    s = ExactRiemannSolver(left, Side(0.0, 0.0, 0.0, gamma))
    assert s.vacuum == "right"
    c_l = math.sqrt(gamma)
    front = u_l + 2 * c_l / (gamma - 1)
    ws = s.wave_speeds()
    assert ws["left_front"] == pytest.approx(front, rel=1e-14)
    assert ws["left_head"] == pytest.approx(u_l - c_l, rel=1e-14)
    assert math.isnan(s.rho_star_right)
    xi = np.linspace(u_l - 2 * c_l, front + 3.0, 2001)
    rho, u, p = s.sample(xi)
    vac = xi >= front
    assert np.all(rho[vac] == 0.0) and np.all(p[vac] == 0.0)
    inside = (xi > u_l - c_l) & (xi < front)
    assert np.all(rho[inside] > 0) and np.all(np.diff(rho[inside]) < 0)
    np.testing.assert_allclose(entropy(rho[inside], p[inside], gamma), 1.0, rtol=1e-12)
    # density vanishes continuously at the front, and u equals the front speed there
    r_f, u_f, p_f = s.sample(front - 1e-6)
    assert r_f < 1e-8 and p_f < 1e-8
    assert u_f == pytest.approx(front, rel=1e-6)
    assert np.all(rho[xi <= u_l - c_l] == 1.0)


def test_vacuum_left_is_mirror_of_vacuum_right():
    gas = Side(2.0, 0.3, 1.5, 1.3)
    sr = ExactRiemannSolver(gas, Side(0.0, 0.0, 0.0))
    sl = ExactRiemannSolver(Side(0.0, 0.0, 0.0), gas.mirrored())
    assert sl.vacuum == "left" and math.isnan(sl.rho_star_left)
    c = math.sqrt(1.3 * 1.5 / 2.0)
    assert sl.wave_speeds()["right_front"] == pytest.approx(-0.3 - 2 * c / 0.3, rel=1e-14)
    xi = np.linspace(-20, 20, 1001)
    a, b = sr.sample(xi), sl.sample(-xi)
    np.testing.assert_allclose(b[0], a[0], rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(b[1], -a[1], rtol=1e-13)
    np.testing.assert_allclose(b[2], a[2], rtol=1e-13, atol=1e-300)


def test_vacuum_generation():
    g = 1.4
    s = solve(1.0, -4.0, 0.4, 1.0, 4.0, 0.4, gamma=g)
    c = math.sqrt(g * 0.4)
    assert 2 * (2 * c / (g - 1)) <= 8.0  # pressure positivity violated
    assert s.vacuum == "generated"
    ws = s.wave_speeds()
    fl, fr = -4.0 + 2 * c / (g - 1), 4.0 - 2 * c / (g - 1)
    assert ws["left_front"] == pytest.approx(fl, rel=1e-14)
    assert ws["right_front"] == pytest.approx(fr, rel=1e-14)
    assert ws["left_front"] < ws["right_front"]
    xi = np.linspace(-6, 6, 4001)
    rho, u, p = s.sample(xi)
    gap = (xi > fl) & (xi < fr)
    assert gap.sum() > 100
    assert np.all(rho[gap] == 0.0) and np.all(p[gap] == 0.0)
    assert np.all(rho[~gap & (xi != fl) & (xi != fr)] > 0.0)
    # the two fans are isentropic, symmetric, and empty out at the fronts
    np.testing.assert_allclose(entropy(rho[~gap], p[~gap], g), 0.4, rtol=1e-12)
    np.testing.assert_allclose(rho, rho[::-1], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(u, -u[::-1], rtol=1e-12, atol=1e-12)
    assert s.sample(fl - 1e-7)[0] < 1e-9


def test_pressure_positivity_threshold():
    """Just below the vacuum threshold the star pressure is tiny but positive."""
    g = 1.4
    c = math.sqrt(g * 0.4)
    ucrit = 2 * c / (g - 1)  # per side
    s = solve(1.0, -0.999 * ucrit, 0.4, 1.0, 0.999 * ucrit, 0.4, gamma=g)
    assert s.vacuum == "none"
    assert 0.0 < s.p_star < 1e-6 * 0.4
    s = solve(1.0, -1.001 * ucrit, 0.4, 1.0, 1.001 * ucrit, 0.4, gamma=g)
    assert s.vacuum == "generated"


# ---------------------------------------------------------------------------
# symmetry: mirrored problem -> mirrored solution
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "left,right",
    [
        (Side(1.0, 0.0, 1.0), Side(0.125, 0.0, 0.1)),
        (Side(1.0, 0.5, 1.0, 1.67), Side(0.3, -0.2, 0.2, 1.2)),
        (Side(5.99924, 19.5975, 460.894), Side(5.99242, -6.19633, 46.0950)),
        (Side(1000.0, 0.0, 1e9, 4.4, 6e8), Side(50.0, 0.0, 1e5, 1.4)),
    ],
)
def test_mirror_symmetry(left, right):
    s = ExactRiemannSolver(left, right)
    m = ExactRiemannSolver(right.mirrored(), left.mirrored())
    assert m.p_star == pytest.approx(s.p_star, rel=1e-12)
    assert m.u_star == pytest.approx(-s.u_star, rel=1e-12, abs=1e-14)
    assert m.rho_star_left == pytest.approx(s.rho_star_right, rel=1e-12)
    assert m.rho_star_right == pytest.approx(s.rho_star_left, rel=1e-12)
    ws = s.wave_speeds()
    lo, hi = min(ws.values()), max(ws.values())
    xi = np.linspace(lo - 0.2 * (hi - lo), hi + 0.2 * (hi - lo), 1001)
    # avoid sampling exactly on a discontinuity
    xi = xi[np.min(np.abs(xi[:, None] - np.array(list(ws.values()))[None, :]), axis=1) > 1e-9 * (hi - lo)]
    a, b = s.sample(xi), m.sample(-xi)
    np.testing.assert_allclose(b[0], a[0], rtol=1e-10)
    np.testing.assert_allclose(b[1], -a[1], rtol=1e-10, atol=1e-10 * (hi - lo))
    np.testing.assert_allclose(b[2], a[2], rtol=1e-10)


# ---------------------------------------------------------------------------
# stiffened gas
# ---------------------------------------------------------------------------
def test_stiffened_water_vs_air():
    water = Side(1000.0, 0.0, 1e9, gamma=4.4, p_inf=6e8)
    air = Side(50.0, 0.0, 1e5, gamma=1.4)
    s = ExactRiemannSolver(water, air)
    ws = s.wave_speeds()
    assert s.vacuum == "none"
    assert "left_head" in ws and "right_shock" in ws  # rarefaction into water, shock into air
    assert air.p < s.p_star < water.p and s.u_star > 0
    # continuity of p and u across the contact (sampled on both sides)
    eps = 1e-9 * abs(s.u_star)
    rl, ul, pl = (a.item() for a in s.sample(s.u_star - eps))
    rr, ur, pr = (a.item() for a in s.sample(s.u_star + eps))
    assert pl == pytest.approx(pr, rel=1e-14) and ul == pytest.approx(ur, rel=1e-14)
    assert rl == pytest.approx(s.rho_star_left) and rr == pytest.approx(s.rho_star_right)
    assert rl != pytest.approx(rr, rel=1e-3)  # density jumps at the contact
    # left star state lies on the water isentrope and on its Riemann invariant
    g, pinf = water.gamma, water.p_inf
    assert entropy(rl, pl, g, pinf) == pytest.approx(entropy(1000.0, 1e9, g, pinf), rel=1e-12)
    c_star = math.sqrt(g * (pl + pinf) / rl)
    assert ul + 2 * c_star / (g - 1) == pytest.approx(water.u + 2 * water.c / (g - 1), rel=1e-12)
    assert water.c == pytest.approx(math.sqrt(4.4 * 1.6e9 / 1000.0))
    # Rankine-Hugoniot across the air shock (ideal gas side)
    S = ws["right_shock"]
    assert_rankine_hugoniot([air.rho, air.u, air.p], [rr, ur, pr], S, air.gamma, 0.0)


def test_stiffened_equals_shifted_ideal_gas():
    """Same p_inf on both sides: solution is the ideal one with p -> p + p_inf."""
    pinf, g = 3e3, 2.5
    L, R = Side(2.0, 10.0, 1e4, g, pinf), Side(1.0, -5.0, 2e2, g, pinf)
    s = ExactRiemannSolver(L, R)
    i = ExactRiemannSolver(Side(2.0, 10.0, 1e4 + pinf, g), Side(1.0, -5.0, 2e2 + pinf, g))
    assert s.p_star + pinf == pytest.approx(i.p_star, rel=1e-12)
    assert s.u_star == pytest.approx(i.u_star, rel=1e-12)
    assert s.rho_star_left == pytest.approx(i.rho_star_left, rel=1e-12)
    assert s.rho_star_right == pytest.approx(i.rho_star_right, rel=1e-12)
    for k, v in s.wave_speeds().items():
        assert v == pytest.approx(i.wave_speeds()[k], rel=1e-12)
    xi = np.linspace(-200, 200, 777)
    (r1, u1, p1), (r2, u2, p2) = s.sample(xi), i.sample(xi)
    np.testing.assert_allclose(r1, r2, rtol=1e-12)
    np.testing.assert_allclose(u1, u2, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(p1 + pinf, p2, rtol=1e-12)


def test_stiffened_star_pressure_below_zero_is_allowed():
    """A stiffened gas may sustain tension: p* < 0 while p* + p_inf > 0."""
    s = ExactRiemannSolver(Side(1000.0, -20.0, 1e5, 4.4, 6e8), Side(1000.0, 20.0, 1e5, 4.4, 6e8))
    assert s.vacuum == "none"
    assert -6e8 < s.p_star < 0.0


# ---------------------------------------------------------------------------
# global conservation: integral of U over a box changes only by boundary fluxes
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "left,right,t",
    [
        (Side(1.0, 0.0, 1.0), Side(0.125, 0.0, 0.1), 0.2),
        (Side(1.0, 0.0, 1000.0), Side(1.0, 0.0, 0.01), 0.012),
        (Side(1.0, 0.5, 1.0, 1.67), Side(0.3, -0.2, 0.2, 1.2), 0.2),
    ],
)
def test_global_conservation(left, right, t):
    # int_{-a}^{a} U(x, t) dx = a (U_L + U_R) + t (F(U_L) - F(U_R)) while no wave
    # has reached x = +-a; with two gases each uses its own EOS (split at the contact)
    s = ExactRiemannSolver(left, right)
    a = 1.0
    n = 400_000
    x = (np.arange(n) + 0.5) * (2 * a / n) - a
    rho, u, p = s.solution(x, t, x0=0.0)
    gam = np.where(x / t <= s.u_star, left.gamma, right.gamma)
    mass = rho.sum() * (2 * a / n)
    mom = (rho * u).sum() * (2 * a / n)
    ener = (p / (gam - 1) + 0.5 * rho * u * u).sum() * (2 * a / n)
    UL = conserved(left.rho, left.u, left.p, left.gamma)
    UR = conserved(right.rho, right.u, right.p, right.gamma)
    FL = flux(left.rho, left.u, left.p, left.gamma)
    FR = flux(right.rho, right.u, right.p, right.gamma)
    expected = a * (UL + UR) + t * (FL - FR)
    scale = np.abs(a * (UL + UR)) + np.abs(t * (FL - FR))
    err = np.abs(np.array([mass, mom, ener]) - expected) / scale
    assert np.all(err < 2e-5), err


# ---------------------------------------------------------------------------
# randomised consistency: both wave curves meet at (p*, u*), RH on shocks
# ---------------------------------------------------------------------------
def test_random_problems_are_consistent():
    rng = np.random.default_rng(12345)
    n_solved = n_shock = n_fan = 0
    for _ in range(300):
        g = rng.uniform(1.1, 4.5, 2)
        pinf = rng.choice([0.0, 0.0, 10.0, 1e3], 2)
        left = Side(10 ** rng.uniform(-2, 2), rng.normal() * 3, 10 ** rng.uniform(-2, 3), g[0], pinf[0])
        right = Side(10 ** rng.uniform(-2, 2), rng.normal() * 3, 10 ** rng.uniform(-2, 3), g[1], pinf[1])
        try:
            s = ExactRiemannSolver(left, right)
        except ValueError:  # unequal-p_inf cavitation, not supported
            continue
        speeds = list(s.wave_speeds().values())
        assert speeds == sorted(speeds)
        if s.vacuum != "none":
            continue
        n_solved += 1
        ws = s.wave_speeds()
        for name, side, sgn, rho_star in (("left", left, -1, s.rho_star_left),
                                          ("right", right, 1, s.rho_star_right)):
            gk = side.gamma
            if f"{name}_shock" in ws:
                n_shock += 1
                assert_rankine_hugoniot([side.rho, side.u, side.p], [rho_star, s.u_star, s.p_star],
                                        ws[f"{name}_shock"], gk, side.p_inf, rtol=1e-9)
            else:
                n_fan += 1
                # star state on the isentrope and on the Riemann invariant of this side
                assert entropy(rho_star, s.p_star, gk, side.p_inf) == pytest.approx(
                    entropy(side.rho, side.p, gk, side.p_inf), rel=1e-10)
                c_star = math.sqrt(gk * (s.p_star + side.p_inf) / rho_star)
                assert s.u_star - sgn * 2 * c_star / (gk - 1) == pytest.approx(
                    side.u - sgn * 2 * side.c / (gk - 1), rel=1e-10, abs=1e-10 * side.c)
    assert n_solved > 200 and n_shock > 50 and n_fan > 50


# ---------------------------------------------------------------------------
# API details
# ---------------------------------------------------------------------------
def test_solution_matches_sample_and_initial_data():
    s = solve(1.0, 0.0, 1.0, 0.125, 0.0, 0.1)
    x = np.linspace(0.0, 1.0, 11).reshape(11, 1)
    r, u, p = s.solution(x, 0.25, x0=0.5)
    assert r.shape == x.shape
    r2, u2, p2 = s.sample((x - 0.5) / 0.25)
    np.testing.assert_array_equal(r, r2)
    np.testing.assert_array_equal(u, u2)
    np.testing.assert_array_equal(p, p2)
    r0, u0, p0 = s.solution(x, 0.0, x0=0.5)
    np.testing.assert_array_equal(r0.ravel(), np.where(x.ravel() < 0.5, 1.0, 0.125))
    np.testing.assert_array_equal(p0.ravel(), np.where(x.ravel() < 0.5, 1.0, 0.1))
    rs, us, ps = s.sample(0.0)
    assert np.ndim(rs) == 0 and float(rs) == pytest.approx(s.rho_star_left)
    with pytest.raises(ValueError, match="time t"):
        s.solution(x, -1.0)


@pytest.mark.parametrize(
    "left,right,match",
    [
        (Side(-1.0, 0.0, 1.0), Side(1.0, 0.0, 1.0), "left density"),
        (Side(1.0, 0.0, 1.0), Side(1.0, 0.0, -0.1), "right pressure"),
        (Side(1.0, 0.0, 1.0, gamma=1.0), Side(1.0, 0.0, 1.0), "left gamma"),
        (Side(1.0, 0.0, 1.0), Side(1.0, 0.0, 1.0, gamma=0.5), "right gamma"),
        (Side(1.0, 0.0, -2.0, 4.4, 1.0), Side(1.0, 0.0, 1.0), r"p \+ p_inf"),
        (Side(1.0, 0.0, 0.0), Side(1.0, 0.0, 1.0), r"p \+ p_inf"),
        (Side(float("nan"), 0.0, 1.0), Side(1.0, 0.0, 1.0), "left rho must be finite"),
        (Side(1.0, float("inf"), 1.0), Side(1.0, 0.0, 1.0), "left u must be finite"),
        (Side(1.0, 0.0, 1.0), Side(1.0, 0.0, 1.0, p_inf=float("nan")), "right p_inf must be finite"),
        (Side(1.0, 0.0, 1.0), Side(0.0, 0.0, 1.0), "vacuum"),
        (Side(0.0, 0.0, 0.0), Side(0.0, 0.0, 0.0), "both sides are vacuum"),
    ],
)
def test_bad_input_raises(left, right, match):
    with pytest.raises(ValueError, match=match):
        ExactRiemannSolver(left, right)


def test_solve_validates_too():
    with pytest.raises(ValueError, match="gamma"):
        solve(1.0, 0.0, 1.0, 0.125, 0.0, 0.1, gamma=1.0)


def test_newton_non_convergence_raises():
    with pytest.raises(RuntimeError, match="residual"):
        ExactRiemannSolver(Side(1.0, 0.0, 1000.0), Side(1.0, 0.0, 0.01), max_iter=1)
    s = ExactRiemannSolver(Side(1.0, 0.0, 1000.0), Side(1.0, 0.0, 0.01))
    assert s.iterations <= 10
