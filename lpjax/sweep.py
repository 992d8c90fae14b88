"""The 2D/3D LP step: directional (Strang) sweeps of the 1D conservative LP update on
symmetric particle pairs.

Each sweep along axis a is the 1D Lagrangian system of that axis (lp-method.md,
"Directional (Strang) splitting"): only u_a, V and the total energy change, and particles
move along a. It is the 1D conservative default (:mod:`lpjax.scheme1d`) with the
interface between two neighbours replaced by the pair (i, j) and its area A_ij^a
(:mod:`lpjax.geometry`):

    m_i dV_i  = dt [ sum_j A_ij^a (u*_ij - u_i,a) + sum_g A_ig^a (u*_ig - u_i,a) ],
    m_i du_i,a = -dt sum_j A_ij^a (P*_ij - P_ref),
    m_i dE_i  = -dt sum_j A_ij^a P*_ij u*_ij,                P_i = P(E_i - |u_i|^2 / 2, V_i),

with (P*, u*) from the acoustic Riemann solver (:mod:`lpjax.acoustic`) normal to the sweep
(the left state is the one with A^a > 0 towards the other), vacuum ghost faces g at free
surfaces (P* = 0, u* = u_i,a +- P_i / Z_i), and the volume written with u*_ij - u_i,a so
that a uniform translation leaves volumes unchanged even where the pair areas do not
close exactly (disordered particles). A_ij^a = -A_ji^a and the pair's Riemann problem is
the same from both sides, so momentum and energy are conserved to round-off.

P_ref is one constant per sweep (:func:`reference_pressure_of`): in a smooth flow (no
particle at a pressure jump, none meeting vacuum) the smallest pressure, not below 0;
else 0. A constant takes nothing from momentum's conservation (sum_i sum_j A_ij P_ref = 0
by antisymmetry) and leaves the pressure gradient as it was, but the force that a uniform
pressure exerts through the unclosed residual sum_j A_ij falls from P_i sum_j A_ij to
(P_i - P_ref) sum_j A_ij. In a flow at low Mach number on a large background pressure
(the Gresho vortex: P from 5 to 5.8) that force was the noise which smeared the vortex;
at a jump it is what keeps the particles ordered, so there P_ref is 0
(docs/method_nd.md, "The reference pressure").

Second order (MUSCL-Hancock, as in 1D): along each axis b the one-sided linear GFD fits
on the left and right cone stencils give derivatives a_b, b_b of u_a and P; the LP switch
phi (:mod:`lpjax.limiter`) blends them into the slope phi (a_b + b_b) / 2; the LP
characteristic equations advance u_a and P by dt/2 (the predictor); the states are
reconstructed to the pair midpoint with the full limited gradient. Particles at a free
surface or with a badly conditioned fit use first order. With two materials
(per-particle EOS) the one-sided fits take only pairs of the particle's own material
(:func:`lpjax.materials.same_material`; lp-method.md: "between two materials, ghost states
come from a Riemann problem normal to the interface", which the pair fluxes are), so a
particle whose cone across an interface is then empty is first order there, as at a free
surface. The fallback ladder redoes the
pairs of a particle left non-physical at first order and then at order 0.

Geometry (pairs, fits, areas) is evaluated at the mid-sweep positions x + dt/2 u_a, so
the area in the fluxes is centred in time, and the areas are closed (sum_j A_ij = 0) by an
antisymmetric correction (:func:`lpjax.geometry.close`; ``closure`` Jacobi sweeps, 0: off).
With ``volume_closure`` > 0 the volume equation takes its own areas, closed exactly by
that many conjugate-gradient iterations at every particle but the free-surface ones
(:func:`lpjax.geometry.close_exact`, jumps included). Its u*_ij - u_i,a form then
telescopes, so the total volume of a periodic box is conserved to round-off, while the
fluxes of u_a and E keep the areas of ``closure`` (the residual that orders particles
behind a shock). 0, the default, uses the flux areas in the volume equation too.

``dissipation="normal"`` (an option) makes a pair's Riemann problem dissipate only the
axis component of its normal velocity jump (:func:`normal_jump`), except at pressure jumps.

Only what the problem declares is compiled in: solid walls (:mod:`lpjax.walls`: mirror
ghosts and one closing wall face per particle), gravity (half kicks around the sweeps),
and the release of tension for materials that have ``cavitate`` (mercury below its
cavitation pressure, a powder below 0: P set to the release value at fixed V).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from . import acoustic
from .geometry import (CLOSURE_ITERS, Geometry, build, close, close_exact, component, cone_mask, field_differences,
                       ghost_area, gradient, one_sided_derivative, pair_area, with_component)
from .eos import safe_sqrt
from .limiter import LIMITERS, SMOOTH_THRESHOLD, blend_factor
from .materials import same_material
from .pairs import PAIR_RADIUS, STEP_SLACK, Pairs, compact, refresh, search_radius
from .scheme1d import admissible
from .shock_volume import project as project_shock_volume
from .state import Particles


class SweepInfo(NamedTuple):
    level: jnp.ndarray  # (N,) order used (2, 1, 0; -1: even order 0 left it non-physical)
    ill: jnp.ndarray  # (N,) badly conditioned fit
    surface: jnp.ndarray  # (N,) has vacuum ghosts
    pair_count: jnp.ndarray  # () largest number of pairs of a particle (> K: overflow)
    # () the particle that went bad first (level -1), in sweep order, or -1: non-finite
    # values spread far within a step (the closure's iterations carried one NaN over a
    # whole 16^2 box in one sweep), so this, not the first non-finite index at the step's
    # end, names where it began
    first_bad: jnp.ndarray
    first_nonfinite: jnp.ndarray  # () bool: first_bad's fields were non-finite then


FIELDS = ("x", "V", "u", "P")  # the rows of finite_fields


def finite_fields(state: Particles):
    """(len(FIELDS), N): each field of each particle is finite."""
    return jnp.stack([jnp.all(jnp.isfinite(getattr(state, f)).reshape(state.n, -1), axis=1) for f in FIELDS])


def _finite(state: Particles):
    """(N,) every field of the particle is finite."""
    return jnp.all(finite_fields(state), axis=0)


def _first_bad(new: Particles, level):
    """(first_bad, first_nonfinite) of one sweep (SweepInfo). Within a sweep a non-finite
    value spreads over the pairs and through the closure's iterations, several radii; a
    particle left non-physical with finite values is where it began, so it is named
    before a non-finite one."""
    bad = level < 0
    finite = _finite(new)
    p = jnp.where(jnp.any(bad & finite), jnp.argmax(bad & finite), jnp.argmax(bad)).astype(jnp.int32)
    return jnp.where(jnp.any(bad), p, -1).astype(jnp.int32), jnp.any(bad) & ~finite[p]


def failed_particle(info: SweepInfo, finite, broken):
    """(particle, non-finite) that a failed step is named by, for the solvers' runs and
    the adjoint: ``info.first_bad`` and how it went bad; else (only a wall crossed,
    checked after the sweeps) the first non-finite particle, or the first broken one.
    ``finite`` (n_fields, N): each field of each particle is finite after the step;
    ``broken`` (N,): non-physical after it."""
    nonfinite = ~jnp.all(finite)
    began = info.first_bad >= 0
    particle = jnp.where(began, info.first_bad,
                         jnp.where(nonfinite, jnp.argmax(~jnp.all(finite, axis=0)), jnp.argmax(broken)))
    return particle, jnp.where(began, info.first_nonfinite, nonfinite)


def limited_gradient(pairs: Pairs, geo: Geometry, F, volume, limiter: str):
    """Limited gradient (N, d, F) of fields F (N, F) from one-sided fits along every axis."""
    dim = pairs.d.shape[-1]
    h = volume ** (1.0 / dim)
    comps = []
    first_order = geo.surface | geo.ill
    dF = field_differences(pairs, F)  # one gather for every axis and side
    for b in range(dim):
        a_, ok_l = one_sided_derivative(pairs, F, b, -1, dF)
        b_, ok_r = one_sided_derivative(pairs, F, b, +1, dF)
        if limiter == "none":
            phi = jnp.ones_like(a_)
        else:
            phi = blend_factor(a_, b_)
            if limiter == "extremum":
                phi = jnp.where(_smooth_extremum(pairs, a_, b_, h, b), 1.0, phi)
            elif limiter != "vanleer":
                raise ValueError(f"limiter must be one of {', '.join(LIMITERS)}; got {limiter!r}")
        use = ~first_order & ok_l & ok_r
        comps.append(jnp.where(use[:, None], phi * 0.5 * (a_ + b_), 0.0))
    return jnp.stack(comps, axis=1)


def _smooth_extremum(pairs: Pairs, a, b, h, axis: int):
    """Where the curvature (b - a) / h along ``axis`` agrees with the mean curvature of
    the left and of the right cone neighbours (the ND twin of
    :func:`lpjax.limiter.smooth_curvature`): a resolved extremum, left unlimited."""
    cv = (b - a) / h[:, None]
    cvj = cv[pairs.j]  # one gather, shared by both sides
    means = []
    for side in (-1, +1):
        w = jnp.where(cone_mask(pairs, axis, side), pairs.w, 0.0)
        tot = jnp.sum(w, axis=1)
        # sums over the pairs' own axis, one field at a time: an einsum "nk,nkf->nf"
        # compiles to a dot batched over the particles
        mean = jnp.stack([jnp.sum(w * cvj[..., f], axis=1) for f in range(cv.shape[1])], -1)
        mean = mean / jnp.where(tot > 0, tot, 1.0)[:, None]
        means.append(jnp.where((tot > 0)[:, None], mean, 0.0))
    return (blend_factor(means[0], cv) > SMOOTH_THRESHOLD) & (blend_factor(cv, means[1]) > SMOOTH_THRESHOLD)


JUMP_RATIO = 1.5  # a pair across a larger pressure ratio is at a jump


def jump(pairs: Pairs, P, ratio: float = JUMP_RATIO):
    """Particles with a pair across a pressure jump, max(P_j / P_i, P_i / P_j) > ``ratio``
    (JUMP_RATIO by default). The closure correction (lpjax.geometry.close) leaves out
    those of them that :func:`closure_fixed_at_jump` selects, since behind a shock the
    closure residual is what keeps particles ordered (docs/method_nd.md); with
    ``dissipation="normal"`` their pairs keep the full jump of u_a. ``ratio`` = inf: no
    particle is at a jump."""
    low, high = jump_sides(pairs, P, ratio)
    return low | high


def jump_sides(pairs: Pairs, P, ratio: float = JUMP_RATIO):
    """(low, high), (N,) bool each: a particle has a pair with P_j > ``ratio`` P_i (it is
    on a jump's low side), or one with P_j < P_i / ``ratio`` (its high side); :func:`jump`
    is either."""
    Pj, Pi = P[pairs.j], P[:, None]
    return (jnp.any(pairs.mask & (Pj > ratio * Pi), axis=1),
            jnp.any(pairs.mask & (Pi > ratio * Pj), axis=1))


def closure_fixed_at_jump(pairs: Pairs, geo: Geometry, u, P, ratio: float = JUMP_RATIO, grad_u=None,
                          sides=None):
    """The particles at a pressure jump (:func:`jump`) that the closure leaves out
    (lam = 0 in lpjax.geometry.close), (N,) bool: those only on the jump's low side,
    max_j P_j > ``ratio`` P_i with no P_j < P_i / ``ratio``, and those on its high side
    that are being compressed, div u < 0 (the trace of the linear GFD gradient,
    lpjax.geometry.gradient, at the sweep's geometry ``geo``).

    A particle on the high side of a jump that expands stays in the closure: the hot gas
    behind a blast's front, and the middle of a front captured over a few particles.
    Leaving them out let Sedov's front throw jets of hot particles along the sweep axes
    at 61^2 (30% of the energy beyond 1.05 R). A particle a shock is passing through is
    compressed, and stays out: closing it there let particles clump behind the 2D Sod
    shock and Noh's density overshoot. So does a particle only on the low side, which
    has a higher pressure in its neighbourhood and no lower one: the middle of a
    rarefaction that a velocity jump opens, where closing it reversed the gas's flow
    (docs/method_nd.md, "Which particles at a jump leave the closure"). ``ratio`` = inf
    leaves none out. ``grad_u``: the gradient of u at ``geo``, (N, d, d), when the caller has
    it (:func:`sweep` does, for its mid-sweep volumes). ``sides``: :func:`jump_sides` of ``P`` at
    ``ratio``, when the caller has them (:func:`sweep` does with ``dissipation="normal"``)."""
    low, high = jump_sides(pairs, P, ratio) if sides is None else sides
    div_u = jnp.trace(gradient(pairs, geo, u) if grad_u is None else grad_u, axis1=1, axis2=2)
    return (low & ~high) | (high & (div_u < 0.0))


def check_jump_ratio(ratio) -> float:
    """The closure's pressure-jump ratio (:func:`jump`), checked: a number > 1, or inf."""
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not ratio > 1.0:
        raise ValueError(f"jump_ratio must be a number > 1 (inf: the closure leaves no particle out); "
                         f"got {ratio!r}")
    return float(ratio)


DISSIPATIONS = ("axis", "normal")


def check_shock_volume(ratio) -> float | None:
    """The shock-volume projection's pressure ratio (:mod:`lpjax.shock_volume`), checked:
    None (off) or a finite number > 1."""
    if ratio is None:
        return None
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not (1.0 < ratio < float("inf")):
        raise ValueError(f"shock_volume must be None (off) or a finite pressure ratio > 1; got {ratio!r}")
    return float(ratio)


REFERENCE_PRESSURES = ("min", "zero")
REFERENCE_PRESSURE = "min"  # the default rule (reference_pressure_of)


def check_reference_pressure(rule: str) -> str:
    """The momentum flux's reference pressure rule, checked (:func:`reference_pressure_of`)."""
    if rule not in REFERENCE_PRESSURES:
        raise ValueError(f"reference_pressure must be one of {', '.join(REFERENCE_PRESSURES)}; got {rule!r}")
    return rule


def reference_pressure_of(geo: Geometry, P, at_jump, rule: str = REFERENCE_PRESSURE):
    """P_ref of one sweep's momentum flux m du_i = -dt sum_j A_ij (P*_ij - P_ref), a scalar.

    "min" (the default): max(min_i P_i, 0) while the flow is smooth, and 0 where any
    particle is at a pressure jump (``at_jump``, (N,) bool: :func:`jump`) or has a vacuum
    ghost.
    - At a jump the residual force P_i sum_j A_ij is wanted: it keeps particles ordered
      behind a shock, and it holds the centre of a double rarefaction at rest, where P is
      smallest. With P_ref = min P it vanished there, and the stream collision's
      rarefaction reversed (L1 of u 0.26 against 0.047; docs/method_nd.md, "The reference
      pressure"). A constant that varied in space would act as a pressure field of its
      own, so P_ref is one number for the whole flow.
    - A free surface's vacuum faces carry no force (P* = 0 there), so a constant taken
      from the pair faces alone would act like a pressure P_ref outside.
    - A material in tension (min P < 0) would have its residual force raised, not
      lowered; hence the floor at 0.
    "zero": 0, the flux sum_j A_ij P*_ij as it was until 2026-12-25."""
    if rule == "zero":
        return jnp.zeros((), P.dtype)
    vacuum = geo.ghost if geo.wall is None else geo.ghost & ~geo.wall  # mirror ghosts are not vacuum
    smooth = ~(jnp.any(vacuum) | jnp.any(at_jump))
    return jnp.where(smooth, jnp.maximum(jnp.min(P), 0.0), 0.0).astype(P.dtype)


def check_dissipation(dissipation: str) -> str:
    """The pair Riemann problem's dissipation, checked (:func:`normal_jump`)."""
    if dissipation not in DISSIPATIONS:
        raise ValueError(f"dissipation must be one of {', '.join(DISSIPATIONS)}; got {dissipation!r}")
    return dissipation


def normal_jump(pairs: Pairs, axis, delta):
    """The sweep axis' component of a pair's normal velocity jump, ((u_i - u_j) . e) e_a,
    e = d_ij / |d_ij|, (N, K); ``delta`` (N, K, d) is u_i - u_j at the pair's faces.

    With ``dissipation="normal"`` a sweep's pair Riemann problem dissipates this jump, not
    the whole jump of u_a. In a sweep along x a pair offset diagonally sees in u_x the
    shear across it as well as its compression; the acoustic solver damps both at the rate
    Z = rho c, so a vortex at low Mach number is braked at the sound speed (docs/verification.md,
    **gresho**). The normal jump is the part a Riemann problem normal to the pair would see;
    a rigid rotation has none. Over a Strang step the x and y sweeps dissipate
    (delta . e)(e_x delta_x + e_y delta_y) = (delta . e)^2 >= 0 per pair; a single sweep
    may not. For a pair along the axis (e = +-e_a) it is the jump of u_a, as in 1D. The
    jump is antisymmetric in (i, j), so the fluxes stay conservative."""
    dn = safe_sqrt(jnp.sum(pairs.d * pairs.d, axis=-1))  # empty slots (d = 0): no NaN gradient
    e = pairs.d / jnp.where(dn > 0, dn, 1.0)[..., None]
    return jnp.sum(delta * e, axis=-1) * component(e, axis)


def _pair_fluxes(pairs, A, face_i, face_j, rho, c, eos, level: int, upwind: bool = True, normal=None):
    """(P*, u* seen by i) of every pair at one ladder level; face_* (N, K, 2) = (u_a, P).
    ``normal``: :func:`normal_jump` of the pairs (None: the jump of u_a is dissipated)."""
    left_is_i = A > 0
    sel = lambda a, b: jnp.where(left_is_i, a, b)  # noqa: E731
    u_l, u_r = sel(face_i[..., 0], face_j[..., 0]), sel(face_j[..., 0], face_i[..., 0])
    P_l, P_r = sel(face_i[..., 1], face_j[..., 1]), sel(face_j[..., 1], face_i[..., 1])
    rho_i, c_i = rho[:, None], c[:, None]
    rho_j, c_j = rho[pairs.j], c[pairs.j]
    k, floor = jnp.asarray(eos.shock_coefficient), jnp.asarray(eos.interface_floor)
    k_l = k_r = k
    if k.ndim or floor.ndim:  # per-particle EOS (two materials): each side its own
        k, floor = jnp.broadcast_to(k, rho.shape), jnp.broadcast_to(floor, rho.shape)
        k_l, k_r = sel(k[:, None], k[pairs.j]), sel(k[pairs.j], k[:, None])
        floor = jnp.maximum(floor[:, None], floor[pairs.j])  # P* must suit both materials
    du = u_l - u_r
    Z_l = acoustic.two_shock_impedance(sel(rho_i, rho_j), sel(c_i, c_j), du, k_l)
    Z_r = acoustic.two_shock_impedance(sel(rho_j, rho_i), sel(c_j, c_i), du, k_r)
    if level == 0:
        zmax = jnp.maximum(Z_l, Z_r)
        Z_l, Z_r = zmax, zmax
    if not upwind:  # central GFD fluxes, no upwinding: unstable (tests/test_sweep.py)
        return 0.5 * (P_l + P_r), 0.5 * (u_l + u_r)
    if normal is not None:
        # the left and right u_a moved apart to the normal jump, their impedance-weighted
        # mean kept: P* then dissipates the normal jump only, u* is unchanged
        zsum = Z_l + Z_r
        shift = jnp.where(zsum > 0, (du - sel(normal, -normal)) / jnp.where(zsum > 0, zsum, 1.0), 0.0)
        u_l, u_r = u_l - shift * Z_r, u_r + shift * Z_l
    f = acoustic.solve(u_l, P_l, Z_l, u_r, P_r, Z_r, floor)
    return f.P, sel(f.u_left, f.u_right)


def _closing_area(geo: Geometry, A, vac):
    """A_w = -(sum_j A_ij + sum_vacuum A_ig) at particles next to a wall, else 0: the
    wall face that closes a particle's faces."""
    return jnp.where(jnp.any(geo.wall, axis=1), -(jnp.sum(A, axis=1) + jnp.sum(vac, axis=1)), 0.0)


def _wall_face(geo: Geometry, A, Ag, ua, P, rho, c, eos, axis):
    """The wall face of each particle next to a wall in the sweep along ``axis``
    (:mod:`lpjax.walls`): the area that closes its faces, A_w = -(sum_j A_ij + sum_vacuum
    A_ig), so that a uniform pressure exerts no force on it, and (P*, u* seen by i) of the
    acoustic Riemann problem against its mirror image across the wall normal to ``axis``
    (u_g = -u_a; none: the wall is parallel to the axis, u_g = u_a, P* = P_i)."""
    vac = jnp.where(geo.wall, 0.0, Ag)
    Aw = _closing_area(geo, A, vac)
    normal_wall = jnp.any(geo.wall & (jnp.abs(component(geo.wall_n, axis)) > 0.5), axis=1)
    ug = jnp.where(normal_wall, -ua, ua)
    left_is_i = Aw > 0
    u_l, u_r = jnp.where(left_is_i, ua, ug), jnp.where(left_is_i, ug, ua)
    Zs = acoustic.two_shock_impedance(rho, c, u_l - u_r, eos.shock_coefficient)
    f = acoustic.solve(u_l, P, Zs, u_r, P, Zs, eos.interface_floor)
    return Aw, f.P, jnp.where(left_is_i, f.u_left, f.u_right), vac


def sweep(state: Particles, eos, cand, axis, dt, *, order: int, limiter: str, K: int,
          box=None, surfaces: bool = True, upwind: bool = True, closure: int = CLOSURE_ITERS,
          step_pairs: Pairs | None = None, walls=None, volume_closure: int = 0, kappa: float | None = None,
          dissipation: str = "axis", jump_ratio: float = JUMP_RATIO, pair_radius: str | float = PAIR_RADIUS,
          reference_pressure: str = REFERENCE_PRESSURE):
    """One sweep of length dt along ``axis`` (an int, or a traced integer); returns the new
    state and a SweepInfo.
    ``reference_pressure``: the rule of P_ref in the momentum flux, "min" (the default) or
    "zero" (:func:`reference_pressure_of`).
    ``jump_ratio``: the pressure ratio across a pair above which the closure leaves a
    particle out (:func:`jump`).
    ``dissipation``: "axis" (the default) dissipates the jump of u_a in every pair's
    Riemann problem, "normal" only the axis component of the normal jump
    (:func:`normal_jump`).
    ``step_pairs``: the step's pair set (:func:`lpjax.pairs.refresh`); else found here.
    ``walls``: solid walls (:class:`lpjax.walls.Walls`), whose ghosts are mirror images.
    ``kappa``: search radius in local spacings (:func:`lpjax.pairs.search_radius`; None:
    the default ``KAPPA`` of the dimension). ``pair_radius``: R_ij of the pairs, "min" or
    "max" of r_i, r_j, or a cap c (:func:`lpjax.pairs.pair_radius`; the default
    ``pairs.PAIR_RADIUS``, 2)."""
    N, dim = state.x.shape
    ua = component(state.u, axis)
    xa = component(state.x, axis)
    x_mid = with_component(state.x, axis, xa + 0.5 * dt * ua)
    vol = state.volume
    radius = search_radius(vol, dim, kappa, box=box)
    pairs = (compact(x_mid, radius, cand, K, box, pair_radius) if step_pairs is None
             else refresh(step_pairs, x_mid, radius, box, pair_radius))
    geo = build(pairs, vol, radius, surfaces, x_mid, walls)
    # Volumes at mid-sweep, consistent with the mid-sweep positions: the pair areas close
    # (sum_j A_ij = 0) to second order only when Vol matches the particle configuration.
    # (the closure's rule at a jump takes div u: then the whole gradient of u, u_a's among it)
    grad_u = gradient(pairs, geo, state.u) if closure else None
    div = component(component(grad_u, axis, 2) if closure else gradient(pairs, geo, ua), axis)
    geo = geo._replace(E=(vol * (1.0 + 0.5 * dt * div))[:, None, None] * geo.Ginv)
    A0 = jnp.where(pairs.mask, pair_area(pairs, geo, axis), 0.0)
    sides = at_jump = None
    if dissipation == "normal" or closure or reference_pressure == "min":
        # one gather of P serves the dissipation's shocks, the closure's rule and P_ref
        sides = jump_sides(pairs, state.P, jump_ratio)
        at_jump = sides[0] | sides[1]
    if closure:
        fixed = closure_fixed_at_jump(pairs, geo, state.u, state.P, jump_ratio, grad_u, sides)
        A = close(pairs, A0, geo.surface | fixed, closure)
    else:
        A = A0
    Av = close_exact(pairs, A0, geo.surface, volume_closure) if volume_closure else A
    Ag = ghost_area(geo, axis)
    V, P = state.V, state.P
    rho = 1.0 / V
    c = eos.sound_speed(P, V)
    Z = rho * c
    if walls is not None:  # one closing wall face per particle; the other ghosts are vacuum
        Aw, Pw, uw, Ag = _wall_face(geo, A, Ag, ua, P, rho, c, eos, axis)
        Awv = Aw if Av is A else _closing_area(geo, Av, Ag)  # the volume equation's own wall face
    F = jnp.stack([ua, P], axis=-1)
    F1_i = jnp.broadcast_to(F[:, None, :], pairs.d.shape[:2] + (2,))
    F1_j = F[pairs.j]
    normal = normal1 = None
    if dissipation == "normal":
        # a pair at a pressure jump (a shock) keeps the full jump of u_a, delta's axis component
        shock = at_jump[:, None] | at_jump[pairs.j]

        def dissipated(delta):
            return jnp.where(shock, component(delta, axis), normal_jump(pairs, axis, delta))

        normal1 = dissipated(state.u[:, None, :] - state.u[pairs.j])  # first order and the ladder
    if order == 2:
        same = same_material(eos, pairs.j)  # two materials: the fits stay on their own side
        fit = pairs if same is None else pairs._replace(mask=pairs.mask & same)
        if dissipation == "normal":  # every velocity component reconstructed, u_a among them
            gx = limited_gradient(fit, geo, jnp.concatenate([P[:, None], state.u], axis=1), vol, limiter)
            gu = gx[..., 1:]  # (N, d, d): d u_f / d x_b
            g = jnp.stack([component(gu, axis), gx[..., 0]], axis=-1)
        else:
            g = limited_gradient(fit, geo, F, vol, limiter)  # (N, d, 2)
        ga = component(g, axis, 1)  # (N, 2): d(u_a, P)/dx_a
        Fh = jnp.stack([ua - 0.5 * dt * V * ga[:, 1], P - 0.5 * dt * rho * c * c * ga[:, 0]], -1)
        half = 0.5 * pairs.d
        face_i = Fh[:, None, :] + jnp.einsum("nkb,nbf->nkf", half, g)
        face_j = Fh[pairs.j] - jnp.einsum("nkb,nkbf->nkf", half, g[pairs.j])
        if dissipation == "normal":
            du_face = (state.u[:, None, :] + jnp.einsum("nkb,nbf->nkf", half, gu)
                       - state.u[pairs.j] + jnp.einsum("nkb,nkbf->nkf", half, gu[pairs.j]))
            normal = dissipated(with_component(du_face, axis, face_i[..., 0] - face_j[..., 0]))
    else:
        face_i, face_j = F1_i, F1_j
        normal = normal1

    m = state.m
    e = eos.internal_energy(P, V)
    P_ref = reference_pressure_of(geo, P, at_jump, reference_pressure)

    def update(Ps, us):
        dvol = jnp.sum(Av * (us - ua[:, None]), axis=1)
        dvol = dvol + jnp.sum(jnp.abs(Ag), axis=1) * jnp.where(Z > 0, P / jnp.where(Z > 0, Z, 1.0), 0.0)
        force, work = jnp.sum(A * (Ps - P_ref), axis=1), jnp.sum(A * Ps * us, axis=1)
        if walls is not None:
            dvol = dvol + Awv * (uw - ua)
            force, work = force + Aw * (Pw - P_ref), work + Aw * Pw * uw
        V1 = V + dt * dvol / m
        u1 = ua - dt * force / m
        E1 = e + 0.5 * ua * ua - dt * work / m
        P1 = eos.pressure(E1 - 0.5 * u1 * u1, V1)
        if hasattr(eos, "cavitate"):  # a material without (or with limited) tension releases it
            P1 = eos.cavitate(P1, V1).P
        return V1, u1, P1

    Ps, us = _pair_fluxes(pairs, A, face_i, face_j, rho, c, eos, order, upwind, normal)
    new1 = update(Ps, us)
    level = jnp.full(N, order, jnp.int32)
    for lev in range(order - 1, -1, -1):
        V1, u1, P1 = new1
        bad = ~admissible(V1, P1, u1, eos)

        def redo(args, lev=lev, bad=bad):
            Ps, us, level, _ = args
            pb = (bad[:, None] | bad[pairs.j]) & pairs.mask
            Pl, ul = _pair_fluxes(pairs, A, F1_i, F1_j, rho, c, eos, lev, normal=normal1)
            Ps, us = jnp.where(pb, Pl, Ps), jnp.where(pb, ul, us)
            touched = jnp.any(pb, axis=1) | bad
            return Ps, us, jnp.where(touched, jnp.minimum(level, lev), level), update(Ps, us)

        # checkpointed: differentiated, a lax.cond stores the residuals of both branches
        # (the untaken one's as zeros); the redo branch's would be ~30 (N, K) arrays. The
        # update is redone in the branch only: where no particle is bad it is unchanged.
        Ps, us, level, new1 = jax.lax.cond(jnp.any(bad), jax.checkpoint(redo), lambda a: a, (Ps, us, level, new1))
    V1, u1, P1 = new1
    level = jnp.where(admissible(V1, P1, u1, eos), level, -1)
    x1 = with_component(state.x, axis, xa + 0.5 * dt * (ua + u1))
    if box is not None:
        x1 = jnp.mod(x1, jnp.asarray(box, x1.dtype))
    new = Particles(x1, V1, with_component(state.u, axis, u1), P1, m)
    return new, SweepInfo(level, geo.ill, geo.surface, jnp.max(pairs.count), *_first_bad(new, level))


def sequence(dim: int, parity: int):
    """Strang sequence of (axis, fraction of dt): 2D x(1/2) y(1) x(1/2), 3D x y z y x with
    halves around the middle; ``parity`` 1 reverses the axes (alternated every step)."""
    axes = list(range(dim)) if parity == 0 else list(range(dim))[::-1]
    seq = [(a, 0.5) for a in axes[:-1]] + [(axes[-1], 1.0)] + [(a, 0.5) for a in axes[-2::-1]]
    return seq


def traced_sequence(dim: int, parity):
    """:func:`sequence` for a traced ``parity``: the same fractions, each axis an int32
    scalar (parity 0: 0, 1, ..; parity 1: reversed). One trace serves both orders, so a
    step compiles its sweeps once (not once per branch of a ``lax.cond``) and a vmapped
    step computes one sequence per row, not both."""
    if isinstance(parity, int):
        return sequence(dim, parity)
    axes = jnp.where(parity == 0, jnp.arange(dim, dtype=jnp.int32), jnp.arange(dim - 1, -1, -1, dtype=jnp.int32))
    return [(axes[a], frac) for a, frac in sequence(dim, 0)]


def kick(state: Particles, gravity, dt):
    """u <- u + g dt: a body force on every particle (internal energy and P unchanged, so
    the total energy changes by the work of gravity)."""
    return Particles(state.x, state.V, state.u + dt * jnp.asarray(gravity, state.u.dtype), state.P, state.m)


def step(state: Particles, eos, cand, dt, parity, *, order: int, limiter: str, K: int,
         box=None, surfaces: bool = True, upwind: bool = True, closure: int = CLOSURE_ITERS,
         walls=None, gravity=None, volume_closure: int = 0, base: Pairs | None = None,
         kappa: float | None = None, dissipation: str = "axis", scan_sweeps: bool = True,
         jump_ratio: float = JUMP_RATIO, shock_volume: float | None = None, pair_radius: str | float = PAIR_RADIUS,
         reference_pressure: str = REFERENCE_PRESSURE):
    """One Strang-split LP step; ``parity`` (0/1, traced or not) picks the sweep order
    (:func:`traced_sequence`). ``base``: the step's pair set, :func:`step_pairs` of
    ``state`` (found here when None; the solver finds it once for the step and
    :func:`stable_dt`). ``kappa``: search radius in local spacings (None: the default).
    ``dissipation``: "axis" or "normal", ``jump_ratio``, ``pair_radius`` and
    ``reference_pressure``, as in :func:`sweep`.
    ``shock_volume``: None (the default), or a pressure ratio: the step ends by projecting
    V onto the configuration at the particles with a pair across a larger pressure ratio
    (:func:`jump`; :mod:`lpjax.shock_volume`; opt-in).

    ``scan_sweeps``: with a traced parity the sweeps are one sweep in a ``lax.scan`` over
    the sequence, so the step's program holds one sweep rather than 2 d - 1 (compile time
    of a chunk 17 -> 13 s in 2D, 26 -> 13 s in 3D; the run's speed the same). False
    unrolls them: reverse mode through the scan took 1.24 times as long as through the
    unrolled sweeps (medians of four rounds), so a differentiated run
    (:mod:`lpjax.adjoint`) unrolls (docs/performance.md, "One sweep in the step's
    program").

    ``gravity`` (a static vector, or None: no gravity term in the step) enters as half
    kicks before and after the sweeps (Strang splitting of the source), which is exact
    for the centre of mass under a constant acceleration."""
    dim = state.x.shape[1]
    if gravity is not None:
        state = kick(state, gravity, 0.5 * dt)

    if base is None:
        base = step_pairs(state, cand, K, box, kappa, pair_radius)
    given = ~_finite(state)  # a non-finite input (only a caller's state can be) is where it began
    carry = (state, jnp.full(state.n, order, jnp.int32), jnp.zeros(state.n, bool), jnp.zeros(state.n, bool),
             jnp.zeros((), jnp.int32), jnp.where(jnp.any(given), jnp.argmax(given), -1).astype(jnp.int32),
             jnp.any(given))

    def one_sweep(carry, axis_frac):
        new, lvl, ill, surf, cnt, first, first_nf = carry
        axis, frac = axis_frac
        new, si = sweep(new, eos, cand, axis, frac * dt, order=order, limiter=limiter,
                        K=K, box=box, surfaces=surfaces, upwind=upwind, closure=closure,
                        step_pairs=base, walls=walls, volume_closure=volume_closure, kappa=kappa,
                        dissipation=dissipation, jump_ratio=jump_ratio, pair_radius=pair_radius,
                        reference_pressure=reference_pressure)
        earlier = first >= 0  # an earlier sweep's particle went bad first
        return (new, jnp.minimum(lvl, si.level), ill | si.ill, surf | si.surface,
                jnp.maximum(cnt, si.pair_count.astype(jnp.int32)), jnp.where(earlier, first, si.first_bad),
                jnp.where(earlier, first_nf, si.first_nonfinite)), None

    seq = traced_sequence(dim, parity)
    if isinstance(parity, int) or not scan_sweeps:  # the sweeps one after the other
        for axis_frac in seq:
            carry, _ = one_sweep(carry, axis_frac)
    else:  # one sweep compiled, looped over the sequence
        axes = jnp.stack([a for a, _ in seq])
        fracs = jnp.asarray([f for _, f in seq], state.x.dtype)
        carry, _ = jax.lax.scan(one_sweep, carry, (axes, fracs))
    new, lvl, ill, surf, cnt, first, first_nf = carry
    info = SweepInfo(lvl, ill, surf, cnt, first, first_nf)
    if shock_volume is not None:
        select = jump(base, new.P, shock_volume)
        same = same_material(eos, base.j)
        if same is not None:  # a kernel across a material interface would mix two densities
            select = select & ~jnp.any(base.mask & ~same, axis=1)
        new, _ = project_shock_volume(new, eos, base, select, surf, kappa, box)
    if gravity is not None:
        new = kick(new, gravity, 0.5 * dt)
    return new, info


def step_pairs(state: Particles, cand, K: int, box=None, kappa: float | None = None,
               pair_radius: str | float = PAIR_RADIUS) -> Pairs:
    """The step's pair set: the pairs within STEP_SLACK R_ij (:func:`lpjax.pairs.pair_radius`
    of ``pair_radius``; the default min(max(r_i, r_j), 2 min(r_i, r_j))), among the candidates
    (:func:`lpjax.pairs.compact`), at the positions the step starts from. Every sweep of
    the step refreshes it (:func:`lpjax.pairs.refresh`)."""
    return compact(state.x, search_radius(state.volume, state.dim, kappa, box=box) * STEP_SLACK, cand, K, box,
                   pair_radius)


def dt_ratios(state: Particles, eos, pairs: Pairs, box=None, kappa: float | None = None):
    """h_i / (c_i + max_j |u_j - u_i|) of every particle (N,): :func:`stable_dt` is CFL times
    their minimum; a non-finite one names the particle that made the step non-finite.

    dt = CFL min_i h_i / (c_i + max_j |u_j - u_i|), h = Vol^(1/d), the maximum over the
    step's pairs (:func:`step_pairs`) within r_i (the 1D rule of
    :func:`lpjax.scheme1d.stable_dt` in each direction). Those are the particles i exchanges
    fluxes with; a candidate of the neighbour list that is not a pair (beyond
    STEP_SLACK R_ij) does not enter. Reading the K pair slots, not the list's M
    candidates, makes it a third as dear (docs/performance.md)."""
    dim = state.dim
    vol = state.volume
    h = vol ** (1.0 / dim)
    r = search_radius(vol, dim, kappa, box=box)
    near = pairs.mask & (jnp.sum(pairs.d * pairs.d, axis=-1) < (r * r)[:, None])
    du = safe_sqrt(jnp.sum((state.u[pairs.j] - state.u[:, None, :]) ** 2, axis=-1))  # |du| = 0 at rest: no NaN gradient
    dumax = jnp.max(jnp.where(near, du, 0.0), axis=1, initial=0.0)  # initial: no pairs at all (N = 1)
    speed = eos.sound_speed(state.P, state.V) + dumax
    ratio = jnp.where(speed > 0, h / jnp.where(speed > 0, speed, 1.0), jnp.inf)
    return ratio


def stable_dt(state: Particles, eos, pairs: Pairs, cfl, box=None, kappa: float | None = None):
    """The CFL step, CFL min_i :func:`dt_ratios`."""
    return cfl * jnp.min(dt_ratios(state, eos, pairs, box, kappa))
