"""Time integration: a jitted LP step, ``lax.scan`` over chunks, host checks between chunks.

:func:`run` integrates a :class:`~lpjax.problems.Problem` to ``t_end``. Each chunk of
``chunk`` steps is one compiled ``lax.scan``; inside it the step size follows the CFL
condition (:func:`lpjax.scheme1d.stable_dt`) and is clamped to land exactly on the next
output time. After each step the state is checked: a non-finite value, or a particle the
fallback ladder could not keep physical, freezes the run at the last good state and the
host raises :class:`~lpjax.errors.NonFiniteStateError` or
:class:`~lpjax.errors.NonPhysicalStateError` naming the step, time and particle. NaNs are
never returned.

:func:`rollout` is the same step under a scan of fixed length, for ``jax.grad`` through a
whole run (the step count comes from a forward :func:`run`).
"""
from __future__ import annotations

import functools
import time as _time
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from . import compiler
from .boundary import Boundary
from .errors import NonFiniteStateError, NonPhysicalStateError
from .problems import Problem
from .limiter import LIMITERS
from .scheme1d import SCHEMES, advance, stable_dt
from .state import Particles, totals

FIELDS = ("x", "V", "u", "P")


def normalize_limiter(limiter) -> str:
    """True means the default limiter ("extremum"), False means "none"."""
    if limiter is True:
        return "extremum"
    if limiter is False or limiter is None:
        return "none"
    if limiter not in LIMITERS:
        raise ValueError(f"limiter must be one of {', '.join(LIMITERS)} (or True/False); got {limiter!r}")
    return limiter


def check_numerics(t_end, order, scheme, cfl):
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end must be finite and > 0; got {t_end}")
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2; got {order!r}")
    if scheme is not None and scheme not in SCHEMES:  # None: 2D/3D, one scheme
        raise ValueError(f"scheme must be one of {', '.join(SCHEMES)}; got {scheme!r}")
    if not (np.isfinite(cfl) and 0 < cfl <= 1):
        raise ValueError(f"CFL must lie in (0, 1]; got {cfl}")


def progress_bar(t_end, t_start=0.0):
    """A tqdm bar over simulated time (callers set ``n`` and the postfix)."""
    from tqdm.auto import tqdm
    return tqdm(total=float(t_end), initial=float(t_start), unit="t", dynamic_ncols=True,
                bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}] {postfix}")


def _finish_tol(t_stop, dtype):
    return 8 * jnp.finfo(dtype).eps * jnp.maximum(jnp.abs(t_stop), 1.0)


def make_step(bnd: Boundary, scheme: str, order: int, limiter: str):
    """step(state, eos, t, t_stop, cfl) -> (state, t, dt, level, boundary input): one LP
    step, dt clamped to land on t_stop."""

    def step(state, eos, t, t_stop, cfl):
        dt = jnp.minimum(stable_dt(state, eos, bnd, cfl), t_stop - t)
        dt = jnp.maximum(dt, 0.0)
        new, level, binput = advance(state, eos, bnd, dt, scheme, order, limiter)
        return new, t + dt, dt, level, binput

    return step


@functools.lru_cache(maxsize=64)
def _chunk_fn(bnd: Boundary, scheme: str, order: int, limiter: str, chunk: int):
    step = make_step(bnd, scheme, order, limiter)

    @compiler.jit
    def run_chunk(state, eos, t, t_stop, cfl):
        tol = _finish_tol(t_stop, t.dtype)

        def body(carry, _):
            state, t, status, fstep, fpart, ffield, k, nlow, nzero, dt_last, bin_ = carry
            active = (status == 0) & (t_stop - t > tol)
            new, t1, dt, level, binput = step(state, eos, t, t_stop, cfl)
            fin = jnp.stack([jnp.isfinite(getattr(new, f)) for f in FIELDS])  # (4, N)
            nonfinite = ~jnp.all(fin)
            ladder_fail = jnp.any(level < 0)
            bad_particle = jnp.where(nonfinite, jnp.argmax(~jnp.all(fin, axis=0)),
                                     jnp.argmax(level < 0))
            bad_field = jnp.argmax(~jnp.all(fin, axis=1))
            fail = active & (nonfinite | ladder_fail)
            ok = active & ~fail
            state = jax.tree.map(lambda a, b: jnp.where(ok, a, b), new, state)
            i32 = lambda v: jnp.asarray(v, jnp.int32)  # noqa: E731
            carry = (state, jnp.where(ok, t1, t),
                     i32(jnp.where(fail, jnp.where(nonfinite, 1, 2), status)),
                     i32(jnp.where(fail, k, fstep)), i32(jnp.where(fail, bad_particle, fpart)),
                     i32(jnp.where(fail, bad_field, ffield)), i32(k + ok),
                     i32(nlow + jnp.where(ok, jnp.sum(level < order), 0)),
                     i32(nzero + jnp.where(ok, jnp.sum(level == 0), 0)),
                     jnp.where(ok, dt, dt_last), jnp.where(ok, bin_ + binput, bin_))
            return carry, None

        i0 = jnp.zeros((), jnp.int32)
        carry0 = (state, t, i0, i0, i0, i0, i0, i0, i0, jnp.zeros_like(t), jnp.zeros(2, t.dtype))
        carry, _ = jax.lax.scan(body, carry0, None, length=chunk)
        return carry

    return run_chunk


class StateArrays:
    """The final state's arrays as numpy (``x``, ``rho``, ``u``, ``P``, ``m``) for a result
    with a ``state`` field (:class:`Result`, :class:`lpjax.sph.SPHResult`)."""

    @property
    def x(self):
        return np.asarray(self.state.x)

    @property
    def rho(self):
        return np.asarray(self.state.rho)

    @property
    def u(self):
        return np.asarray(self.state.u)

    @property
    def P(self):
        return np.asarray(self.state.P)

    @property
    def m(self):
        return np.asarray(self.state.m)


@dataclass
class Result(StateArrays):
    """The outcome of :func:`run`: final state and what happened on the way."""

    state: Particles
    eos: object
    problem: Problem
    t: float
    steps: int
    conservation: dict
    fallback: dict
    wall_time: float
    snapshots: list = field(default_factory=list)



def _totals_np(state, eos):
    return {k: float(v) for k, v in totals(state, eos).items()}


def conservation_report(initial: dict, final: dict, boundary_input=None) -> dict:
    """Change of mass, momentum and energy, and their drift once the ends are accounted for.

    ``*_change`` is final - initial; ``*_boundary_input`` what walls and open ends put in
    (forces and their work, summed over the steps; NaN for the pressure form, which has
    no interface fluxes); ``*_drift`` = change - input, the scheme's own conservation
    error. Relative values divide by M, E and sqrt(2 M E) (the momentum scale).
    """
    M, E = abs(initial["mass"]), abs(initial["energy"])
    scale = {"mass": M, "energy": E, "momentum": np.sqrt(2 * M * E)}
    b = {"mass": 0.0, "momentum": float("nan"), "energy": float("nan")}
    if boundary_input is not None:
        b["momentum"], b["energy"] = float(boundary_input[0]), float(boundary_input[1])
    rep = {"initial": initial, "final": final}
    for k in initial:
        d = final[k] - initial[k]
        rel = (lambda v: v / scale[k] if scale[k] > 0 else v)  # noqa: E731
        rep[f"{k}_change"] = d
        rep[f"{k}_rel_change"] = rel(d)
        rep[f"{k}_boundary_input"] = b[k]
        rep[f"{k}_drift"] = d - b[k]
        rep[f"{k}_rel_drift"] = rel(d - b[k])
    return rep


def run(problem: Problem, t_end: float, *, order: int = 2, scheme: str = "conservative",
        cfl: float = 0.5, limiter="extremum", chunk: int = 256, max_steps: int = 10_000_000,
        output_times=(), on_output=None, progress: bool = False, state: Particles | None = None,
        t_start: float = 0.0, step_start: int = 0) -> Result:
    """Integrate ``problem`` from ``t_start`` to ``t_end``.

    Args:
        problem: initial state, EOS and boundaries.
        t_end: final time (> 0).
        order: 1 (first-order upwind) or 2 (second order with the limiter).
        scheme: "conservative" (default, shock-correct) or "pressure" (the published
            pressure form; see :mod:`lpjax.scheme1d`).
        cfl: Courant number in (0, 1].
        limiter: how first and second order are blended where oscillations appear:
            "extremum" (default: van Leer's switch, left off at smooth extrema),
            "vanleer" (the switch of the 2017 LP code), "none"; True/False mean
            "extremum"/"none".
        chunk: steps per compiled ``lax.scan``.
        output_times: times at which ``on_output(state, t, step)`` is called (the step
            lands on each exactly); t_end is always one.
        progress: show a progress bar (step, t, dt, conservation, ETA).
        state, t_start, step_start: restart from a saved state.
    """
    check_numerics(t_end, order, scheme, cfl)
    state = problem.state if state is None else state
    eos = problem.eos
    fn = _chunk_fn(problem.boundary, scheme, order, normalize_limiter(limiter), int(chunk))
    dtype = state.x.dtype
    stops = sorted({float(s) for s in output_times if t_start < s < t_end} | {float(t_end)})
    init = _totals_np(state, eos)
    t = jnp.asarray(t_start, dtype)
    steps, nlow, nzero = step_start, 0, 0
    b_in = np.zeros(2)  # momentum and energy that entered through the ends
    bar = progress_bar(t_end, t_start) if progress else None
    w0 = _time.perf_counter()
    snaps = []
    try:
        for t_stop in stops:
            ts = jnp.asarray(t_stop, dtype)
            while float(ts - t) > float(_finish_tol(ts, dtype)):
                out = fn(state, eos, t, ts, jnp.asarray(cfl, dtype))
                state, t_new, status, fstep, fpart, ffield, k, nl, nz, dt_last, bi = out
                status = int(status)
                if status:
                    st = steps + int(fstep) + 1
                    if status == 1:
                        raise NonFiniteStateError(st, float(t_new), int(fpart), FIELDS[int(ffield)], state=state)
                    raise NonPhysicalStateError(st, float(t_new), int(fpart),
                                                "V <= 0 or P below the EOS floor", state=state)
                steps += int(k)
                b_in += np.asarray(bi, float)
                nlow += int(nl)
                nzero += int(nz)
                if int(k) == 0 and float(ts - t_new) > float(_finish_tol(ts, dtype)):
                    raise NonPhysicalStateError(steps, float(t_new), -1, "time step collapsed to 0")
                t = t_new
                if steps - step_start > max_steps:
                    raise RuntimeError(f"max_steps={max_steps} exceeded at t = {float(t):.6g}")
                if bar is not None:
                    tot = _totals_np(state, eos)
                    bar.n = float(t)
                    bar.set_postfix_str(
                        f"step {steps} dt {float(dt_last):.3g} dE/E "
                        f"{(tot['energy'] - init['energy']) / abs(init['energy']):.1e}", refresh=True)
            if on_output is not None:
                snaps.append(on_output(state, float(t), steps))
    finally:
        if bar is not None:
            bar.close()
    wall = _time.perf_counter() - w0
    cons = conservation_report(init, _totals_np(state, eos), b_in)
    return Result(state, eos, problem, float(t), steps, cons,
                  {"particle_steps_below_order": nlow, "particle_steps_order0": nzero},
                  wall, snaps)


def rollout(state: Particles, eos, bnd: Boundary, t_end, n_steps: int, *, order: int = 2,
            scheme: str = "conservative", cfl=0.5, limiter="extremum",
            checkpoint: bool = True) -> Particles:
    """Differentiable run of exactly ``n_steps`` CFL steps, the last clamped to t_end.

    Steps after t_end are no-ops (dt = 0). Take ``n_steps`` from a forward :func:`run`
    (``Result.steps``); the run must reach t_end within it, which is checked outside
    tracing by :func:`run`. ``checkpoint`` recomputes each step in the backward pass
    instead of storing its intermediates.
    """
    step = make_step(bnd, scheme, order, normalize_limiter(limiter))

    def body(carry, _):
        s, t = carry
        s1, t1, _, _, _ = step(s, eos, t, t_end, cfl)
        return (s1, t1), None

    if checkpoint:
        body = jax.checkpoint(body)
    (s, _), _ = jax.lax.scan(body, (state, jnp.zeros((), state.x.dtype)), None, length=n_steps)
    return s
