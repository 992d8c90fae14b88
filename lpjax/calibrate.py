"""Calibration of closure and EOS coefficients against measured splash velocities.

The model (:class:`SplashModel`) is a powder-trough scene (:mod:`lpjax.scene_nd`) whose
coefficients theta (``gamma``, ``n``, ``c0`` of :class:`lpjax.materials.TungstenPowder`
and the beam-to-pressure coefficient ``gruneisen``) are arrays: one measurement row at
beam intensity I (protons per pulse) predicts

    v(theta, I) = max_i u_y,i(t_end),   h(theta, I) = max_i y_i(t_end) - max_i y_i(0),

the splash velocity and lift height of the scene's headline (lpjax.scene_nd.splash), from
the initial pressure P = rho0 g (y_top - y) + Gamma_G I q_1(x, y), q_1 the energy density
one proton deposits (linear in I and Gamma_G, lpjax.beam.PressureSource), integrated by a
differentiable run (:mod:`lpjax.adjoint`). One compiled function (prediction and its
Jacobian d(v, h)/dz by reverse mode) serves every row and iteration.

The fit minimises the uncertainty-weighted misfit

    L(z) = 1/2 sum_rows [ (v_k - v_k^obs)^2 / s_k^2 + (h_k - h_k^obs)^2 / s_h,k^2 ]

over unconstrained z (theta = T(z): positivity by exp, a one-sided bound by exp from the
bound, two bounds by a logistic map), with optax: ``method="gauss-newton"`` (default) is a
Levenberg-Marquardt step -(J^T W J + lambda diag)^-1 J^T W r as an optax transformation,
lambda adapted (a step that raises L is undone and lambda grows); ``method="adam"`` is
optax.adam. The uncertainty is the Laplace / Gauss-Newton covariance at the optimum,
C = (J_theta^T W J_theta)^-1 in the physical parameters, with its correlations; a
direction the data do not constrain (a singular J^T W J) is reported as unidentifiable
(infinite sigma), never as a small number.

No per-shot data of the HiRadMat powder experiment are at hand: ``data/`` holds the
seminar's reported band (0.1 - 0.5 m/s) as one wide measurement, labelled as such
(docs/calibration.md, which also documents the CSV format).
"""
from __future__ import annotations

import copy
import csv
import json
import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from . import adjoint, compiler
from .state import Particles

__all__ = ["PARAMETERS", "Parameter", "Measurements", "read_measurements", "SplashModel",
           "FitResult", "fit", "gauss_newton", "write_outputs"]


@dataclass(frozen=True)
class Parameter:
    """A calibrated coefficient and the map T from an unconstrained z to it."""

    name: str
    lower: float | None = None
    upper: float | None = None

    def __post_init__(self):
        if self.lower is not None and self.upper is not None and not self.lower < self.upper:
            raise ValueError(f"parameter {self.name}: lower bound {self.lower} must be below "
                             f"the upper bound {self.upper}")

    def forward(self, z):
        """theta = T(z)."""
        lo, hi = self.lower, self.upper
        if lo is not None and hi is not None:
            return lo + (hi - lo) * jax.nn.sigmoid(z)
        if lo is not None:
            return lo + jnp.exp(z)
        if hi is not None:
            return hi - jnp.exp(z)
        return z

    def inverse(self, theta: float) -> float:
        lo, hi = self.lower, self.upper
        if (lo is not None and not theta > lo) or (hi is not None and not theta < hi):
            raise ValueError(f"parameter {self.name} = {theta} is outside its bounds "
                             f"({lo}, {hi})")
        if lo is not None and hi is not None:
            s = (theta - lo) / (hi - lo)
            return float(math.log(s / (1.0 - s)))
        if lo is not None:
            return float(math.log(theta - lo))
        if hi is not None:
            return float(math.log(hi - theta))
        return float(theta)


# What each coefficient must satisfy (lpjax.materials.TungstenPowder, lpjax.beam).
PARAMETERS = {
    "gamma": Parameter("gamma", lower=1.0),
    "n": Parameter("n", upper=1.0),
    "c0": Parameter("c0", lower=0.0),
    "gruneisen": Parameter("gruneisen", lower=0.0),
}
OBSERVABLES = ("splash_velocity", "lift_height")
UNIT_PROTONS = 1e12  # the deposition q_1 is taken from a pulse of this many protons, / it


def parameters(names: Sequence[str], bounds: Mapping[str, tuple] | None = None) -> tuple:
    """The :class:`Parameter` of each name, with optional (lower, upper) bounds that must
    lie inside the coefficient's physical range."""
    names = list(names)
    if not names:
        raise ValueError(f"name at least one parameter to calibrate; valid: {', '.join(PARAMETERS)}")
    bad = [n for n in names if n not in PARAMETERS]
    if bad:
        raise ValueError(f"unknown calibration parameter(s) {bad}; valid: {', '.join(PARAMETERS)}")
    if len(set(names)) != len(names):
        raise ValueError(f"a parameter is named twice: {names}")
    bounds = dict(bounds or {})
    extra = [k for k in bounds if k not in names]
    if extra:
        raise ValueError(f"bounds given for parameters that are not calibrated: {extra}")
    out = []
    for n in names:
        p = PARAMETERS[n]
        if n in bounds:
            lo, hi = (None if b is None else float(b) for b in bounds[n])
            for b in (lo, hi):
                if b is not None and ((p.lower is not None and b < p.lower) or
                                      (p.upper is not None and b > p.upper)):
                    raise ValueError(f"bound {b} of {n} is outside its physical range "
                                     f"({p.lower}, {p.upper})")
            p = Parameter(n, lo if lo is not None else p.lower, hi if hi is not None else p.upper)
        out.append(p)
    return tuple(out)


# ----------------------------------------------------------------------------- data
@dataclass
class Measurements:
    """One experiment a row: intensity (protons per pulse), splash velocity (m/s) and its
    uncertainty; optional lift height (m) and its uncertainty (NaN where a row has none)."""

    intensity: np.ndarray
    splash_velocity: np.ndarray
    uncertainty: np.ndarray
    lift_height: np.ndarray | None = None
    lift_uncertainty: np.ndarray | None = None
    source: str = ""

    def __post_init__(self):
        n = len(self.intensity)
        arrays = {"protons_per_pulse": self.intensity, "splash_velocity": self.splash_velocity,
                  "uncertainty": self.uncertainty}
        if (self.lift_height is None) != (self.lift_uncertainty is None):
            raise ValueError("lift_height and lift_uncertainty come together")
        if self.lift_height is not None:
            arrays.update(lift_height=self.lift_height, lift_uncertainty=self.lift_uncertainty)
        for k, a in arrays.items():
            a = np.asarray(a, float)
            if a.shape != (n,):
                raise ValueError(f"{k}: {a.shape[0] if a.ndim else 0} values for {n} rows")
        if n == 0:
            raise ValueError("no measurement rows")
        where = f" in {self.source}" if self.source else ""
        for k in ("protons_per_pulse", "uncertainty"):
            a = np.asarray(arrays[k], float)
            if not np.all(np.isfinite(a) & (a > 0)):
                raise ValueError(f"{k} must be finite and > 0 in every row{where}; row "
                                 f"{int(np.argmax(~(np.isfinite(a) & (a > 0))))} has {a[~(np.isfinite(a) & (a > 0))][0]}")
        if not np.all(np.isfinite(np.asarray(self.splash_velocity, float))):
            raise ValueError(f"splash_velocity must be finite in every row{where}")
        if self.lift_height is not None:
            h, s = np.asarray(self.lift_height, float), np.asarray(self.lift_uncertainty, float)
            given = np.isfinite(h)
            if np.any(given & ~(np.isfinite(s) & (s > 0))):
                raise ValueError(f"lift_uncertainty must be > 0 where lift_height is given{where}")

    @property
    def n(self) -> int:
        return len(self.intensity)


CSV_COLUMNS = ("protons_per_pulse", "splash_velocity", "uncertainty")
CSV_OPTIONAL = ("lift_height", "lift_uncertainty")


def read_measurements(path) -> Measurements:
    """Read a measurements CSV (docs/calibration.md): a header row naming the columns
    protons_per_pulse, splash_velocity, uncertainty [, lift_height, lift_uncertainty];
    ``#`` lines are comments; an empty lift cell means no lift measured in that row."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"measurements file {path} does not exist")
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{path}: no header and no rows")
    rows = list(csv.DictReader(lines))
    header = [h.strip() for h in csv.reader(lines[:1]).__next__()]
    unknown = [h for h in header if h not in CSV_COLUMNS + CSV_OPTIONAL]
    if unknown:
        raise ValueError(f"{path}: unknown column(s) {unknown}; valid: {', '.join(CSV_COLUMNS + CSV_OPTIONAL)}")
    missing = [c for c in CSV_COLUMNS if c not in header]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}")
    if ("lift_height" in header) != ("lift_uncertainty" in header):
        raise ValueError(f"{path}: lift_height and lift_uncertainty come together")

    def col(name, optional=False):
        out = []
        for i, r in enumerate(rows):
            v = (r.get(name) or "").strip()
            if v == "" and optional:
                out.append(np.nan)
                continue
            try:
                out.append(float(v))
            except ValueError:
                raise ValueError(f"{path}: row {i + 1}, column {name}: {v!r} is not a number") from None
        return np.asarray(out)

    lift = "lift_height" in header
    return Measurements(col("protons_per_pulse"), col("splash_velocity"), col("uncertainty"),
                        col("lift_height", True) if lift else None,
                        col("lift_uncertainty", True) if lift else None, source=str(path))


# ----------------------------------------------------------------------------- model
class _Arrays(eqx.Module):
    """The scene's arrays a prediction needs (traced, so one compile serves all rows)."""

    x: jnp.ndarray
    V: jnp.ndarray
    m: jnp.ndarray
    P_rest: jnp.ndarray  # the bed at rest: rho0 g (y_top - y)
    q1: jnp.ndarray  # pressure rise per proton at Gamma_G = 1
    theta0: dict  # every coefficient's value in the scene
    y_top: jnp.ndarray  # the highest particle's height at t = 0 (lpjax.scene_nd.splash)


class SplashModel:
    """Splash velocity and lift height of a powder-trough scene as functions of the
    coefficients (module docstring). ``cfg``: a scene config (dict, path, or name)."""

    def __init__(self, cfg, overrides: Sequence[str] = ()):
        from . import scene_nd
        from .scene1d import find_config

        if not isinstance(cfg, Mapping):
            cfg = scene_nd.load_case(find_config(str(cfg)), overrides)
        cfg = scene_nd.resolve(cfg)
        if cfg["scene"]["gas_gap"] > 0:
            raise ValueError("calibration fits the open trough: scene.gas_gap must be 0 (a gas above the bed "
                             "is not supported in a differentiated run yet)")
        self.cfg = cfg
        unit = copy.deepcopy(cfg)
        unit["beam"]["protons_per_pulse"], unit["beam"]["gruneisen"] = UNIT_PROTONS, 1.0
        self.problem = scene_nd.build_problem(unit)
        st = self.problem.state
        g = float(cfg["gravity"])
        top = np.asarray(self.problem.meta["surface_height"])
        P_rest = float(cfg["material"]["rho0"]) * g * (top - np.asarray(st.x[:, 1]))
        m = cfg["material"]
        theta0 = {"gamma": m["gamma"], "n": m["n"], "c0": m["c0"], "gruneisen": cfg["beam"]["gruneisen"]}
        dt = st.x.dtype
        self.arrays = _Arrays(st.x, st.V, st.m, jnp.asarray(P_rest, dt),
                              (st.P - jnp.asarray(P_rest, dt)) / UNIT_PROTONS,
                              {k: jnp.asarray(float(v), dt) for k, v in theta0.items()},
                              jnp.asarray(float(np.asarray(st.x[:, 1]).max()), dt))
        self.intensity0 = float(cfg["beam"]["protons_per_pulse"])
        nm = cfg["numerics"]
        self.numerics = dict(order=nm["order"], cfl=nm["cfl"], limiter=nm["limiter"], closure=nm["closure"],
                             kappa=nm["kappa"], dissipation=nm["dissipation"], jump_ratio=nm["jump_ratio"],
                             pair_radius=scene_nd.pair_radius_rule(nm), reference_pressure=nm["reference_pressure"])
        self.t_end = float(cfg["scene"]["t_end"])
        self.plan = None

    @property
    def theta0(self) -> dict:
        return {k: float(v) for k, v in self.arrays.theta0.items()}

    def problem_at(self, theta: Mapping, intensity: float):
        """The forward :class:`~lpjax.solver_nd.ProblemND` at coefficients ``theta``
        (missing ones from the scene) and one intensity."""
        import dataclasses

        th = {**self.theta0, **{k: float(v) for k, v in theta.items()}}
        st = _state(self.arrays, th, intensity)
        return dataclasses.replace(self.problem, state=st, eos=_material(self.cfg, th))

    def make_plan(self, theta: Mapping, intensities, **margins):
        """Buffers for every row: planned at the largest intensity (the fastest flow, the
        most steps), with margins (:func:`lpjax.adjoint.plan`)."""
        kw = dict(step_margin=1.5, pair_margin=1.5, capacity_multiplier=2.0, box_margin=0.5)
        kw.update(margins)
        self.plan, fwd = adjoint.plan(self.problem_at(theta, float(np.max(intensities))), self.t_end,
                                      **self.numerics, **kw)
        return self.plan, fwd

    def predict(self, theta: Mapping, intensity):
        """(splash_velocity, lift_height) and the rollout's Status, differentiable in
        theta (a dict of arrays; missing coefficients from the scene)."""
        if self.plan is None:
            raise RuntimeError("call make_plan before predict (the buffers come from a forward run)")
        return _predict(self.arrays, self.plan, self.cfg["material"]["rho0"], dict(theta),
                        jnp.asarray(intensity, self.arrays.x.dtype))


def _material(cfg, th):
    from .materials import TungstenPowder

    return TungstenPowder(gamma=th["gamma"], rho0=cfg["material"]["rho0"], n=th["n"], c0=th["c0"])


def _state(a: _Arrays, th, intensity):
    P = a.P_rest + th["gruneisen"] * intensity * a.q1
    return Particles(a.x, a.V, jnp.zeros_like(a.x), P, a.m)


def _predict(a: _Arrays, plan, rho0, theta, intensity):
    th = {**a.theta0, **theta}
    s, status = adjoint.rollout(_state(a, th, intensity), _material({"material": {"rho0": rho0}}, th), plan)
    return jnp.stack([jnp.max(s.u[:, 1]), jnp.max(s.x[:, 1]) - a.y_top]), status


def _row_pullback(theta, arrays, plan, rho0, intensity, cotangent):
    """Both OBSERVABLES, their Jacobian with respect to all four coefficients theta =
    (gamma, n, c0, gruneisen) contracted with ``cotangent`` (one reverse-mode pullback,
    whatever the number of coefficients), and the status: one compiled function for
    every row, iteration, choice of fitted parameters and of outputs.

    The cotangent is an argument, so one output's Jacobian row (cotangent e_i) and
    another's come from the same program, one pullback each. ``jax.jacrev`` over the
    outputs would build a second program, its pullback vmapped over the batch of
    outputs: tracing the batched backward pass of the checkpointed loop made it 15%
    dearer to build than one pullback (trace and lower 50 s against 43 s, XLA compile 56 s
    against 48 s on the test scene; docs/calibration.md), and it is compiled besides."""
    def f(th):
        return _predict(arrays, plan, rho0, dict(zip(PARAMETERS, th)), intensity)

    y, pullback, status = jax.vjp(f, theta, has_aux=True)
    return y, pullback(cotangent)[0], status


def _jacobian(fn, args, outputs):
    """Run the compiled pullback ``fn`` (:func:`_row_pullback` or :func:`_rows_pullback`)
    once per output with its unit cotangent e_i: (y of the ``outputs`` (..., n_out), their
    Jacobian rows (..., n_out, 4), the Status)."""
    outputs = [int(o) for o in outputs]
    if not outputs or any(not 0 <= o < len(OBSERVABLES) for o in outputs):
        raise ValueError(f"outputs must be indices into {OBSERVABLES}; got {tuple(outputs)}")
    eye = np.eye(len(OBSERVABLES))
    runs = [_compiled(fn)(*args, jnp.asarray(eye[o], args[0].dtype)) for o in outputs]
    y, status = runs[0][0], runs[0][2]
    return np.asarray(y)[..., outputs], np.stack([np.asarray(g) for _, g, _ in runs], axis=-2), status


_COMPILED = {}


def _compiled(fn):
    """``fn`` under ``eqx.filter_jit`` with lpjax's compiler options (:mod:`lpjax.compiler`),
    built at the first call (the options look up the backend) and kept: every row and
    iteration shares one compiled function."""
    if fn not in _COMPILED:
        _COMPILED[fn] = eqx.filter_jit(fn, compiler_options=compiler.options())
    return _COMPILED[fn]


def row_jacobian(model: "SplashModel", theta: Mapping, intensity: float, outputs=(0,)):
    """Host wrapper of the shared compiled pullback: (y of the ``outputs``, dy/dtheta as a
    dict of (n_out,) per coefficient, Status) at coefficients ``theta`` (missing ones: the
    scene's); one pullback run per output."""
    y, J, status = _jacobian(_row_pullback, _row_inputs(model, theta, intensity), outputs)
    return y, {k: J[:, i] for i, k in enumerate(PARAMETERS)}, status


def _row_inputs(model: "SplashModel", theta: Mapping, intensity):
    """The compiled row functions' arguments: all four coefficients (missing ones: the
    scene's) as one vector, the arrays, the plan, rho0 and the intensity (or intensities)."""
    th = {**model.theta0, **{k: float(v) for k, v in theta.items()}}
    dt = model.arrays.x.dtype
    return (jnp.asarray([th[k] for k in PARAMETERS], dt), model.arrays, model.plan,
            float(model.cfg["material"]["rho0"]), jnp.asarray(intensity, dt))


# ----------------------------------------------------------------------------- fit
def gauss_newton(damping: float = 1e-3) -> optax.GradientTransformationExtraArgs:
    """optax transformation: the Levenberg-Marquardt step -(H + lambda diag H)^-1 g from the
    Gauss-Newton matrix H = J^T W J passed as ``gn_matrix`` (and ``damping``, overriding
    the initial value) to ``update``."""
    def init(params):
        return optax.EmptyState()

    def update(updates, state, params=None, *, gn_matrix, damping=damping, **extra):
        H = jnp.asarray(gn_matrix)
        A = H + damping * jnp.diag(jnp.maximum(jnp.diag(H), 1e-12 * jnp.max(jnp.diag(H)) + 1e-300))
        return -jnp.linalg.solve(A, updates), state

    return optax.GradientTransformationExtraArgs(init, update)


@dataclass
class FitResult:
    names: tuple
    theta: dict
    sigma: dict
    correlation: list
    covariance: list
    loss_history: list
    chi2: float
    dof: int
    iterations: int
    wall_time: float
    predictions: dict
    holdout: list
    holdout_error: dict
    measurements: Measurements
    theta_start: dict
    evaluations: int
    unidentifiable: list = field(default_factory=list)
    condition: float = 1.0  # of the Gauss-Newton matrix in relative units
    weakest: dict = field(default_factory=dict)  # its least-determined direction

    def summary(self) -> dict:
        m = self.measurements
        return {
            "parameters": list(self.names), "fitted": self.theta, "sigma": self.sigma,
            "correlation": self.correlation, "covariance": self.covariance,
            "start": self.theta_start, "chi2": self.chi2, "dof": self.dof,
            "loss_history": self.loss_history, "iterations": self.iterations,
            "evaluations": self.evaluations, "wall_time_s": self.wall_time,
            "unidentifiable": self.unidentifiable, "condition": self.condition,
            "weakest_direction": self.weakest,
            "rows": [{"protons_per_pulse": float(m.intensity[k]),
                      "measured": float(m.splash_velocity[k]), "uncertainty": float(m.uncertainty[k]),
                      "predicted": float(self.predictions["splash_velocity"][k]),
                      "predicted_lift": float(self.predictions["lift_height"][k]),
                      "held_out": k in self.holdout} for k in range(m.n)],
            "holdout_error": self.holdout_error, "source": m.source,
        }


def _residuals(y, J, data: Measurements, rows):
    """Weighted residuals r and their Jacobian (rows of W^(1/2) (pred - obs))."""
    r, Jr = [], []
    for k in rows:
        r.append((y[k][0] - data.splash_velocity[k]) / data.uncertainty[k])
        Jr.append(J[k][0] / data.uncertainty[k])
        if data.lift_height is not None and np.isfinite(data.lift_height[k]):
            r.append((y[k][1] - data.lift_height[k]) / data.lift_uncertainty[k])
            Jr.append(J[k][1] / data.lift_uncertainty[k])
    return np.asarray(r), np.asarray(Jr)


def _rows_pullback(theta, arrays, plan, rho0, intensities, cotangent):
    """:func:`_row_pullback` for every row at once: ``jax.vmap`` over the intensities (one
    simulation per row, each with its own CFL steps; the batched loop runs until the
    slowest row is done, the others masked)."""
    return jax.vmap(lambda I: _row_pullback(theta, arrays, plan, rho0, I, cotangent))(intensities)


def rows_jacobian(model: "SplashModel", theta: Mapping, intensities, outputs=(0,)):
    """Host wrapper of the vmapped rows: (y (R, n_out), dy/dtheta as a dict of (R, n_out)
    per coefficient, the batched Status); one batched pullback run per output."""
    y, J, status = _jacobian(_rows_pullback, _row_inputs(model, theta, intensities), outputs)
    return y, {k: J[:, :, i] for i, k in enumerate(PARAMETERS)}, status


ROWS = ("sequential", "vmap")


def _row_in_z(y, J, params, dT, outputs):
    """One row's predictions (v, h; h NaN when not computed) and their Jacobian in the
    unconstrained z of the fitted ``params`` (dT = dtheta/dz)."""
    Jz = np.stack([J[p.name] for p in params], axis=-1) * dT[None, :]
    if len(outputs) == 1:
        y, Jz = np.append(y, np.nan), np.vstack([Jz, np.full_like(Jz, np.nan)])
    return y, Jz


def fit(model: SplashModel, data: Measurements, names: Sequence[str], *, start: Mapping | None = None,
        bounds: Mapping | None = None, iterations: int = 20, method: str = "gauss-newton",
        learning_rate: float = 0.05, holdout: Sequence[int] = (), tol: float = 1e-6,
        progress: bool = True, rows: str = "sequential") -> FitResult:
    """Fit ``names`` to ``data`` (module docstring); rows in ``holdout`` are left out of the
    fit and their prediction error is reported.

    Args:
        start: initial coefficients (default: the scene's).
        iterations: optimiser steps at most; stops earlier when the relative decrease of
            the loss over an accepted step is below ``tol``.
        method: "gauss-newton" or "adam".
        rows: "sequential" (default): one compiled row function run row after row;
            "vmap": all rows in one vmapped simulation (:func:`rows_jacobian`). On this
            project's 2-core CPU both take the same time (docs/calibration.md), and the
            batch holds every row's checkpoints at once; it is meant for an accelerator.
    """
    if rows not in ROWS:
        raise ValueError(f"rows must be one of {', '.join(ROWS)}; got {rows!r}")
    params = parameters(names, bounds)
    if method not in ("gauss-newton", "adam"):
        raise ValueError(f"method must be 'gauss-newton' or 'adam'; got {method!r}")
    if not (isinstance(iterations, int) and iterations >= 0):
        raise ValueError(f"iterations must be an integer >= 0; got {iterations!r}")
    holdout = sorted({int(k) for k in holdout})
    if any(k < 0 or k >= data.n for k in holdout):
        raise ValueError(f"holdout rows must be in [0, {data.n}); got {holdout}")
    train = [k for k in range(data.n) if k not in holdout]
    if not train:
        raise ValueError("every row is held out: nothing to fit")
    theta_start = {**model.theta0, **{k: float(v) for k, v in (start or {}).items()}}
    unknown = [k for k in (start or {}) if k not in PARAMETERS]
    if unknown:
        raise ValueError(f"unknown start parameter(s) {unknown}; valid: {', '.join(PARAMETERS)}")
    z = jnp.asarray([p.inverse(theta_start[p.name]) for p in params], model.arrays.x.dtype)
    if model.plan is None:
        model.make_plan(theta_start, data.intensity)
    outputs = (0, 1) if data.lift_height is not None else (0,)
    evals = {"n": 0}

    def evaluate(z):
        """Predictions (v, h) per row (h NaN when not computed) and d(v, h)/dz."""
        th = {**theta_start, **{p.name: float(p.forward(z[i])) for i, p in enumerate(params)}}
        dT = np.asarray([float(jax.grad(p.forward)(z[i])) for i, p in enumerate(params)])
        ys, Js = [], []
        for group in ([[k] for k in range(data.n)] if rows == "sequential" else [list(range(data.n))]):
            for attempt in range(3):
                if rows == "sequential":
                    batch = [(group[0], *row_jacobian(model, th, data.intensity[group[0]], outputs))]
                else:
                    yb, Jb, sb = rows_jacobian(model, th, data.intensity[group], outputs)
                    batch = [(i, yb[n], {k: Jb[k][n] for k in Jb}, jax.tree.map(lambda a, n=n: a[n], sb))
                             for n, i in enumerate(group)]
                try:
                    for i, _, _, status in batch:
                        adjoint.check(status, f"calibration run (row {i})")
                    break
                except adjoint.CapacityError:
                    if attempt == 2:
                        raise
                    model.make_plan(th, data.intensity, step_margin=2.0 + attempt,
                                    pair_margin=2.0 + attempt, capacity_multiplier=2.5 + attempt)
            for _, y, J, _ in batch:
                ys_k, Jz = _row_in_z(y, J, params, dT, outputs)
                ys.append(ys_k)
                Js.append(Jz)
        evals["n"] += data.n
        return ys, Js

    opt = gauss_newton() if method == "gauss-newton" else optax.adam(learning_rate)
    opt_state = opt.init(z)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=iterations, desc="calibrate", unit="it", dynamic_ncols=True)
    w0 = _time.perf_counter()
    ys, Js = evaluate(z)
    r, Jr = _residuals(ys, Js, data, train)
    loss = 0.5 * float(r @ r)
    history = [loss]
    lam, it = 1e-3, 0
    try:
        for it in range(1, iterations + 1):
            g = jnp.asarray(Jr.T @ r)
            if method == "gauss-newton":
                upd, opt_state = opt.update(g, opt_state, z, gn_matrix=jnp.asarray(Jr.T @ Jr), damping=lam)
            else:
                upd, opt_state = opt.update(g, opt_state, z)
            z_new = optax.apply_updates(z, upd)
            ys_new, Js_new = evaluate(z_new)
            r_new, Jr_new = _residuals(ys_new, Js_new, data, train)
            loss_new = 0.5 * float(r_new @ r_new)
            accepted = method == "adam" or loss_new <= loss
            if accepted:
                decrease = (loss - loss_new) / max(loss, 1e-300)
                z, ys, Js, r, Jr, loss = z_new, ys_new, Js_new, r_new, Jr_new, loss_new
                lam = max(lam / 3.0, 1e-9)
            else:
                lam *= 4.0
                decrease = None
                step = float(jnp.linalg.norm(upd))
                if lam > 1e8 or step <= 1e-12 * (1.0 + float(jnp.linalg.norm(z))):
                    break  # no step lowers the loss, or the steps are at round-off: converged
            history.append(loss)
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"loss {loss:.4g}" + ("" if accepted else " (step undone)"))
            if accepted and decrease is not None and 0 <= decrease < tol:
                break
            if loss <= 1e-24 * history[0]:  # the data are fitted to round-off
                break
    finally:
        if bar is not None:
            bar.close()
    wall = _time.perf_counter() - w0

    theta = {p.name: float(p.forward(z[i])) for i, p in enumerate(params)}
    # Laplace / Gauss-Newton covariance in the physical parameters: J_theta = J_z / T'(z)
    dT = np.asarray([float(jax.grad(p.forward)(z[i])) for i, p in enumerate(params)])
    Jt = Jr / dT[None, :]
    H = Jt.T @ Jt
    cov, unident, cond, weakest = _covariance(H, theta)
    sig = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sig, sig)
    corr[~np.isfinite(corr)] = np.nan
    preds = {"splash_velocity": [float(y[0]) for y in ys], "lift_height": [float(y[1]) for y in ys]}
    hold = {}
    if holdout:
        err = np.asarray([preds["splash_velocity"][k] - data.splash_velocity[k] for k in holdout])
        hold = {"rows": holdout, "error": err.tolist(),
                "normalised": (err / data.uncertainty[holdout]).tolist(),
                "rms": float(np.sqrt(np.mean(err ** 2)))}
    n_obs = len(r)
    return FitResult(tuple(p.name for p in params), theta,
                     {n: float(s) for n, s in zip(theta, sig)}, _plain(corr), _plain(cov), history,
                     float(r @ r), n_obs - len(params), it, wall, preds, holdout, hold, data,
                     theta_start, evals["n"], unident, cond, weakest)


UNIDENTIFIABLE = 1e-8  # eigenvalue of the relative Gauss-Newton matrix, below this times the largest


def _covariance(H, theta):
    """(J^T W J)^-1 in physical units from the eigen-decomposition of the matrix in
    relative units, H_rel = D H D with D = diag(theta) (so that the test below does not
    depend on the parameters' units). A direction whose eigenvalue is below UNIDENTIFIABLE
    times the largest is not constrained by the data: the parameters it involves get an
    infinite variance, and the direction (in relative units) is reported.

    Returns (covariance, list of unidentifiable directions, condition number, weakest
    direction)."""
    names = list(theta)
    D = np.asarray([abs(theta[k]) if theta[k] != 0 else 1.0 for k in names])
    w, U = np.linalg.eigh(H * np.outer(D, D))
    wmax = max(float(w.max()), 1e-300)
    keep = w > UNIDENTIFIABLE * wmax
    inv = np.where(keep, 1.0 / np.where(keep, w, 1.0), 0.0)
    cov = (U * inv[None, :]) @ U.T * np.outer(D, D)
    bad = np.any(np.abs(U[:, ~keep]) > 1e-3, axis=1)
    cov[bad, :] = np.inf
    cov[:, bad] = np.inf
    unident = [dict(zip(names, U[:, k].round(6).tolist())) for k in np.flatnonzero(~keep)]
    cond = float(wmax / max(float(w.min()), 1e-300))
    return cov, unident, cond, dict(zip(names, U[:, 0].round(6).tolist()))


def _plain(a):
    return [[None if not np.isfinite(v) else float(v) for v in row] for row in np.asarray(a)]


# ----------------------------------------------------------------------------- outputs
def write_outputs(result: FitResult, out_dir) -> dict:
    """Write ``fit.json``, ``loss.png`` and ``predicted_vs_measured.png`` to ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summ = result.summary()
    (out / "fit.json").write_text(json.dumps(summ, indent=1))
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.semilogy(range(len(result.loss_history)), np.maximum(result.loss_history, 1e-300), "o-")
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss  (1/2 chi^2)")
    ax.set_title("calibration loss")
    fig.tight_layout()
    fig.savefig(out / "loss.png", dpi=120)
    plt.close(fig)
    m = result.measurements
    fig, ax = plt.subplots(figsize=(5.5, 4))
    held = np.isin(np.arange(m.n), result.holdout)
    for mask, style, lab in ((~held, "o", "fitted rows"), (held, "s", "held out")):
        if mask.any():
            ax.errorbar(m.intensity[mask], m.splash_velocity[mask], yerr=m.uncertainty[mask],
                        fmt=style, color="k" if lab == "fitted rows" else "tab:red", capsize=3,
                        label=f"measured ({lab})")
    order = np.argsort(m.intensity)
    ax.plot(m.intensity[order], np.asarray(result.predictions["splash_velocity"])[order], "x-",
            color="tab:blue", label="model at the fit")
    ax.set_xlabel("protons per pulse")
    ax.set_ylabel("splash velocity (m/s)")
    ax.set_title(", ".join(f"{k} = {v:.4g}" for k, v in result.theta.items()))
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "predicted_vs_measured.png", dpi=120)
    plt.close(fig)
    return summ
