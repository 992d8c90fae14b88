"""Differentiable rollouts (lpjax.adjoint) and calibration (lpjax.calibrate).

One small powder-trough scene (n = 8 across the bed, 0.3 ms: the splash velocity is
established after about three acoustic crossings of the bed) and one plan serve every
test here, so the differentiated step is compiled once.
"""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lpjax import adjoint, calibrate, compiler, problems_nd
from lpjax.cli import main
from lpjax.materials import Mercury
from lpjax.scene_nd import load_case
from lpjax.state import Particles

T_END = 3e-4
TRUE = {"gruneisen": 1.2, "c0": 100.0}
INTENSITY = np.array([1e11, 2e11, 4e11])


@pytest.fixture(autouse=True, scope="module")
def _llvm_optimised():
    """This file's time is in its gradient runs, not in compiling them: LLVM's level 0 of
    the rest of the suite (tests/conftest.py) did not shorten the gradient's compile and
    made its runs 8.6 times slower (docs/calibration.md), so its programs compile at XLA's
    default level 2."""
    with compiler.override(xla_backend_optimization_level=2):
        yield


@pytest.fixture(scope="module")
def model(_llvm_optimised):
    cfg = load_case("configs/powder-trough.yaml", ["scene.n=8", f"scene.t_end={T_END}"])
    m = calibrate.SplashModel(cfg)
    _, fwd = m.make_plan(TRUE, INTENSITY)
    m.forward = fwd  # the forward run at the largest intensity, for the first test
    return m


def test_rollout_reproduces_the_forward_run(model):
    """The diffrax rollout takes the forward run's steps and lands on its state: both
    observables (the splash velocity and the lift height) are the forward run's. The
    Jacobian of both (one pullback each, of the same compiled program) has the splash
    velocity's row of the one-output Jacobian, and every coefficient moves the lift height."""
    y, J, status = calibrate.row_jacobian(model, TRUE, INTENSITY.max(), outputs=(0, 1))
    adjoint.check(status)
    fwd = model.forward.state
    assert int(status.steps) == model.forward.steps
    assert abs(float(status.t) - T_END) < 1e-15
    assert abs(y[0] - float(fwd.u[:, 1].max())) < 1e-12 * abs(y[0])
    assert abs(y[1] - (float(fwd.x[:, 1].max()) - float(model.arrays.y_top))) < 1e-12
    y0, J0, _ = calibrate.row_jacobian(model, TRUE, INTENSITY.max())
    assert y0.shape == (1,) and y0[0] == y[0]
    for name in calibrate.PARAMETERS:
        assert J[name].shape == (2,) and J0[name].shape == (1,)
        assert J0[name][0] == J[name][0], (name, J0[name][0], J[name][0])
        assert J[name][1] != 0.0, name  # the lift height responds to every coefficient
    with pytest.raises(ValueError, match="outputs must be indices"):
        calibrate.row_jacobian(model, TRUE, INTENSITY.max(), outputs=(2,))


def test_the_scenes_jump_ratio_and_pair_radius_reach_the_differentiated_step(model):
    """A scene's numerics.jump_ratio and numerics.pair_radius are the differentiated run's
    too: the plan carries them, and the rollout lands on the forward run made with them
    (and not on the defaults'), so a calibration fits the scheme the scene runs. A ratio
    not above 1 and a cap below 1 are refused."""
    cfg = load_case("configs/powder-trough.yaml", ["scene.n=8", f"scene.t_end={T_END}", "numerics.jump_ratio=.inf",
                                                   "numerics.pair_radius=min"])
    m = calibrate.SplashModel(cfg)
    plan, fwd = m.make_plan(TRUE, [INTENSITY.max()])
    assert plan.jump_ratio == float("inf") and plan.pair_radius == "min" and model.plan.pair_radius == 2.0
    prob = m.problem_at(TRUE, INTENSITY.max())
    out, status = compiler.jit(lambda s, e: adjoint.rollout(s, e, plan))(prob.state, prob.eos)
    adjoint.check(status)
    v, v_fwd = float(out.u[:, 1].max()), float(fwd.state.u[:, 1].max())
    assert int(status.steps) == fwd.steps and abs(v - v_fwd) < 1e-12 * abs(v_fwd)
    v_default = float(model.forward.state.u[:, 1].max())
    assert abs(v - v_default) > 1e-6 * abs(v_default)  # the option changes the run, so the check can fail
    with pytest.raises(ValueError, match="jump_ratio must be a number > 1"):
        adjoint.plan(prob, T_END, jump_ratio=1.0)
    with pytest.raises(ValueError, match="pair_radius must be 'min', 'max' or a number c >= 1"):
        adjoint.plan(prob, T_END, pair_radius=0.5)


def test_splash_gradient_matches_central_differences(model):
    """d v / d theta and d h / d theta (splash velocity, lift height) for the three closure
    coefficients and the beam-to-pressure coefficient, by reverse mode through the whole
    run, against central differences (relative 1e-3, float64; steps of 1e-4 to 1e-5 of
    each coefficient)."""
    theta = {"gamma": 10.0, "n": 0.5, "c0": 100.0, "gruneisen": 1.7}
    I = 3e11
    both = (0, 1)
    y, J, status = calibrate.row_jacobian(model, theta, I, outputs=both)
    adjoint.check(status)
    for k, rel in (("gamma", 1e-4), ("n", 1e-5), ("c0", 1e-4), ("gruneisen", 1e-5)):
        h = rel * theta[k]
        yp = calibrate.row_jacobian(model, {**theta, k: theta[k] + h}, I, outputs=both)[0]
        ym = calibrate.row_jacobian(model, {**theta, k: theta[k] - h}, I, outputs=both)[0]
        fd = (yp - ym) / (2 * h)
        for o in both:
            assert abs(J[k][o] - fd[o]) < 1e-3 * abs(fd[o]), (k, o, J[k][o], fd[o])
    # the sensitivities are real: a 1% change of each moves v by well over round-off
    for k in theta:
        assert abs(J[k][0]) * 0.01 * theta[k] > 1e-6 * y[0], k


def _synthetic(model, noise, seed=1):
    y = np.array([calibrate.row_jacobian(model, TRUE, I)[0][0] for I in INTENSITY])
    sig = noise * y
    return calibrate.Measurements(INTENSITY, y + np.random.default_rng(seed).normal(size=3) * sig, sig)


def test_fit_recovers_the_coefficient_within_its_uncertainty(model):
    """Synthetic measurements from a known gruneisen at three intensities plus 2% noise
    (seeded); the fit starts 40% off and lands within 3 sigma of the truth, sigma the
    Gauss-Newton uncertainty it reports (and about what 2% on three rows allows)."""
    data = _synthetic(model, 0.02)
    res = calibrate.fit(model, data, ["gruneisen"], start={"gruneisen": 1.7}, iterations=12,
                        progress=False)
    s = res.sigma["gruneisen"]
    assert 0.005 < s / TRUE["gruneisen"] < 0.03, s
    assert abs(res.theta["gruneisen"] - TRUE["gruneisen"]) < 3 * s, (res.theta, s)
    assert res.loss_history[-1] < 1e-2 * res.loss_history[0]
    assert res.chi2 < 12.0  # chi^2 with 2 degrees of freedom: p = 0.0025 beyond 12


def test_vmapped_rows_equal_the_rows_one_by_one(model):
    """fit(rows="vmap"): every row in one vmapped simulation (each with its own CFL steps)
    gives each row's prediction and its Jacobian in all four coefficients as the row run
    alone does, with a status per row. The two sum in different orders: measured, they agree
    to 1e-12 relative in v and to 2e-8 in its weakest sensitivity (d v / d n, whose effect
    is 4e-5 of v); a wrong pullback is off by orders of magnitude."""
    y, J, status = calibrate.rows_jacobian(model, TRUE, INTENSITY)
    assert y.shape == (3, 1) and np.all(np.asarray(status.code) == adjoint.OK)
    for k, I in enumerate(INTENSITY):
        y1, J1, s1 = calibrate.row_jacobian(model, TRUE, I)
        assert int(status.steps[k]) == int(s1.steps)
        assert abs(y[k, 0] - y1[0]) <= 1e-10 * abs(y1[0])
        for name in calibrate.PARAMETERS:
            assert abs(J[name][k, 0] - J1[name][0]) <= 1e-6 * abs(J1[name][0]), (k, name)
    # and a fit over the batch takes the steps the fit row by row takes
    data = calibrate.Measurements(INTENSITY, y[:, 0] * np.array([1.05, 0.97, 1.02]), 0.02 * y[:, 0])
    fits = [calibrate.fit(model, data, ["gruneisen"], iterations=2, progress=False, rows=r)
            for r in ("sequential", "vmap")]
    assert abs(fits[1].theta["gruneisen"] / fits[0].theta["gruneisen"] - 1) < 1e-9
    assert fits[0].theta["gruneisen"] != TRUE["gruneisen"]  # it moved
    with pytest.raises(ValueError, match="rows must be one of"):
        calibrate.fit(model, calibrate.Measurements(INTENSITY, np.full(3, 0.1), np.full(3, 0.01)),
                      ["gruneisen"], rows="pmap", progress=False)


def test_a_degenerate_pair_is_reported_not_given_a_false_uncertainty(model):
    """Where the bed responds acoustically, v ~ Gamma_G q / (rho0 c0): the data fix only
    gruneisen / c0. The Gauss-Newton matrix of (gruneisen, c0) is then (near) singular and
    the fit must say so: its weakest direction is d ln Gamma = d ln c0, and the two
    coefficients' reported uncertainties are large (or infinite) and correlated."""
    data = _synthetic(model, 0.02)
    res = calibrate.fit(model, data, ["gruneisen", "c0"], start=TRUE, iterations=0, progress=False)
    w = res.weakest
    assert abs(abs(w["gruneisen"]) - abs(w["c0"])) < 0.05 and w["gruneisen"] * w["c0"] > 0, w
    assert res.condition > 1e4
    for k in TRUE:
        assert not np.isfinite(res.sigma[k]) or res.sigma[k] > 0.3 * TRUE[k], res.sigma
    c = res.correlation[0][1]
    assert c is None or np.isnan(c) or c > 0.99, c


def test_holdout_rows_are_predicted_not_fitted(model):
    y = np.array([calibrate.row_jacobian(model, TRUE, I)[0][0] for I in INTENSITY])
    data = calibrate.Measurements(INTENSITY, y, 0.01 * y)
    res = calibrate.fit(model, data, ["gruneisen"], start={"gruneisen": 1.5}, holdout=[1],
                        iterations=8, progress=False)
    # noise-free data from the truth: the two fitted rows give the truth, and the held-out
    # row is then predicted to well within its uncertainty
    assert abs(res.theta["gruneisen"] - TRUE["gruneisen"]) < 1e-4
    assert res.holdout_error["rows"] == [1]
    assert abs(res.holdout_error["normalised"][0]) < 0.1


def test_mercury_eos_coefficient_gradient_matches_central_differences():
    """A mercury scene: the jet's cross-section (problems_nd.mercury_jet: mercury with
    tension and cavitation, a free surface all round) hit by a pulse that raises the core
    pressure to a third of P_inf, so the response is nonlinear in gamma. The disruption
    velocity max u_y after 5 us, differentiated with respect to the liquid's gamma and c0
    against central differences (relative 1e-3)."""
    prob = problems_nd.mercury_jet(10)
    plan, fwd = adjoint.plan(prob, 5e-6)
    st0 = prob.state
    base = Mercury()

    @compiler.jit
    def v_and_grad(th):
        def v(th):
            eos = Mercury(gamma=th[0], c0=th[1])
            s, status = adjoint.rollout(Particles(st0.x, st0.V, st0.u, st0.P, st0.m), eos, plan)
            return jnp.max(s.u[:, 1]), status
        return jax.value_and_grad(v, has_aux=True)(th)

    th = jnp.array([float(base.gamma), float(base.c0)])
    (v, status), g = v_and_grad(th)
    adjoint.check(status)
    assert abs(float(v) - float(fwd.state.u[:, 1].max())) < 1e-12 * abs(float(v))
    for i in (0, 1):
        e = np.zeros(2)
        e[i] = 1e-5 * float(th[i])
        (vp, _), _ = v_and_grad(th + e)
        (vm, _), _ = v_and_grad(th - e)
        fd = (float(vp) - float(vm)) / (2 * e[i])
        assert abs(float(g[i]) - fd) < 1e-3 * abs(fd), (i, float(g[i]), fd)
        # a 1% change of the coefficient moves v by more than 1e-4 of it: a real sensitivity
        assert abs(fd) * 0.01 * float(th[i]) > 1e-4 * float(v), (i, fd)


def test_an_outgrown_buffer_stops_the_differentiated_run(model):
    """A plan too small for the run is never silently used: the status says what was
    outgrown and check raises (here: too few steps for t_end)."""
    p = model.plan
    short = adjoint.Plan(p.nset, p.K, 5, p.t_end, p.order, p.cfl, p.limiter, p.closure, p.box,
                         p.surfaces, p.walls, p.gravity, p.forward_steps)
    prob = model.problem_at(TRUE, 2e11)
    _, status = jax.jit(lambda s, e: adjoint.rollout(s, e, short))(prob.state, prob.eos)
    assert int(status.code) == adjoint.MAX_STEPS
    with pytest.raises(adjoint.CapacityError, match="max_steps"):
        adjoint.check(status)


# ------------------------------------------------------------------ input checks (no runs)
def test_measurements_csv_is_read_and_checked(tmp_path):
    f = tmp_path / "m.csv"
    f.write_text("# a comment\nprotons_per_pulse,splash_velocity,uncertainty,lift_height,lift_uncertainty\n"
                 "1e11,0.1,0.02,,\n3e11,0.3,0.05,0.001,0.0002\n")
    m = calibrate.read_measurements(f)
    assert m.n == 2 and np.isnan(m.lift_height[0]) and m.lift_height[1] == 0.001
    f.write_text("protons_per_pulse,splash_velocity,uncertainty,speed\n1e11,0.1,0.02,3\n")
    with pytest.raises(ValueError, match="unknown column.*speed"):
        calibrate.read_measurements(f)
    f.write_text("protons_per_pulse,splash_velocity,uncertainty\n1e11,0.1,-0.02\n")
    with pytest.raises(ValueError, match="uncertainty must be finite and > 0"):
        calibrate.read_measurements(f)
    f.write_text("protons_per_pulse,splash_velocity,uncertainty\n1e11,fast,0.02\n")
    with pytest.raises(ValueError, match="row 1, column splash_velocity: 'fast'"):
        calibrate.read_measurements(f)
    f.write_text("protons_per_pulse,uncertainty\n1e11,0.02\n")
    with pytest.raises(ValueError, match="missing column.*splash_velocity"):
        calibrate.read_measurements(f)


def test_parameters_and_transforms_are_checked():
    with pytest.raises(ValueError, match="unknown calibration parameter.*'density'"):
        calibrate.parameters(["density"])
    with pytest.raises(ValueError, match="outside its physical range"):
        calibrate.parameters(["n"], {"n": (0.0, 2.0)})
    with pytest.raises(ValueError, match="not calibrated"):
        calibrate.parameters(["c0"], {"gamma": (1.5, 20)})
    (p,) = calibrate.parameters(["c0"], {"c0": (50.0, 300.0)})
    for v in (51.0, 100.0, 299.0):  # T(T^-1(theta)) = theta, and T maps R into the bounds
        assert abs(float(p.forward(p.inverse(v))) - v) < 1e-9 * v
    assert 50.0 < float(p.forward(-10.0)) < float(p.forward(10.0)) < 300.0
    with pytest.raises(ValueError, match="outside its bounds"):
        p.inverse(400.0)
    (n,) = calibrate.parameters(["n"])
    assert float(n.forward(5.0)) < 1.0 and abs(float(n.forward(n.inverse(0.5))) - 0.5) < 1e-12


def test_cli_calibrate_refuses_bad_input(tmp_path, capsys):
    f = tmp_path / "m.csv"
    f.write_text("protons_per_pulse,splash_velocity,uncertainty\n3e11,0.3,0.1\n")
    assert main(["calibrate", "powder-trough", "--data", str(f), "--params", "gruneisen,colour"]) == 2
    assert "unknown calibration parameter(s) ['colour']" in capsys.readouterr().err
    assert main(["calibrate", "powder-trough", "--data", str(tmp_path / "none.csv")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["calibrate", "sod", "--data", str(f)]) == 2
    assert "powder-trough scene" in capsys.readouterr().err
    assert main(["calibrate", "powder-trough", "--data", str(f), "--holdout", "0"]) == 2
    assert "every row is held out" in capsys.readouterr().err
