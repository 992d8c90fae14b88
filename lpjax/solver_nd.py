"""Time integration in 2D and 3D: jitted Strang-split LP steps in ``lax.scan`` chunks, with
neighbour sets that are checked on the host and reallocated, never silently truncated.

Each chunk is one compiled scan. Every step finds its pair set once
(:func:`lpjax.sweep.step_pairs`), takes the CFL step over it (:func:`lpjax.sweep.stable_dt`,
clamped to land on the next output time), runs the Strang sweeps on it and updates the
jax-md list (a no-op unless a particle moved more than half the skin). After each step the
scan checks, in order: the jax-md buffer overflowed, a particle had more pairs than the
K slots, a search radius outgrew the list's cutoff, a particle left the cell-list box
(status 3: the step is discarded, the host reallocates from the last good state, with more
head room in what was outgrown (:class:`Headroom`), and goes on), a value is not finite
(status 1) or the fallback ladder failed (status 2): the run stops with
:class:`~lpjax.errors.NonFiniteStateError` / :class:`~lpjax.errors.NonPhysicalStateError`
naming the step, the time and the particle that went bad first in the step's sweeps
(:class:`lpjax.sweep.SweepInfo`; the error says which of the two it did), and carrying the
last good state.
"""
from __future__ import annotations

import functools
import math
import time as _time
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from . import compiler, neighbours, sweep
from .errors import NonFiniteStateError, NonPhysicalStateError
from .geometry import CLOSURE_ITERS
from .pairs import PAIR_RADIUS, STEP_SLACK, check_kappa, check_pair_radius, compact, pair_cap, search_radius, step_reach
from .solver import _finish_tol, check_numerics, conservation_report, normalize_limiter, progress_bar
from .state import Particles, totals

FIELDS = sweep.FIELDS  # ("x", "V", "u", "P"): a failed step's field is named by its index
CUTOFF_MARGIN = 1.25  # the list's cutoff is this times the largest radius at allocation
# What made a chunk stop for a reallocation (bit b of its cause): in diagnostics
# "reallocation_causes", counted by name.
REGROW = ("list buffer", "pair slots", "search radius", "cell-list box")
LIST_BUFFER, PAIR_SLOTS, SEARCH_RADIUS, CELL_BOX = (1 << b for b in range(len(REGROW)))


@dataclass(frozen=True)
class Headroom:
    """The head room a neighbour set is allocated with, grown geometrically at each
    reallocation by what was outgrown.

    Every reallocation changes the list's static shapes, so the chunk is compiled again
    (seconds to a minute; most of a small run's time). A set outgrown once is likely to
    be outgrown again (radii that follow a gas expanding, a region compressing), so the
    part that overflowed gets more room each time, as a growing array doubles:

    - ``margin``, the cutoff over the largest radius (CUTOFF_MARGIN at first): a radius
      outgrew it. Times 2^(1/d) (twice the candidates), up to 4^(1/d) CUTOFF_MARGIN
      (four times the candidates of the first allocation).
    - ``capacity``, jax-md's capacity multiplier of the list and its cells: the list
      buffer overflowed. Times 1.5, up to 3.375.
    - ``box_margin``, the free-space cell-list box's margin beyond the particles, in
      list reaches: a particle left it. Doubled, up to 8.
    A set outgrown again within one step of its allocation grows past those bounds (the
    margin times 1.5), so that a run always gets on. The pair slots K are sized from the
    pair count seen (:func:`run`).
    """

    margin: float = CUTOFF_MARGIN
    capacity: float = 1.5
    box_margin: float = 0.5

    def grown(self, why: int, dim: int, steps: int) -> "Headroom":
        """The head room after a stop for the REGROW bits ``why``, ``steps`` steps after
        the last allocation."""
        m, c, b = self.margin, self.capacity, self.box_margin
        if steps == 0:  # outgrown within one step: no bound, or a run could stall
            return Headroom(1.5 * m if why & SEARCH_RADIUS else m, 1.5 * c if why & LIST_BUFFER else c,
                            2.0 * b if why & CELL_BOX else b)
        if why & SEARCH_RADIUS:
            m = max(m, min(m * 2.0 ** (1.0 / dim), CUTOFF_MARGIN * 4.0 ** (1.0 / dim)))
        if why & LIST_BUFFER:
            c = max(c, min(c * 1.5, 3.375))
        if why & CELL_BOX:
            b = max(b, min(2.0 * b, 8.0))
        return Headroom(m, c, b)


def step_failure(info, new, walls=None):
    """How a step failed, for :func:`run` and the adjoint (:mod:`lpjax.adjoint`):
    (non-finite, broken, particle, non-finite first, field). ``non-finite``: a field of
    some particle of ``new`` is not finite; ``broken`` (N,): the fallback ladder failed
    there (``info.level < 0``) or, with ``walls``, the particle is behind a wall, which is
    as non-physical as V <= 0; ``particle`` and ``non-finite first``:
    :func:`lpjax.sweep.failed_particle`; ``field``: the index in FIELDS of that particle's
    first non-finite field (0 when all are finite)."""
    fin = sweep.finite_fields(new)  # (4, N)
    broken = info.level < 0
    if walls is not None:
        broken = broken | walls.outside(new.x)
    particle, nonfinite_first = sweep.failed_particle(info, fin, broken)
    return ~jnp.all(fin), broken, particle, nonfinite_first, jnp.argmax(~fin[:, particle])


@dataclass
class ProblemND:
    """Initial state, material and boundaries of a 2D or 3D run.

    ``box``: the periodic box (length per axis) or None for free space, where every
    boundary is a free surface (vacuum ghosts). ``surfaces``: build vacuum ghosts; off
    for a periodic box with no free surface (the step then has no ghost logic).
    ``walls``: solid walls (:class:`lpjax.walls.Walls`), ghosts behind them being mirror
    images; None: the step has no wall logic. ``gravity``: a constant acceleration
    (tuple, one component per axis); None: the step has no gravity term. ``pulse``: a
    :class:`Pulse` that raises the pressure over its length; None: the step has no source
    term (an instantaneous pulse is already in the initial pressure).
    """

    state: Particles
    eos: object
    box: tuple | None = None
    name: str = "problem"
    surfaces: bool = True
    walls: object = None
    gravity: tuple | None = None
    meta: dict = field(default_factory=dict)
    pulse: "Pulse | None" = None

    @property
    def dim(self) -> int:
        return self.state.dim


@dataclass
class Pulse:
    """A pressure rise dP (one value per particle, Pa) delivered uniformly over ``length``
    seconds from t = 0 (lpjax.beam.PressureSource.pulse_fraction). Each step adds
    dP (min(t + dt, tau) - min(t, tau)) / tau at fixed V; the internal energy this adds,
    sum_i m_i (e(P + dP_i, V_i) - e(P, V_i)), is counted as the run's energy input."""

    dP: object
    length: float

    def __post_init__(self):
        if not (np.isfinite(self.length) and self.length > 0):
            raise ValueError(f"pulse length must be > 0 s; got {self.length!r}")
        dP = np.asarray(self.dP, float)
        if not np.all(np.isfinite(dP)):
            raise ValueError("pulse: the pressure rise must be finite everywhere")


def _deposit(state, eos, pulse_dP, tau, t, dt):
    """The pulse's share over [t, t + dt) added to P at fixed V; returns (state, energy in)."""
    frac = (jnp.clip(t + dt, 0.0, tau) - jnp.clip(t, 0.0, tau)) / tau
    P1 = state.P + frac * pulse_dP
    dE = jnp.sum(state.m * (eos.internal_energy(P1, state.V) - eos.internal_energy(state.P, state.V)))
    return Particles(state.x, state.V, state.u, P1, state.m), dE


@dataclass
class ResultND:
    state: Particles
    eos: object
    problem: ProblemND
    t: float
    steps: int
    conservation: dict
    diagnostics: dict
    wall_time: float
    snapshots: list = field(default_factory=list)


WIDE_RATIO = 2.0  # radii above this times the 90th percentile make their particles "wide"
WIDE_SHARE = 16  # with a pair radius above min(r_i, r_j): the cutoff shrunk for at most N / WIDE_SHARE wide


def _allocate(state: Particles, box, K=None, skin=0.25, headroom: Headroom = Headroom(), kappa=None,
              pair_radius=PAIR_RADIUS):
    """A neighbour set and pair capacity K for ``state``, with the head room ``headroom``.

    The cutoff covers the pair reach of every particle but the wide ones (lpjax.neighbours):
    STEP_SLACK times the largest R_ij a particle can have, r_i under min(r_i, r_j),
    min(c r_i, max_j r_j) under a pair radius capped at c (:func:`lpjax.pairs.pair_radius`;
    the default cap is 2). Wide are those whose reach the cutoff does not
    cover: the cutoff is WIDE_RATIO times the 90th percentile of the radii when the
    largest radius is above that, and no more than a periodic box of three cells allows.
    Their number is rounded up to a power of two (the shapes, and so the compiled chunk,
    survive small changes). A wide particle's row holds every other wide particle beyond
    the cutoff: a pair beyond it joins two wide particles, so the set is complete.

    With a pair radius above the smaller one more particles are wide (those whose capped
    reach the shrunk cutoff misses), and under "max" a wide particle pairs with every one
    within its radius: the cutoff is shrunk only when at most N / WIDE_SHARE particles
    become wide. A periodic box too narrow for three cells of the cutoff makes every
    particle it does not cover wide, whatever the rule (a strip a few rows high: all of
    them; B is then N rounded up, and the candidates N + M a row); above min(r_i, r_j),
    where that is more than N / WIDE_SHARE, with a quarter of the head room.
    """
    cap = pair_cap(pair_radius)
    r = np.asarray(search_radius(state.volume, state.dim, kappa, box=box))
    reach = headroom.margin * STEP_SLACK * r
    pair_reach = _pair_reach(reach, cap, np)  # STEP_SLACK max_j R_ij, with head room
    limit = len(r) if cap == 1.0 else max(8, len(r) // WIDE_SHARE)
    q = float(np.quantile(r, 0.9))
    cutoff = float(pair_reach.max())
    shrunk = headroom.margin * STEP_SLACK * WIDE_RATIO * q
    if r.max() > WIDE_RATIO * q and np.count_nonzero(pair_reach > shrunk) <= limit:
        cutoff = shrunk
    if box is not None:  # a periodic cell list needs three cells of cutoff (1 + skin) per side
        room = float(np.min(box)) / 3.0 * (1.0 - 1e-9)
        cutoff = min(cutoff, room / (1.0 + skin))
    # Wide: the reach the cutoff does not cover. Compared as the same product the cutoff was
    # taken from, so that particles at the largest radius are not wide by a rounding error
    # (which once made every particle of a uniform lattice wide: B = N extra candidates).
    wide = np.flatnonzero(pair_reach > cutoff)
    if wide.size > limit:  # above min(r_i, r_j), where a periodic box forces more: a quarter of the head room
        # (a quarter, not none: the set reallocated from the same state after a radius outgrew
        # it must differ, and it does, since the margin grows at each reallocation). What the
        # box still does not cover stays wide (a strip a few rows high: every particle).
        room_left = 1.0 + 0.25 * (headroom.margin - 1.0)
        wide = np.flatnonzero(room_left * STEP_SLACK * _pair_reach(r, cap, np) > cutoff)
    B = 0 if wide.size == 0 else 1 << int(math.ceil(math.log2(max(wide.size, 8))))
    nset = neighbours.allocate(state.x, cutoff, skin=skin, box=box, periodic=box is not None,
                               wide=wide, wide_capacity=B, capacity_multiplier=headroom.capacity,
                               margin=headroom.box_margin)
    if K is None:
        cnt = int(_most_pairs(state.x, jnp.asarray(r * STEP_SLACK, state.x.dtype), neighbours.candidates(nset), box,
                              pair_radius))
        K = max(8, int(math.ceil(1.3 * cnt)) + 2)
    return nset, K


@functools.partial(jax.jit, static_argnums=(3, 4))
def _most_pairs(x, radius, cand, box, pair_radius=PAIR_RADIUS):
    """The largest pair count among all of ``cand``'s candidates (:func:`compact` with K = M),
    as one compiled program: dispatched eagerly, its operations were each compiled on their
    own at every allocation with new shapes (more than 10 s of a small 2D run's compile
    time on this machine)."""
    return jnp.max(compact(x, radius, cand, cand.idx.shape[1], box, pair_radius).count)


def _pair_reach(r, cap, xp=jnp):
    """The largest R_ij each particle of radius ``r`` can have under a pair radius capped
    at ``cap``, min(c r_i, max_j r_j) (:func:`_allocate`): r_i for the default
    min(r_i, r_j) (cap 1). ``xp``: numpy on the host, jax.numpy inside the chunk."""
    return r if cap == 1.0 else xp.minimum(cap * r, xp.max(r))


@functools.lru_cache(maxsize=32)
def _chunk_fn(order, limiter, K, box, surfaces, chunk, upwind=True, closure=CLOSURE_ITERS, walls=None,
              gravity=None, volume_closure=0, kappa=None, dissipation="axis", jump_ratio=sweep.JUMP_RATIO,
              shock_volume=None, pair_radius=PAIR_RADIUS, reference_pressure=sweep.REFERENCE_PRESSURE):
    cap = pair_cap(pair_radius)

    @compiler.jit
    def run_chunk(state, nset, eos, t, t_stop, cfl, parity0, pulse_dP=None, pulse_tau=None):
        tol = _finish_tol(t_stop, t.dtype)

        def body(carry, _):
            (state, nset, t, status, fstep, fpart, ffield, k, nlow, nzero, nill, nsurf, pmax, par, ein, why) = carry
            active = (status == 0) & (t_stop - t > tol)

            def advance(_):
                cand = neighbours.candidates(nset)
                base = sweep.step_pairs(state, cand, K, box, kappa, pair_radius)  # found once: the CFL step and the sweeps
                ratio = sweep.dt_ratios(state, eos, base, box, kappa)
                dt = jnp.maximum(jnp.minimum(cfl * jnp.min(ratio), t_stop - t), 0.0)
                new, info = sweep.step(state, eos, cand, dt, par, order=order, limiter=limiter, K=K,
                                       box=box, surfaces=surfaces, upwind=upwind, closure=closure,
                                       walls=walls, gravity=gravity, volume_closure=volume_closure, base=base,
                                       kappa=kappa, dissipation=dissipation, jump_ratio=jump_ratio,
                                       shock_volume=shock_volume, pair_radius=pair_radius,
                                       reference_pressure=reference_pressure)
                dt_ok = jnp.isfinite(dt)  # else every particle moved by NaN: name the one whose ratio is NaN
                info = info._replace(
                    first_bad=jnp.where(dt_ok, info.first_bad, jnp.argmax(~jnp.isfinite(ratio)).astype(jnp.int32)),
                    first_nonfinite=info.first_nonfinite | ~dt_ok)
                dE = jnp.zeros((), t.dtype)
                if pulse_dP is not None:  # only a problem with a pulse has a source term
                    new, dE = _deposit(new, eos, pulse_dP, pulse_tau, t, dt)
                nset1 = neighbours.update(nset, new.x, step_reach(new.volume, new.dim, kappa, box))
                return new, info, nset1, dt, dE

            def hold(_):  # the chunk's remaining steps after t_stop or a stop cost nothing
                n = state.n
                info = sweep.SweepInfo(jnp.full(n, order, jnp.int32), jnp.zeros(n, bool),
                                       jnp.zeros(n, bool), jnp.zeros((), jnp.int32),
                                       jnp.full((), -1, jnp.int32), jnp.zeros((), bool))
                return state, info, nset, jnp.zeros((), t.dtype), jnp.zeros((), t.dtype)

            new, info, nset1, dt, dE = jax.lax.cond(active, advance, hold, None)
            r1 = search_radius(new.volume, new.x.shape[1], kappa, box=box)
            outgrown = [neighbours.overflowed(nset1), info.pair_count > K,
                        STEP_SLACK * jnp.max(jnp.where(nset.is_wide, 0.0, _pair_reach(r1, cap))) > nset.cutoff]
            if box is None:
                lo = jnp.asarray(nset.origin, new.x.dtype)
                hi = lo + jnp.asarray(nset.box, new.x.dtype)
                outgrown.append(jnp.any(new.x < lo) | jnp.any(new.x >= hi))
            regrow = functools.reduce(jnp.logical_or, outgrown)
            why_now = sum(jnp.where(c, 1 << b, 0) for b, c in enumerate(outgrown))  # REGROW bits
            nonfinite, broken, bad_particle, nonfinite_first, bad_field = step_failure(info, new, walls)
            fail = active & ~regrow & (nonfinite | jnp.any(broken))
            stop = active & regrow
            ok = active & ~fail & ~stop
            sel = lambda a, b: jax.tree.map(lambda x, y: jnp.where(ok, x, y), a, b)  # noqa: E731
            i32 = lambda v: jnp.asarray(v, jnp.int32)  # noqa: E731
            carry = (sel(new, state), sel(nset1, nset), jnp.where(ok, t + dt, t),
                     i32(jnp.where(stop, 3, jnp.where(fail, jnp.where(nonfinite_first, 1, 2), status))),
                     i32(jnp.where(fail, k, fstep)), i32(jnp.where(fail, bad_particle, fpart)),
                     i32(jnp.where(fail, bad_field, ffield)), i32(k + ok),
                     i32(nlow + jnp.where(ok, jnp.sum(info.level < order), 0)),
                     i32(nzero + jnp.where(ok, jnp.sum(info.level == 0), 0)),
                     i32(nill + jnp.where(ok, jnp.sum(info.ill), 0)),
                     i32(jnp.maximum(nsurf, jnp.where(ok, jnp.sum(info.surface), 0))),
                     i32(jnp.maximum(pmax, jnp.where(ok | stop, info.pair_count, 0))),
                     i32(jnp.where(ok, 1 - par, par)), ein + jnp.where(ok, dE, 0.0),
                     i32(jnp.where(stop, why_now, why)))
            return carry, None

        i0 = jnp.zeros((), jnp.int32)
        carry0 = (state, nset, t, i0, i0, i0, i0, i0, i0, i0, i0, i0, i0, parity0, jnp.zeros((), t.dtype), i0)
        carry, _ = jax.lax.scan(body, carry0, None, length=chunk)
        return carry

    return run_chunk


def run(problem: ProblemND, t_end: float, *, order: int = 2, cfl: float = 0.4, limiter="extremum",
        chunk: int = 64, max_steps: int = 10_000_000, output_times=(), on_output=None,
        progress: bool = False, upwind: bool = True, closure: int = CLOSURE_ITERS,
        volume_closure: int = 0, kappa: float | None = None, dissipation: str = "axis",
        jump_ratio: float = sweep.JUMP_RATIO, shock_volume: float | None = None,
        pair_radius: str | float = PAIR_RADIUS, reference_pressure: str = sweep.REFERENCE_PRESSURE) -> ResultND:
    """Integrate a 2D/3D problem to ``t_end`` (arguments as :func:`lpjax.solver.run`).

    ``upwind=False`` replaces the Riemann fluxes by central averages (the accurate
    central GFD scheme without upwinding; it is unstable and exists to show it).
    ``closure``: Jacobi sweeps that close the pair areas each sweep
    (:func:`lpjax.geometry.close`); 0 leaves them as the least-squares fit gives them.
    ``volume_closure``: conjugate-gradient iterations that close the areas of the volume
    equation exactly (:func:`lpjax.geometry.close_exact`), so that the total volume of a
    periodic box is conserved; 0 (the default) uses the flux areas. An option under
    study: it raises Noh's post-shock density from 9.2 to 9.6 and stops the quick Sedov
    run (docs/verification.md, "2D shocks: the volume equation").
    ``kappa``: the search radius in local spacings, r_i = kappa Vol_i^(1/d)
    (:func:`lpjax.pairs.search_radius`), which sets the neighbour count (on a lattice about
    pi kappa^2 - 1 pairs in 2D, 4 pi kappa^3 / 3 - 1 in 3D); None: ``pairs.KAPPA`` (2.5 in
    2D, 2.0 in 3D). ``dissipation``: what each pair's Riemann problem dissipates, "axis"
    (the default: the jump of the sweep's velocity component) or "normal" (only that
    component of the pair's normal velocity jump, :func:`lpjax.sweep.normal_jump`; an
    option under study: it brakes a vortex less, docs/verification.md, **gresho**).
    ``jump_ratio``: a particle with a pair across a larger pressure ratio is at a jump
    (:func:`lpjax.sweep.jump`; default ``sweep.JUMP_RATIO``, 1.5), and the closure leaves
    out those at a jump that are being compressed or are only on its low side
    (:func:`lpjax.sweep.closure_fixed_at_jump`); inf closes the areas everywhere. An
    option under study: on a Sedov blast it keeps the volumes and the front right, but on
    a lattice along the sweep axes it stops the run, and 2D Sod's error doubles
    (docs/verification.md, "sedov: the front's shape").
    ``shock_volume``: None (the default), or a pressure ratio: each step ends by
    projecting the specific volume onto the particle configuration at the particles with a
    pair across a larger pressure ratio (:mod:`lpjax.shock_volume`; 3 is the value
    measured most). An option under study, for the forward run only (not in scenes, nor in
    :mod:`lpjax.adjoint`): Noh's post-shock density comes to within 5% of 16, and a Sedov
    blast keeps most of its energy inside the shock, but 2D Sod's error grows by 8 to
    18% (docs/verification.md, "The volume at a shock"). Not with solid walls.
    ``pair_radius``: R_ij of the pairs, |d_ij| < R_ij: "min" or "max" of r_i, r_j, or a
    number c >= 1, the larger radius capped at c times the smaller
    (:func:`lpjax.pairs.pair_radius`); the default ``pairs.PAIR_RADIUS``, 2. Behind a
    shock the compressed particles keep their pairs with the cold gas ahead, which the
    smaller radius drops (docs/verification.md, "The pair radius at a shock"). Above the
    smaller radius a particle with a large radius (the hot centre of a blast) pairs with
    many (every one within its radius, under "max"), so the cell list covers more, and in
    a periodic box too small for three cells of that more particles are wide.
    ``reference_pressure``: the constant P_ref taken from every pair's pressure in the
    momentum flux, m du_i = -dt sum_j A_ij (P*_ij - P_ref) (:func:`lpjax.sweep.reference_pressure_of`):
    "min" (the default), the smallest pressure (not below 0) while no particle is at a
    pressure jump or meets vacuum, else 0; "zero", the flux as it was until 2026-12-25. Momentum and energy stay
    conserved either way; "min" lowers the force of a uniform pressure on the unclosed
    pair areas (docs/method_nd.md, "The reference pressure").
    """
    sweep.check_dissipation(dissipation)
    sweep.check_reference_pressure(reference_pressure)
    shock_volume = sweep.check_shock_volume(shock_volume)
    if shock_volume is not None and problem.walls is not None:
        raise ValueError("shock_volume is not supported with solid walls: the kernel volume of a particle "
                         "by a wall would miss the particles behind it")
    jump_ratio = sweep.check_jump_ratio(jump_ratio)
    for name, v in (("closure", closure), ("volume_closure", volume_closure)):
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
            raise ValueError(f"{name} must be a non-negative number of iterations; got {v!r}")
    check_numerics(t_end, order, None, cfl)
    kappa = check_kappa(kappa)
    pair_radius = check_pair_radius(pair_radius)
    state, eos = problem.state, problem.eos
    box = None if problem.box is None else tuple(float(b) for b in np.broadcast_to(problem.box, (state.dim,)))
    lim = normalize_limiter(limiter)
    gravity = _gravity(problem.gravity, state.dim)
    dtype = state.x.dtype
    room = Headroom()
    nset, K = _allocate(state, box, headroom=room, kappa=kappa, pair_radius=pair_radius)
    stops = sorted({float(s) for s in output_times if 0 < s < t_end} | {float(t_end)})
    pulse_args, energy_in = (), 0.0
    if problem.pulse is not None:
        dP = jnp.asarray(problem.pulse.dP, dtype)
        if dP.shape != (state.n,):
            raise ValueError(f"pulse: dP must have one value per particle, shape ({state.n},); got {dP.shape}")
        pulse_args = (dP, jnp.asarray(problem.pulse.length, dtype))
    init = _totals(state, eos, gravity)
    t = jnp.asarray(0.0, dtype)
    steps, parity = 0, jnp.asarray(0, jnp.int32)
    since = 0  # steps since the last allocation
    diag = {"particle_steps_below_order": 0, "particle_steps_order0": 0, "ill_conditioned": 0,
            "max_surface_particles": 0, "max_pairs": 0, "reallocations": 0, "K": K,
            "reallocation_causes": dict.fromkeys(REGROW, 0), "max_wide": int(np.sum(np.asarray(nset.is_wide)))}
    bar = progress_bar(t_end) if progress else None
    w0 = _time.perf_counter()
    snaps = []
    try:
        for t_stop in stops:
            ts = jnp.asarray(t_stop, dtype)
            while float(ts - t) > float(_finish_tol(ts, dtype)):
                fn = _chunk_fn(order, lim, K, box, problem.surfaces, int(chunk), upwind, closure, problem.walls,
                               gravity, int(volume_closure), kappa, dissipation, jump_ratio, shock_volume,
                               pair_radius, reference_pressure)
                out = fn(state, nset, eos, t, ts, jnp.asarray(cfl, dtype), parity, *pulse_args)
                (state, nset, t_new, status, fstep, fpart, ffield, k, nl, nz, ni, ns_, pm, parity, ein, why) = out
                energy_in += float(ein)
                status = int(status)
                steps += int(k)
                since += int(k)
                diag["particle_steps_below_order"] += int(nl)
                diag["particle_steps_order0"] += int(nz)
                diag["ill_conditioned"] += int(ni)
                diag["max_surface_particles"] = max(diag["max_surface_particles"], int(ns_))
                diag["max_pairs"] = max(diag["max_pairs"], int(pm))
                if status in (1, 2):
                    st = steps + 1
                    if status == 1:
                        raise NonFiniteStateError(st, float(t_new), int(fpart), FIELDS[int(ffield)], state=state)
                    raise NonPhysicalStateError(st, float(t_new), int(fpart), "V <= 0, P below the EOS floor"
                                                + (" or behind a wall" if problem.walls is not None else ""),
                                                state=state)
                if status == 3:  # a buffer or the box was outgrown: reallocate, go on
                    need = int(pm)  # includes the discarded step's pair count
                    room = room.grown(int(why), state.dim, since)
                    nset, K = _allocate(state, box, headroom=room, kappa=kappa, pair_radius=pair_radius)
                    since = 0
                    K = max(K, diag["K"], int(math.ceil(1.3 * need)) + 2 if need > diag["K"] else 0)
                    diag["reallocations"] += 1
                    for b, name in enumerate(REGROW):
                        diag["reallocation_causes"][name] += (int(why) >> b) & 1
                    diag["K"] = K
                    diag["max_wide"] = max(diag["max_wide"], int(np.sum(np.asarray(nset.is_wide))))
                elif int(k) == 0 and float(ts - t_new) > float(_finish_tol(ts, dtype)):
                    raise NonPhysicalStateError(steps, float(t_new), -1, "time step collapsed to 0")
                t = t_new
                if steps > max_steps:
                    raise RuntimeError(f"max_steps={max_steps} exceeded at t = {float(t):.6g}")
                if bar is not None:
                    bar.n = float(t)
                    bar.set_postfix_str(f"step {steps}", refresh=True)
            if on_output is not None:
                snaps.append(on_output(state, float(t), steps))
    finally:
        if bar is not None:
            bar.close()
    wall = _time.perf_counter() - w0
    final = _totals(state, eos, gravity)
    diag["pulse_energy_in"] = energy_in
    return ResultND(state, eos, problem, float(t), steps, _conservation(init, final, (0.0, energy_in)), diag,
                    wall, snaps)


def _totals(state, eos, gravity):
    """Mass, momenta and energy; with gravity the energy includes sum_i m_i (-g . x_i)."""
    out = {k: float(v) for k, v in totals(state, eos).items()}
    if gravity is not None:
        out["energy"] -= float(jnp.sum(state.m * (state.x @ jnp.asarray(gravity, state.x.dtype))))
    return out


def _gravity(g, dim: int):
    """The gravity vector as a static tuple of floats, checked; None stays None."""
    if g is None:
        return None
    v = np.asarray(g, float)
    if v.shape != (dim,) or not np.all(np.isfinite(v)):
        raise ValueError(f"gravity must be {dim} finite components; got {g!r}")
    return tuple(float(a) for a in v)


def _conservation(init, final, boundary_input=(0.0, 0.0)):
    """The conservation report of a run: mass and energy changes against what the
    boundaries put in (``boundary_input``, mass and energy), and each momentum's change."""
    rep = conservation_report({k: init[k] for k in ("mass", "energy")},
                              {k: final[k] for k in ("mass", "energy")}, np.asarray(boundary_input, float))
    M, E = abs(init["mass"]), abs(init["energy"])
    scale = np.sqrt(2 * M * E) if M * E > 0 else 1.0
    for k in init:
        if k.startswith("momentum"):
            rep["initial"][k], rep["final"][k] = init[k], final[k]
            rep[f"{k}_change"] = final[k] - init[k]
            rep[f"{k}_rel_change"] = rep[f"{k}_rel_drift"] = (final[k] - init[k]) / scale
    return rep
