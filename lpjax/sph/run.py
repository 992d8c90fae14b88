"""Run an SPH baseline on the scenes of the LP solver: same problems, same Particles.

:func:`run` takes a 1D :class:`lpjax.problems.Problem` or a 2D/3D
:class:`lpjax.solver_nd.ProblemND` and returns an :class:`SPHResult` whose state is a
:class:`lpjax.state.Particles` (V = 1 / summation density, P from the EOS), so the
verification, plotting and I/O code of the LP solver read it unchanged.

The host loop, per chunk of at most ``chunk`` steps: the smoothing lengths of the state
(a density solve), a candidate list covering (1 + skin) times the kernel support of the
largest h (rebuilt every chunk: in 1D a sorted window, in 2D/3D the jax-md cell list of
:mod:`lpjax.neighbours`, reallocated when its buffer overflows), one diffrax solve
(:mod:`lpjax.sph.integrate`), then the checks: the list covered every pair at every step
(else the chunk is redone with a wider list), every value is finite (else
:class:`~lpjax.errors.NonFiniteStateError` names the step, time, particle and field), the
pressure is above the EOS floor (else :class:`~lpjax.errors.NonPhysicalStateError`).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import time as _time
from dataclasses import dataclass, field

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import compiler, neighbours
from ..errors import NonFiniteStateError, NonPhysicalStateError
from ..solver import StateArrays
from ..solver_nd import _conservation as _conservation_nd
from ..state import Particles
from . import density, forces, integrate, kernels, lists
from .system import Args, Options, make_system

Y_FIELDS = ("x", "u", "e")
SWITCHES = (None, "balsara")
MARGIN = 1.1  # the list's cutoff is this times the kernel support of the largest h
HEADROOM = 1.2  # a 2D/3D list is allocated this much wider (kept while h grows into it)


@dataclass
class SPHResult(StateArrays):
    """The outcome of :func:`run` (fields as :class:`lpjax.solver_nd.ResultND`), plus the
    final smoothing lengths ``h``."""

    state: Particles
    eos: object
    problem: object
    t: float
    steps: int
    conservation: dict
    diagnostics: dict
    wall_time: float
    h: np.ndarray
    snapshots: list = field(default_factory=list)



def _finite_positive(name, v, strict=True):
    ok = np.isfinite(v) and (v > 0 if strict else v >= 0)
    if not ok:
        raise ValueError(f"{name} must be finite and {'> 0' if strict else '>= 0'}; got {v!r}")


def _domain(problem, dim):
    if hasattr(problem, "boundary"):
        return lists.domain_1d(problem.boundary), None
    box = None if problem.box is None else tuple(float(b) for b in np.broadcast_to(problem.box, (dim,)))
    walls = getattr(problem, "walls", None)
    images = ()
    if walls is not None:
        if box is not None:
            raise ValueError("SPH baseline: solid walls in a periodic box are not implemented (walls "
                             "or a periodic box, not both)")
        images = lists.wall_images(walls)
    g = getattr(problem, "gravity", None)
    if g is not None:
        g = tuple(float(a) for a in np.broadcast_to(np.asarray(g, float), (dim,)))
    return lists.Domain(dim, images, box), g


def smoothing_length(state: Particles, eta: float):
    """Initial h_i = eta (m_i V_i)^(1/d) (Price 2012), from the particle volumes."""
    _finite_positive("eta", eta)
    return eta * jnp.asarray(state.volume) ** (1.0 / state.dim)


def _flat(a, dim):
    return a.reshape(a.shape[0], dim)


@functools.lru_cache(maxsize=32)
def _fns(opt: Options, integrator: str, chunk: int):
    prepare, rhs, courant, stop = make_system(opt)
    solver = integrate.get_solver(integrator)
    controller = integrate.CourantController(courant)
    term = diffrax.ODETerm(rhs)

    def step_info(t, y, a):
        fin = jnp.stack([jnp.all(jnp.isfinite(q.reshape(q.shape[0], -1)), axis=1) for q in y])  # (3, N)
        # as floats: diffrax pads the rows after the last step with inf
        return (t, jnp.where(jnp.all(fin), 0.0, 1.0), jnp.argmax(~jnp.all(fin, axis=0)).astype(t.dtype),
                jnp.argmax(~jnp.all(fin, axis=1)).astype(t.dtype))

    @functools.partial(eqx.filter_jit, compiler_options=compiler.options())
    def run_chunk(y, t0, t1, a):
        return integrate.solve_chunk(term, solver, controller, y, t0, t1, a, chunk, step_info, stop)

    return compiler.jit(prepare), run_chunk


class _List:
    """The chunk's candidate list: built on the host, checked, rebuilt when outgrown."""

    def __init__(self, opt: Options, skin: float):
        self.opt, self.skin, self.margin = opt, skin, MARGIN
        self.M, self.nset, self.rebuilds, self.reallocations, self.all_pairs = None, None, 0, 0, False

    def build(self, x, h):
        """(idx, x_ref, reach) for positions x (N, d) and smoothing lengths h."""
        opt = self.opt
        cutoff = self.margin * opt.kernel.support * float(jnp.max(h))
        self.rebuilds += 1
        if opt.domain.dim == 1:
            x_ext, _ = lists.extend(x, x, opt.domain)
            reach = cutoff * (1.0 + self.skin)
            if self.M is None:  # a window of 1.25 times the most partners a side (shapes then stay)
                xs = np.sort(np.asarray(x_ext[:, 0]))
                xr = np.asarray(x[:, 0])
                side = np.maximum(np.searchsorted(xs, xr + reach) - np.searchsorted(xs, xr, side="right"),
                                  np.searchsorted(xs, xr, side="left") - np.searchsorted(xs, xr - reach))
                self.M = int(math.ceil(1.25 * side.max())) + 2
            while True:
                idx, full, cnt = lists.window_1d(x_ext[:, 0], opt.n, reach, self.M)
                if not full:
                    break
                self.M = int(math.ceil(1.5 * self.M))
                self.reallocations += 1
            return idx, x, reach
        x_ext, _ = lists.extend(x, x, opt.domain)  # wall images: the list covers them too
        if self.nset is None or cutoff > self.nset.cutoff:  # head room: h may grow a little
            self.nset = self._allocate(x_ext, HEADROOM * cutoff)
        nb = self.nset.nbrs
        stale = nb.reference_position + jnp.asarray(1e30, x.dtype)  # forces jax-md to rebuild
        self.nset = eqx.tree_at(lambda s: s.nbrs, self.nset, dataclasses.replace(nb, reference_position=stale))
        self.nset = _update(self.nset, x_ext)
        try:
            neighbours.check(self.nset, x_ext)
        except neighbours.NeighbourOverflow:
            self.nset = self._allocate(x_ext, HEADROOM * cutoff)
        idx = self.nset.idx[:opt.n]  # the real particles' rows (into the extended set)
        return idx, x, self.nset.cutoff * (1.0 + self.skin)

    def _allocate(self, x, cutoff):
        """A jax-md set of this cutoff. A periodic box under three cells of (1 + skin)
        cutoff wide takes jax-md's all-pairs candidates, said in ``all_pairs`` (never
        silently); one under two (a pair would meet more than one image) is refused."""
        box = self.opt.domain.box
        reach = cutoff * (1.0 + self.skin)
        if box is not None and reach >= 0.5 * min(box):
            raise ValueError(f"periodic box {list(box)} is too small for the SPH kernel: the list reach "
                             f"{reach:.4g} (1 + skin) x {HEADROOM * MARGIN:g} x support x max h must stay below "
                             "half the box (use more particles)")
        narrow = box is not None and reach >= min(box) / 3.0
        self.all_pairs = self.all_pairs or narrow
        self.reallocations += 1
        return neighbours.allocate(x, cutoff, skin=self.skin, box=box, periodic=box is not None,
                                   allow_all_pairs=narrow)

    def widen(self):
        self.margin *= 1.5
        self.nset = None


_update = eqx.filter_jit(neighbours.update)


def _totals(y, m, dim):
    x, v, e = (np.asarray(a) for a in y)
    m = np.asarray(m)
    out = {"mass": float(m.sum())}
    if dim == 1:
        out["momentum"] = float(np.sum(m * v[:, 0]))
    else:
        for a, name in zip(range(dim), "xyz"):
            out[f"momentum_{name}"] = float(np.sum(m * v[:, a]))
    out["energy"] = float(np.sum(m * (e + 0.5 * np.sum(v**2, axis=1))))
    return out


def _conservation(init, final):
    # static walls and periodic images put no energy in (momentum: walls push, see change)
    return _conservation_nd(init, final, np.array([np.nan, 0.0]))


def run(problem, t_end: float, *, kernel="m4", momentum: str = "symmetric", eta: float | None = None,
        variable_h: bool = True, grad_h: bool = True, alpha: float = 1.0, beta: float = 2.0,
        switch: str | None = None, cfl: float = 0.3, integrator: str = "heun", chunk: int = 32, iterations: int = 4,
        skin: float = 0.3, max_steps: int = 10_000_000, output_times=(), on_output=None) -> SPHResult:
    """Integrate ``problem`` to ``t_end`` with standard SPH.

    Args:
        problem: a 1D Problem (wall, periodic or vacuum ends) or a 2D/3D ProblemND
            (periodic box, or free space with optional solid walls, mirror images
            (:func:`lpjax.sph.lists.wall_images`); optional gravity).
        kernel: "m4" (cubic spline), "quintic", "wendland_c2", "wendland_c4".
        momentum: "symmetric" (seminar [3], with grad-h terms), "pair_sum" (the
            (P_i + P_j) / (rho_i rho_j) form) or "difference" (seminar [1]).
        eta: h = eta (m / rho)^(1/d); default the kernel's (1.2 for M4).
        variable_h: solve h with the density (else h stays at its initial value).
        grad_h: the Omega terms of the symmetric form (variable h only).
        alpha, beta: Monaghan's artificial viscosity (1 and 2 as Monaghan 1992).
        switch: None (the viscosity everywhere) or "balsara" (Balsara 1995: off in shear).
        cfl: Courant factor in (0, 1] of dt = cfl h / (c + 1.2 (alpha c + beta mu_max)).
        integrator: a diffrax Runge-Kutta solver (:data:`lpjax.sph.integrate.SOLVERS`).
        chunk: steps per diffrax solve between host checks.
        iterations: Newton iterations of the h-rho solve per evaluation.
        skin: the candidate list covers (1 + skin) times the support of the largest h.
        output_times: times at which ``on_output(state, t, steps)`` is called (landed on).
    """
    ker = kernels.get(kernel)
    forces.check_form(momentum)
    if switch not in SWITCHES:
        raise ValueError(f"unknown viscosity switch {switch!r}; valid: None, 'balsara'")
    integrate.get_solver(integrator)
    _finite_positive("t_end", t_end)
    if not (np.isfinite(cfl) and 0 < cfl <= 1):
        raise ValueError(f"CFL must lie in (0, 1]; got {cfl}")
    _finite_positive("alpha", alpha, strict=False)
    _finite_positive("beta", beta, strict=False)
    _finite_positive("skin", skin)
    for name, v in (("chunk", chunk), ("iterations", iterations)):
        if not (isinstance(v, (int, np.integer)) and v >= 1):
            raise ValueError(f"{name} must be a positive integer; got {v!r}")
    eta = ker.eta if eta is None else eta
    _finite_positive("eta", eta)
    state, eos = problem.state, problem.eos
    dim, n = state.dim, state.n
    domain, gravity = _domain(problem, dim)
    opt = Options(ker, momentum, domain, n, float(eta), bool(variable_h), bool(grad_h and variable_h),
                  int(iterations), gravity, switch)
    prepare, run_chunk = _fns(opt, integrator, int(chunk))
    dtype = state.x.dtype
    cast = lambda v: jnp.asarray(v, dtype)  # noqa: E731
    x, v = _flat(state.x, dim), _flat(state.u, dim)
    h = smoothing_length(state, eta)
    lst = _List(opt, skin)

    def args_for(x, h):
        idx, x_ref, reach = lst.build(x, h)
        slack = 0.5 * (reach - ker.support * float(jnp.max(h)))  # half the skin for motion
        return Args(idx, x_ref, h, state.m, eos, cast(alpha), cast(beta), cast(cfl), cast(slack)), reach

    # t = 0: the summation density of the initial positions, the problem's pressure kept
    a, _ = args_for(x, h)
    p0 = prepare((x, v, jnp.zeros(n, dtype)), a)
    e = eos.internal_energy(state.P, 1.0 / p0.i.rho)
    y = (x, v, e)
    h = p0.i.h
    init = _totals(y, state.m, dim)
    stops = sorted({float(s) for s in output_times if 0 < s < t_end} | {float(t_end)})
    tol = 8 * float(jnp.finfo(dtype).eps) * max(abs(t_end), 1.0)
    t, steps, redone, resid = 0.0, 0, 0, 0.0
    snaps = []
    w0 = _time.perf_counter()
    for t_stop in stops:
        while t_stop - t > tol:
            y = (lists.wrap(y[0], domain), y[1], y[2])  # periodic: back into the box
            a, reach = args_for(y[0], h)
            p = prepare(y, a)
            _check_physical(p, eos, steps, t)
            a = a._replace(h0=p.i.h)
            y1, t1, k, rec, info = run_chunk(y, cast(t), cast(t_stop), a)
            k = int(k)
            ts, bad, part, fld = (np.asarray(q)[:k] for q in info)
            if (bad > 0).any():
                s = int(np.argmax(bad > 0))
                raise NonFiniteStateError(steps + s + 1, float(ts[s]), int(part[s]), Y_FIELDS[int(fld[s])])
            if float(rec["reach"]) > reach:  # a pair may have been missed: wider list, redo
                lst.widen()
                redone += 1
                continue
            if k == 0:
                raise NonPhysicalStateError(steps, t, -1, "time step collapsed to 0", ladder=False)
            y, t, steps = y1, float(t1), steps + k
            resid = max(resid, float(rec["residual"]))
            h = prepare(y, a).i.h  # the next chunk starts from the solved h of y
            if steps > max_steps:
                raise RuntimeError(f"max_steps={max_steps} exceeded at t = {t:.6g}")
        if on_output is not None:
            snaps.append(on_output(_particles(prepare, y, a, state, eos, dim), t, steps))
    wall = _time.perf_counter() - w0
    a, _ = args_for(y[0], h)
    a = a._replace(h0=h)
    final = _particles(prepare, y, a, state, eos, dim)
    pf = prepare(y, a)
    diag = {"h_residual_max": resid, "list_rebuilds": lst.rebuilds, "list_reallocations": lst.reallocations,
            "all_pairs_candidates": lst.all_pairs,
            "chunks_redone": redone, "kernel": ker.name, "momentum": momentum, "eta": float(eta), "switch": switch,
            "integrator": integrator}
    return SPHResult(final, eos, problem, t, steps, _conservation(init, _totals(y, state.m, dim)), diag,
                     wall, np.asarray(pf.i.h))


def _check_physical(p, eos, steps, t):
    below = np.asarray(p.i.P) < np.asarray(eos.pressure_floor)
    if below.any():
        raise NonPhysicalStateError(steps, t, int(np.argmax(below)), "P below the EOS floor (e < 0)", ladder=False)


def _particles(prepare, y, a, state, eos, dim):
    p = prepare(y, a)
    x, v, _ = y
    if dim == 1:
        x, v = x[:, 0], v[:, 0]
    return Particles(x, 1.0 / p.i.rho, v, p.i.P, state.m)


def density_of(state: Particles, kernel="m4", *, h=None, eta=None, box=None):
    """Summation density of a state by all pairs (a test and analysis helper): rho_i =
    sum_j m_j W(r_ij, h_i), with the given h (scalar or (N,), > 0) or, if None, h solved
    with rho for h = eta (m / rho)^(1/d). ``box``: periodic box (minimum image)."""
    ker = kernels.get(kernel)
    dim, n = state.dim, state.n
    x = _flat(state.x, dim)
    if h is not None:
        hv = np.asarray(h, float)
        if not (np.all(np.isfinite(hv)) and np.all(hv > 0)):
            raise ValueError(f"smoothing length h must be finite and > 0; got {h!r}")
        h0, variable = jnp.broadcast_to(jnp.asarray(h, x.dtype), (n,)), False
    else:
        eta = ker.eta if eta is None else eta
        h0, variable = smoothing_length(state, eta), True
    dom = lists.Domain(dim, (), None if box is None else tuple(np.broadcast_to(box, (dim,)).astype(float)))
    return _all_pairs_density(ker, dom, float(eta) if eta else 1.0, variable, x, state.m, h0)


@functools.partial(jax.jit, static_argnums=(0, 1, 2, 3))
def _all_pairs_density(ker, dom, eta, variable, x, m, h0):
    n = x.shape[0]
    idx = jnp.where(jnp.eye(n, dtype=bool), n, jnp.arange(n)[None, :])
    d, r, mask = lists.offsets(x, x, idx, dom)
    m_j = jnp.where(mask, m[None, :], 0.0)
    return density.solve(ker, r, mask, m_j, m, h0, dom.dim, eta=eta, variable_h=variable, iterations=20)
