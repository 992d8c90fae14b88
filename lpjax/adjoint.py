"""Differentiable 2D/3D LP runs: the Strang-split step as a diffrax solver.

:func:`lpjax.solver_nd.run` is a host loop of compiled chunks that reallocates neighbour
buffers when they are outgrown; a gradient cannot cross a reallocation. A differentiated
run therefore takes its buffers from a forward pass (:func:`plan`): one jax-md neighbour
set whose box covers the whole trajectory and whose capacity has head room, and the pair
capacity K with a margin. :func:`rollout` then integrates with
``diffrax.diffeqsolve``:

* :class:`LPSolver` is a diffrax solver whose ``step(t0, t1)`` is one LP step
  (:func:`lpjax.sweep.step`, dt = t1 - t0) followed by the jax-md list update; its solver
  state carries the neighbour set, the sweep parity (alternated each step, as the forward
  run does) and a status word.
* :class:`CFLController` is a step-size controller whose next step is the CFL step of the
  new state (:func:`lpjax.sweep.stable_dt`), computed by the solver and carried in the
  state as ``dt_next``; diffrax clamps the last step onto t1. The step size depends on the
  state, and the gradient follows that dependence (a finite difference of the run sees it
  too).
* ``diffrax.RecursiveCheckpointAdjoint`` differentiates the loop with online
  checkpointing (treeverse): memory grows with the number of checkpoints, not the number
  of steps (docs/calibration.md measures both).

Nothing is dropped silently: a step that overflows a buffer (jax-md's, the K pair slots,
a search radius beyond the cutoff, a particle leaving the cell-list box), goes non-finite
or leaves a particle non-physical is not taken; the run jumps to t1 with the last good
state and the status says what happened, at which step and particle. :func:`check` raises
the matching error on the host (``value_and_grad`` callers check the returned status).

The discrete choices inside the step (stencil selection, limiter switches, upwind side,
the cavitation threshold) carry no gradient; the continuous dependence through the
states they select does. The limiter's divisions are guarded with double ``where``
(lpjax.limiter), so no NaN enters the backward pass.
"""
from __future__ import annotations

import math
from typing import ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import neighbours, sweep
from .errors import LPError, NonFiniteStateError, NonPhysicalStateError
from .geometry import CLOSURE_ITERS
from .pairs import PAIR_RADIUS, STEP_SLACK, check_kappa, check_pair_radius, search_radius
from .solver import check_numerics, normalize_limiter
from .solver_nd import CUTOFF_MARGIN, FIELDS, _gravity, step_failure
from .state import Particles

OK, NONFINITE, NONPHYSICAL, CAPACITY, MAX_STEPS = 0, 1, 2, 3, 4


class CapacityError(LPError):
    """A buffer allocated for a differentiated run was outgrown (it cannot be regrown
    inside a gradient): plan again with more head room."""


class Plan(eqx.Module):
    """Fixed buffers and settings of a differentiated run (from :func:`plan`)."""

    nset: neighbours.NeighbourSet
    K: int = eqx.field(static=True)
    max_steps: int = eqx.field(static=True)
    t_end: float = eqx.field(static=True)
    order: int = eqx.field(static=True)
    cfl: float = eqx.field(static=True)
    limiter: str = eqx.field(static=True)
    closure: int = eqx.field(static=True)
    box: tuple | None = eqx.field(static=True)
    surfaces: bool = eqx.field(static=True)
    walls: object = eqx.field(static=True)
    gravity: tuple | None = eqx.field(static=True)
    forward_steps: int = eqx.field(static=True)
    kappa: float | None = eqx.field(static=True, default=None)
    dissipation: str = eqx.field(static=True, default="axis")
    jump_ratio: float = eqx.field(static=True, default=sweep.JUMP_RATIO)
    pair_radius: str | float = eqx.field(static=True, default=PAIR_RADIUS)
    reference_pressure: str = eqx.field(static=True, default=sweep.REFERENCE_PRESSURE)


class LPState(eqx.Module):
    """diffrax's y: the particles and the CFL step the next step will take."""

    particles: Particles
    dt_next: jnp.ndarray


class SolverState(eqx.Module):
    nset: neighbours.NeighbourSet
    parity: jnp.ndarray
    code: jnp.ndarray  # OK, NONFINITE, NONPHYSICAL or CAPACITY (latched at the first failure)
    fail_step: jnp.ndarray
    fail_particle: jnp.ndarray
    fail_field: jnp.ndarray
    steps: jnp.ndarray
    max_pairs: jnp.ndarray


def plan(problem, t_end: float, *, order: int = 2, cfl: float = 0.4, limiter="extremum",
         closure: int = CLOSURE_ITERS, step_margin: float = 1.25, pair_margin: float = 1.5,
         capacity_multiplier: float = 2.0, box_margin: float = 0.25, kappa: float | None = None,
         dissipation: str = "axis", jump_ratio: float = sweep.JUMP_RATIO,
         pair_radius: str | float = PAIR_RADIUS, reference_pressure: str = sweep.REFERENCE_PRESSURE):
    """Run ``problem`` forward (:func:`lpjax.solver_nd.run`) and size a differentiated run.

    The forward run has no intermediate output times, so that its steps are the ones
    :func:`rollout` takes (the two agree to rounding). The cell-list box covers the
    particles' extent at the start and the end, grown by ``box_margin`` of its size on each
    side; its cutoff covers the larger search radius of the two states (times
    CUTOFF_MARGIN); jax-md's buffer has ``capacity_multiplier``
    head room; K is ``pair_margin`` times the largest pair count and ``max_steps``
    ``step_margin`` times the forward run's steps (plus 16). ``kappa`` (the search radius
    in local spacings), ``dissipation``, ``jump_ratio``, ``pair_radius`` and
    ``reference_pressure``: as :func:`lpjax.solver_nd.run`'s. The cutoff covers every pair radius the rule allows
    (R_ij <= max_j r_j).
    A run with other parameters (a gradient's neighbourhood, or a calibration's iterates) may need
    more; it says so (:class:`CapacityError`) rather than drop anything.

    Returns:
        (Plan, the forward :class:`lpjax.solver_nd.ResultND`).
    """
    from .solver_nd import run

    check_numerics(t_end, order, None, cfl)
    if problem.box is not None:
        raise ValueError("lpjax.adjoint plans free-space runs (walls and free surfaces); a "
                         "periodic box is not supported in a differentiated run yet")
    if getattr(problem, "pulse", None) is not None:
        raise ValueError("lpjax.adjoint differentiates runs whose pulse is instantaneous (in the initial "
                         "pressure); a pulse with a length (beam.pulse_length > 0) is not supported yet")
    if not (step_margin >= 1.0 and pair_margin >= 1.0 and box_margin >= 0.0):
        raise ValueError("step_margin and pair_margin must be >= 1 and box_margin >= 0; got "
                         f"{step_margin}, {pair_margin}, {box_margin}")
    dim = problem.state.dim
    kappa = check_kappa(kappa)
    jump_ratio = sweep.check_jump_ratio(jump_ratio)
    pair_radius = check_pair_radius(pair_radius)
    sweep.check_reference_pressure(reference_pressure)
    fwd = run(problem, t_end, order=order, cfl=cfl, limiter=limiter, closure=closure, kappa=kappa,
              dissipation=dissipation, jump_ratio=jump_ratio, pair_radius=pair_radius,
              reference_pressure=reference_pressure)
    x0, x1 = np.asarray(problem.state.x), np.asarray(fwd.state.x)
    lo, hi = np.minimum(x0.min(0), x1.min(0)), np.maximum(x0.max(0), x1.max(0))
    lo, hi = lo - box_margin * (hi - lo), hi + box_margin * (hi - lo)
    r = max(float(np.max(search_radius(s.volume, dim, kappa))) for s in (problem.state, fwd.state))
    radius = CUTOFF_MARGIN * STEP_SLACK * r
    nset = neighbours.allocate(problem.state.x, radius, capacity_multiplier=capacity_multiplier,
                               bounds=(lo, hi))
    K = max(8, int(math.ceil(pair_margin * fwd.diagnostics["max_pairs"])) + 2)
    p = Plan(nset, K, int(math.ceil(step_margin * fwd.steps)) + 16, float(t_end), int(order),
             float(cfl), normalize_limiter(limiter), int(closure), None, bool(problem.surfaces),
             problem.walls, _gravity(problem.gravity, dim), int(fwd.steps), kappa, dissipation, jump_ratio,
             pair_radius, reference_pressure)
    return p, fwd


class LPSolver(diffrax.AbstractSolver):
    """One LP Strang step per diffrax step (module docstring); the vector field is unused."""

    plan: Plan

    term_structure: ClassVar = diffrax.AbstractTerm
    interpolation_cls: ClassVar = diffrax.LocalLinearInterpolation

    def order(self, terms):
        return self.plan.order

    def init(self, terms, t0, t1, y0, args):
        i0 = jnp.zeros((), jnp.int32)
        return SolverState(args[1], i0, i0, i0, i0, i0, i0, i0)

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        p, eos, st = self.plan, args[0], solver_state
        state = y0.particles
        dt = t1 - t0
        active = st.code == OK
        cand = neighbours.candidates(st.nset)
        new, info = sweep.step(state, eos, cand, dt, st.parity,
                               order=p.order, limiter=p.limiter, K=p.K, box=None,
                               surfaces=p.surfaces, closure=p.closure, walls=p.walls,
                               gravity=p.gravity,
                               base=sweep.step_pairs(state, cand, p.K, None, p.kappa, p.pair_radius),
                               kappa=p.kappa, dissipation=p.dissipation, jump_ratio=p.jump_ratio,
                               pair_radius=p.pair_radius, reference_pressure=p.reference_pressure,
                               scan_sweeps=False)  # reverse mode is faster through unrolled sweeps
        r1 = search_radius(new.volume, new.x.shape[1], p.kappa)
        reach = STEP_SLACK * jnp.max(r1)  # what the next step's pairs need, at most (pairs.step_reach)
        nset1 = neighbours.update(st.nset, new.x, reach)
        lo = jnp.asarray(st.nset.origin, new.x.dtype)
        hi = lo + jnp.asarray(st.nset.box, new.x.dtype)
        overflow = (neighbours.overflowed(nset1) | (info.pair_count > p.K)
                    | (reach > st.nset.cutoff)
                    | jnp.any(new.x < lo) | jnp.any(new.x >= hi))
        nonfinite, broken, part, nonfinite_first, field = step_failure(info, new, p.walls)  # as solver_nd
        code = jnp.where(overflow, CAPACITY,
                         jnp.where(nonfinite | jnp.any(broken), jnp.where(nonfinite_first, NONFINITE, NONPHYSICAL), OK))
        fail = active & (code != OK)
        ok = active & ~fail
        sel = lambda a, b: jax.tree.map(lambda u, v: jnp.where(ok, u, v), a, b)  # noqa: E731
        state1, nset_out = sel(new, state), sel(nset1, st.nset)
        i32 = lambda v: jnp.asarray(v, jnp.int32)  # noqa: E731
        st1 = SolverState(nset_out, i32(jnp.where(ok, 1 - st.parity, st.parity)),
                          i32(jnp.where(fail, code, st.code)),
                          i32(jnp.where(fail, st.steps + 1, st.fail_step)),
                          i32(jnp.where(fail, part, st.fail_particle)),
                          i32(jnp.where(fail, field, st.fail_field)),
                          i32(st.steps + ok), i32(jnp.maximum(st.max_pairs, info.pair_count)))
        dt_next = sweep.stable_dt(state1, eos, sweep.step_pairs(state1, neighbours.candidates(nset_out), p.K, None,
                                                                p.kappa, p.pair_radius), p.cfl, None, p.kappa)
        # after a failure the run ends at once (the clamp lands the next step on t1)
        dt_next = jnp.where(active & ok, dt_next, jnp.asarray(2.0 * p.t_end, dt_next.dtype))
        y1 = LPState(state1, dt_next)
        return y1, None, dict(y0=y0, y1=y1), st1, diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args):
        raise NotImplementedError("an LP step is not a vector field")


class CFLController(diffrax.AbstractStepSizeController):
    """Next step = the CFL step of the state just computed (``LPState.dt_next``)."""

    def wrap(self, direction):
        return self

    def init(self, terms, t0, t1, y0, dt0, args, func, error_order):
        return t0 + y0.dt_next, None

    def adapt_step_size(self, t0, t1, y0, y1_candidate, args, y_error, error_order, controller_state):
        return (jnp.array(True), t1, t1 + y1_candidate.dt_next, jnp.array(False), None,
                diffrax.RESULTS.successful)


class Status(eqx.Module):
    """What a rollout did: ``code`` (OK, NONFINITE, NONPHYSICAL, CAPACITY, MAX_STEPS), the failing
    step, particle and field (index into FIELDS), steps taken, largest pair count, t."""

    code: jnp.ndarray
    fail_step: jnp.ndarray
    fail_particle: jnp.ndarray
    fail_field: jnp.ndarray
    steps: jnp.ndarray
    max_pairs: jnp.ndarray
    t: jnp.ndarray


CHECKPOINT_MEMORY = 2**30  # bytes the stored checkpoints may take with checkpoints="auto"


def auto_checkpoints(state: Particles, p: Plan, memory: float = CHECKPOINT_MEMORY) -> int:
    """As many checkpoints as ``memory`` holds (one carries the particles, the neighbour
    set and the solver state), at most ``p.max_steps - 1`` and at least 2. A run stops
    before ``max_steps`` (the plan's step margin), so ``max_steps - 1`` checkpoints store
    every step it takes and none is recomputed twice.

    Why not ``max_steps``: equinox (0.13.8) then takes a fast path in its checkpointed
    backward pass (``checkpoints == max_steps``) that gave a wrong gradient when the
    pullback was vmapped (``jax.jacrev``): -39.4 against 0.0807 for d v / d Gamma of the
    small powder scene at 2e11 protons, where ``jax.grad`` of the same run, and jacrev
    with 61 or 107 checkpoints, agree with forward mode (docs/calibration.md)."""
    leaves = jax.tree.leaves((state, p.nset))
    per = sum(int(np.prod(a.shape)) * jnp.dtype(a.dtype).itemsize for a in leaves) + 256
    return int(max(2, min(p.max_steps - 1, memory // per)))


def rollout(state: Particles, eos, p: Plan, *, checkpoints: int | None | str = "auto",
            progress: bool = False):
    """Integrate ``state`` to ``p.t_end`` with fixed buffers; differentiable in ``state``
    and ``eos`` (jax.grad, jax.jacrev).

    Args:
        state, eos: initial particles and material (their arrays may be traced).
        p: the :class:`Plan` (its neighbour set was allocated for this problem).
        checkpoints: diffrax.RecursiveCheckpointAdjoint's number of checkpoints.
            "auto" (default): :func:`auto_checkpoints`, every step when CHECKPOINT_MEMORY
            holds them (the backward pass then recomputes each step once); an integer
            (at most ``p.max_steps - 1`` are used, see :func:`auto_checkpoints`); None:
            diffrax's default for ``p.max_steps`` (about log2 of it: least memory, each
            step recomputed about log2(max_steps) times; docs/calibration.md).
        progress: a tqdm bar over time (diffrax.TqdmProgressMeter).

    Returns:
        (final Particles, :class:`Status`); call :func:`check` on the status outside
        tracing.
    """
    if state.n != p.nset.idx.shape[0]:
        raise ValueError(f"the plan was made for {p.nset.idx.shape[0]} particles; the state has {state.n}")
    if checkpoints == "auto":
        checkpoints = auto_checkpoints(state, p)
    elif checkpoints is not None:
        if not (isinstance(checkpoints, (int, np.integer)) and checkpoints >= 1):
            raise ValueError(f"checkpoints must be 'auto', None or an integer >= 1; got {checkpoints!r}")
        checkpoints = int(min(checkpoints, max(1, p.max_steps - 1)))  # see auto_checkpoints
    dt0 = sweep.stable_dt(state, eos, sweep.step_pairs(state, neighbours.candidates(p.nset), p.K, None, p.kappa,
                                                       p.pair_radius),
                          p.cfl, None, p.kappa)
    dtype = state.x.dtype
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, y, args: y), LPSolver(p), jnp.asarray(0.0, dtype),
        jnp.asarray(p.t_end, dtype), None, LPState(state, dt0), args=(eos, p.nset),
        stepsize_controller=CFLController(),
        saveat=diffrax.SaveAt(t1=True, solver_state=True), max_steps=p.max_steps,
        adjoint=diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints),
        progress_meter=diffrax.TqdmProgressMeter() if progress else diffrax.NoProgressMeter(),
        throw=False)
    s = sol.solver_state
    final = jax.tree.map(lambda a: a[0], sol.ys.particles)
    code = jnp.where((s.code == OK) & (sol.result == diffrax.RESULTS.max_steps_reached),
                     MAX_STEPS, s.code).astype(jnp.int32)
    return final, Status(code, s.fail_step, s.fail_particle, s.fail_field, s.steps,
                         s.max_pairs, sol.ts[0])


def check(status: Status, what: str = "differentiated run") -> None:
    """Raise the error a non-OK status stands for (host side, concrete values)."""
    code = int(status.code)
    if code == OK:
        return
    step, t, part = int(status.fail_step), float(status.t), int(status.fail_particle)
    if code == NONFINITE:
        raise NonFiniteStateError(step, t, part, FIELDS[int(status.fail_field)])
    if code == NONPHYSICAL:
        raise NonPhysicalStateError(step, t, part, f"in the {what}: V <= 0, P below the EOS "
                                    "floor or behind a wall")
    if code == MAX_STEPS:
        raise CapacityError(f"the {what} took its {int(status.steps)} steps (the plan's max_steps) "
                            f"and stopped at t = {t:.6g}: plan again with a larger step_margin")
    raise CapacityError(
        f"the {what} outgrew a buffer sized by lpjax.adjoint.plan at step {step} (jax-md "
        f"list, K pair slots or the cell-list box; largest pair count {int(status.max_pairs)}): "
        "plan again with larger capacity_multiplier, pair_margin or box_margin")
