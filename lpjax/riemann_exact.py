"""Exact Riemann solver for the 1D Euler equations (host-side numpy, float64).

Reference solutions for verification of the LP solver.  The implementation
follows E. F. Toro, *Riemann Solvers and Numerical Methods for Fluid
Dynamics*, 3rd ed., Springer 2009, chapter 4 (equation numbers below refer to
that edition):

* sec. 4.2, Proposition 4.1: the pressure function
  ``f(p) = f_L(p) + f_R(p) + (u_R - u_L)`` (4.5) with the shock/rarefaction
  branches ``f_L`` (4.6), ``f_R`` (4.7) and the star velocity (4.9);
* sec. 4.3: Newton-Raphson iteration (4.44) on ``f`` with the derivative (4.37),
  started from Toro's adaptive guess (PVRS (4.47), two-rarefaction TRRS (4.46),
  two-shock TSRS (4.48));
* sec. 4.4-4.5: sampling of the self-similar solution, shocks
  (4.50)-(4.52), (4.57)-(4.59) and rarefactions (4.53)-(4.56), (4.60)-(4.63);
* sec. 4.6: vacuum right (4.6.1), vacuum left (4.6.2) and generation of
  vacuum (4.6.3), the latter when the pressure-positivity condition (4.40),
  ``2 c_L/(g_L-1) + 2 c_R/(g_R-1) > u_R - u_L``, is violated.

Each side may be a different stiffened gas,

    e = (p + gamma p_inf) V / (gamma - 1),   c^2 = gamma (p + p_inf) / rho,

(``p_inf = 0``: polytropic ideal gas).  For a single stiffened gas all ideal
gas formulas hold with ``p`` replaced by ``P = p + p_inf``.  Because the star
*pressure* ``p*`` is common to both sides while ``p_inf`` may differ, the
iteration is done on the true pressure (internally on
``q = p + min(p_inf_L, p_inf_R)`` to avoid cancellation); side ``K``
evaluates its ideal-gas functions at its own shifted pressure ``p + p_inf_K``.

A vacuum side is given as ``rho = 0`` (and ``p = 0``).  In vacuum regions the
solution is ``rho = 0``, ``p = 0`` and, since the velocity of a vacuum is
undefined, ``u = xi`` (the similarity velocity); this makes ``u`` continuous at
the vacuum fronts, where the gas velocity equals the front speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Side", "ExactRiemannSolver", "solve"]

_EPS = float(np.finfo(np.float64).eps)


@dataclass(frozen=True)
class Side:
    """Primitive state of one side of the Riemann problem.

    Attributes:
        rho: density (``0`` for a vacuum side).
        u: velocity.
        p: pressure (``0`` for a vacuum side).
        gamma: ratio of specific heats / stiffened-gas exponent, ``> 1``.
        p_inf: stiffened-gas constant (``0`` for a polytropic ideal gas).
    """

    rho: float
    u: float
    p: float
    gamma: float = 1.4
    p_inf: float = 0.0

    @property
    def is_vacuum(self) -> bool:
        return self.rho == 0.0

    @property
    def P(self) -> float:
        """Shifted pressure ``p + p_inf`` (the ideal-gas-equivalent pressure)."""
        return self.p + self.p_inf

    @property
    def c(self) -> float:
        """Sound speed ``sqrt(gamma (p + p_inf) / rho)`` (0 for vacuum)."""
        if self.is_vacuum:
            return 0.0
        return math.sqrt(self.gamma * self.P / self.rho)

    def mirrored(self) -> "Side":
        """The state seen in the mirror ``x -> -x`` (velocity reversed)."""
        return Side(self.rho, -self.u, self.p, self.gamma, self.p_inf)


def _validate(side: Side, name: str) -> Side:
    vals = {}
    for q in ("rho", "u", "p", "gamma", "p_inf"):
        v = getattr(side, q)
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name} {q} must be a real number, got {v!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"{name} {q} must be finite, got {v!r}")
        vals[q] = v
    rho, p, gamma, p_inf = vals["rho"], vals["p"], vals["gamma"], vals["p_inf"]
    if rho < 0.0:
        raise ValueError(f"{name} density rho must be >= 0, got rho={rho!r}")
    if gamma <= 1.0:
        raise ValueError(f"{name} gamma must be > 1, got gamma={gamma!r}")
    if p_inf < 0.0:
        raise ValueError(f"{name} p_inf must be >= 0, got p_inf={p_inf!r}")
    if p < 0.0 and p_inf == 0.0:
        raise ValueError(f"{name} pressure p must be >= 0 for an ideal gas, got p={p!r}")
    if rho == 0.0:
        if p != 0.0:
            raise ValueError(
                f"{name} vacuum side (rho=0) must have pressure p=0, got p={p!r}"
            )
    elif p + p_inf <= 0.0:
        raise ValueError(
            f"{name} pressure must satisfy p + p_inf > 0 on a non-vacuum side, "
            f"got p={p!r}, p_inf={p_inf!r}"
        )
    return Side(**vals)


# --------------------------------------------------------------------------
# Pressure function of one side, Toro (4.6)/(4.7) and its derivative (4.37),
# written in terms of the shifted pressure P = p + p_inf of that side.
# --------------------------------------------------------------------------
def _f_and_df(side: Side, P: float) -> tuple[float, float]:
    """``f_K`` and ``df_K/dp`` at shifted star pressure ``P = p + p_inf_K``."""
    g, PK, rho, c = side.gamma, side.P, side.rho, side.c
    if P > PK:  # shock branch, A_K = 2/((g+1) rho_K), B_K = (g-1)/(g+1) P_K
        A = 2.0 / ((g + 1.0) * rho)
        B = (g - 1.0) / (g + 1.0) * PK
        q = math.sqrt(A / (P + B))
        f = (P - PK) * q
        df = q * (1.0 - 0.5 * (P - PK) / (B + P))
    else:  # rarefaction branch
        r = max(P, 0.0) / PK
        f = 2.0 * c / (g - 1.0) * (r ** ((g - 1.0) / (2.0 * g)) - 1.0)
        try:
            df = math.inf if r == 0.0 else (r ** (-(g + 1.0) / (2.0 * g))) / (rho * c)
        except OverflowError:
            df = math.inf
    return f, df


class ExactRiemannSolver:
    """Exact solution of the Riemann problem for the 1D Euler equations.

    Solves ``f(p) = f_L(p) + f_R(p) + u_R - u_L = 0`` (Toro 4.5-4.7) by a
    bracketed Newton iteration (4.44) with derivative (4.37), started from
    Toro's adaptive PVRS/TRRS/TSRS guess (4.46)-(4.48); then ``u*`` from (4.9).

    Internally the unknown is ``q = p + min(p_inf_L, p_inf_R) > 0`` (so side
    ``K`` sees the shifted pressure ``q + p_inf_K - min p_inf`` without
    cancellation).  Newton steps are taken in ``q`` where ``f < 0`` and in
    ``log q`` where ``f > 0`` (see :meth:`_newton`); the convergence test is
    Toro's relative pressure change (4.45), ``|delta q| / q <= tol``.

    Args:
        left, right: the two states (:class:`Side`); ``rho = 0`` marks vacuum.
        tol: relative tolerance of the star pressure (in ``q``).
        max_iter: maximum number of Newton iterations.

    After construction the following attributes are available:

    ``p_star``, ``u_star``
        Star pressure and velocity.  For vacuum cases ``p_star = 0`` (the
        vacuum pressure); ``u_star`` is the speed of the single gas/vacuum
        front (vacuum left/right) or ``nan`` for generated vacuum (two fronts,
        see :meth:`wave_speeds`).
    ``rho_star_left``, ``rho_star_right``
        Star densities; ``nan`` on a side given as vacuum, ``0`` on a gas side
        expanding into vacuum (its density at the front).
    ``vacuum``
        ``"none"``, ``"left"`` (left side is vacuum), ``"right"`` or
        ``"generated"``.
    ``iterations``, ``residual``
        Newton iterations used and final ``|f(p_star)|`` (0 for vacuum cases).

    Raises:
        ValueError: invalid input (negative density, ideal-gas negative
            pressure, ``gamma <= 1``, ``p_inf < 0``, ``p + p_inf <= 0`` on a
            gas side, non-finite values, vacuum side with ``p != 0``, both
            sides vacuum, or a stiffened-gas problem with unequal ``p_inf``
            whose star pressure would have to fall below ``-p_inf`` of one
            side without a vacuum forming).
        RuntimeError: Newton iteration did not converge in ``max_iter`` steps.
    """

    def __init__(self, left: Side, right: Side, tol: float = 1e-12, max_iter: int = 100):
        if not isinstance(left, Side) or not isinstance(right, Side):
            raise TypeError("left and right must be Side instances")
        if not (math.isfinite(tol) and tol > 0.0):
            raise ValueError(f"tol must be a positive finite number, got tol={tol!r}")
        if int(max_iter) < 1:
            raise ValueError(f"max_iter must be >= 1, got max_iter={max_iter!r}")
        self.left = _validate(left, "left")
        self.right = _validate(right, "right")
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.iterations = 0
        self.residual = 0.0

        L, R = self.left, self.right
        if L.is_vacuum and R.is_vacuum:
            raise ValueError("both sides are vacuum (rho=0): nothing to solve")

        if R.is_vacuum:  # Toro sec. 4.6.1
            self.vacuum = "right"
            self._front_left = L.u + 2.0 * L.c / (L.gamma - 1.0)
            self.p_star, self.u_star = 0.0, self._front_left
            self.rho_star_left, self.rho_star_right = 0.0, math.nan
            return
        if L.is_vacuum:  # Toro sec. 4.6.2
            self.vacuum = "left"
            self._front_right = R.u - 2.0 * R.c / (R.gamma - 1.0)
            self.p_star, self.u_star = 0.0, self._front_right
            self.rho_star_left, self.rho_star_right = math.nan, 0.0
            return

        # q = p + pinf_min; admissible q > 0 (both shifted pressures > 0).
        self._pinf_min = min(L.p_inf, R.p_inf)
        self._dL = L.p_inf - self._pinf_min
        self._dR = R.p_inf - self._pinf_min
        front_l = L.u + 2.0 * L.c / (L.gamma - 1.0)
        front_r = R.u - 2.0 * R.c / (R.gamma - 1.0)
        if front_l <= front_r:  # pressure positivity (4.40) violated: sec. 4.6.3
            self.vacuum = "generated"
            self._front_left, self._front_right = front_l, front_r
            self.p_star, self.u_star = 0.0, math.nan
            self.rho_star_left = self.rho_star_right = 0.0
            return
        f_min = self._f(0.0)[0]
        if f_min >= 0.0:
            raise ValueError(
                "no admissible solution: the star pressure would have to fall below "
                f"-p_inf={-self._pinf_min!r} (f={f_min!r} there) although the "
                "expanded gases do not separate; cavitation between gases with "
                "unequal p_inf is not supported"
            )

        self.vacuum = "none"
        q = self._newton(self._initial_guess())
        self._P_left, self._P_right = q + self._dL, q + self._dR
        self.p_star = q - self._pinf_min
        fL, dL = _f_and_df(L, self._P_left)
        fR, dR = _f_and_df(R, self._P_right)
        # Toro (4.9) is u* = (u_L - f_L + u_R + f_R)/2 at the exact root.  We
        # use the derivative-weighted mean, i.e. (4.9) plus the linearised
        # correction for the remaining residual: it equals (4.9) at the root
        # but is insensitive to the last rounding error in p* when one side
        # is much stiffer (acoustic impedance rho c much larger) than the other.
        self.u_star = (dR * (L.u - fL) + dL * (R.u + fR)) / (dL + dR)
        self.rho_star_left = self._star_density(L, self._P_left)
        self.rho_star_right = self._star_density(R, self._P_right)

    # ------------------------------------------------------------------
    def _f(self, q: float) -> tuple[float, float, float]:
        """Toro (4.5) ``f``, ``df/dp`` and the rounding scale of ``f`` at ``q``.

        The scale bounds (in units of machine epsilon) the rounding error of
        ``f``: the sum of the terms plus the effect of rounding the shifted
        pressures ``q + p_inf_K - min p_inf`` (large when ``p_inf >> p``).
        """
        PL, PR = q + self._dL, q + self._dR
        fL, dL = _f_and_df(self.left, PL)
        fR, dR = _f_and_df(self.right, PR)
        du = self.right.u - self.left.u
        scale = abs(fL) + abs(fR) + abs(du)
        if math.isfinite(dL + dR):
            scale += dL * PL + dR * PR
        return fL + fR + du, dL + dR, scale

    def _initial_guess(self) -> float:
        """Toro's adaptive guess (sec. 4.3.2, routine GUESSP), returned as ``q``.

        PVRS (4.47) for small pressure ratios, TRRS (4.46) if the PVRS value
        lies below both data pressures (exact for two rarefactions; used when
        both sides share gamma and p_inf, otherwise the PVRS value is kept),
        TSRS (4.48) otherwise.
        """
        L, R = self.left, self.right
        pm = self._pinf_min
        du = R.u - L.u
        ppv = 0.5 * (L.p + R.p) - 0.125 * du * (L.rho + R.rho) * (L.c + R.c)
        q_pv = max(ppv + pm, 0.0)
        q_l, q_r = L.p + pm, R.p + pm  # data pressures in the q variable
        q_lo, q_hi = min(q_l, q_r), max(q_l, q_r)  # q_hi > 0 always
        if q_lo > 0.0 and q_hi <= 2.0 * q_lo and q_lo <= q_pv <= q_hi:
            guess = q_pv
        elif q_pv < q_lo:
            guess = q_pv
            if L.gamma == R.gamma and L.p_inf == R.p_inf:
                g = L.gamma
                z = (g - 1.0) / (2.0 * g)
                num = L.c + R.c - 0.5 * (g - 1.0) * du
                den = L.c / L.P**z + R.c / R.P**z
                ratio = max(num, 0.0) / den
                guess = math.exp(min(math.log(ratio) / z, 700.0)) if ratio > 0.0 else 0.0
        else:
            def gk(s: Side, d: float) -> float:
                A = 2.0 / ((s.gamma + 1.0) * s.rho)
                B = (s.gamma - 1.0) / (s.gamma + 1.0) * s.P
                return math.sqrt(A / (q_pv + d + B))

            gl, gr = gk(L, self._dL), gk(R, self._dR)
            guess = (gl * q_l + gr * q_r - du) / (gl + gr)
        if not (guess > 0.0 and math.isfinite(guess)):
            guess = 1e-3 * q_hi
        return guess

    def _newton(self, q: float) -> float:
        """Newton iteration (4.44) for ``f(q) = 0``, safeguarded by bisection.

        ``f`` is increasing and concave in ``q`` (Toro sec. 4.3.1), so a
        Newton step in ``q`` taken where ``f < 0`` never overshoots the root;
        where ``f > 0`` the step is taken in ``s = log q`` instead (``f`` is
        convex in ``log q``), which cannot leave ``q > 0`` and does not
        overshoot either.  Both are ordinary Newton steps converging
        quadratically, and they make tiny (near-vacuum) and huge star
        pressures equally easy.  A bracket on the root is kept from the signs
        of ``f``; a step leaving it is replaced by bisection in ``log q``.
        Converged when the relative change ``|delta q|/q <= tol`` (4.45) or
        ``f`` vanishes to rounding error.
        """
        lo, hi = -math.inf, math.inf  # bracket in s = log q
        s_min, s_max = -744.0, 709.0  # exp() stays finite and > 0
        s = math.log(q)
        for it in range(1, self.max_iter + 1):
            F, dF, scale = self._f(q)
            if abs(F) <= 8.0 * _EPS * scale:  # f(q) is zero to rounding error
                self.iterations, self.residual = it, abs(F)
                return q
            if F < 0.0:
                lo = max(lo, s)
                rel = -F / (q * dF)  # Newton in q: q_new = q (1 + rel)
                s_new = s + math.log1p(rel) if math.isfinite(rel) else math.inf
            else:
                hi = min(hi, s)
                rel = -F / (q * dF)  # Newton in log q: log q_new = log q + rel
                s_new = s + rel
            if abs(rel) <= self.tol and math.isfinite(dF):  # Toro (4.45)
                q = q * math.exp(rel) if F > 0.0 else q * (1.0 + rel)
                self.iterations = it
                self.residual = abs(self._f(q)[0])
                return q
            if not (lo < s_new < hi):
                if math.isfinite(lo) and math.isfinite(hi):
                    s_new = 0.5 * (lo + hi)
                else:  # open bracket (only with a degenerate f'): expand
                    s_new = s + (20.0 if F < 0.0 else -20.0)
            s_new = min(max(s_new, s_min), s_max)
            if hi - lo <= self.tol:  # root bracketed to relative width tol
                self.iterations = it
                self.residual = abs(F)
                return q
            if s_new == s:
                raise RuntimeError(
                    "Newton iteration for p_star cannot progress: the star pressure "
                    "is outside the float64 range (p + p_inf ~ "
                    f"{q!r}), residual |f(p)|={abs(F):.3e}"
                )
            s = s_new
            q = math.exp(s)
        res = abs(self._f(q)[0])
        raise RuntimeError(
            f"Newton iteration for p_star did not converge in {self.max_iter} "
            f"iterations: last p={q - self._pinf_min!r}, residual |f(p)|={res:.3e}"
        )

    @staticmethod
    def _star_density(s: Side, P_star: float) -> float:
        g = s.gamma
        r = P_star / s.P
        if P_star > s.P:  # shock, Toro (4.50)/(4.57)
            gm = (g - 1.0) / (g + 1.0)
            return s.rho * (r + gm) / (gm * r + 1.0)
        return s.rho * r ** (1.0 / g)  # isentropic, Toro (4.53)/(4.60)

    # ------------------------------------------------------------------
    def wave_speeds(self) -> dict[str, float]:
        """Characteristic speeds of the wave pattern.

        Keys: ``"left_shock"`` or ``"left_head"``/``"left_tail"``
        (rarefaction), ``"contact"``, ``"right_shock"`` or
        ``"right_tail"``/``"right_head"``.  Vacuum cases have no contact; the
        gas/vacuum fronts are ``"left_front"`` (front of the left rarefaction,
        Toro S*L = u_L + 2 c_L/(g_L - 1)) and/or ``"right_front"``
        (S*R = u_R - 2 c_R/(g_R - 1)), with ``"left_head"``/``"right_head"``.
        """
        L, R = self.left, self.right
        out: dict[str, float] = {}
        if self.vacuum == "right":
            return {"left_head": L.u - L.c, "left_front": self._front_left}
        if self.vacuum == "left":
            return {"right_front": self._front_right, "right_head": R.u + R.c}
        if self.vacuum == "generated":
            return {
                "left_head": L.u - L.c,
                "left_front": self._front_left,
                "right_front": self._front_right,
                "right_head": R.u + R.c,
            }
        us = self.u_star
        for name, s, sign, Ps in (("left", L, -1.0, self._P_left),
                                  ("right", R, 1.0, self._P_right)):
            g = s.gamma
            r = Ps / s.P
            if Ps > s.P:  # Toro (4.52)/(4.59)
                out[f"{name}_shock"] = s.u + sign * s.c * math.sqrt(
                    (g + 1.0) / (2.0 * g) * r + (g - 1.0) / (2.0 * g)
                )
            else:  # Toro (4.55)/(4.62)
                c_star = s.c * r ** ((g - 1.0) / (2.0 * g))
                out[f"{name}_head"] = s.u + sign * s.c
                out[f"{name}_tail"] = us + sign * c_star
            if name == "left":
                out["contact"] = us
        order = ["left_shock", "left_head", "left_tail", "contact",
                 "right_tail", "right_head", "right_shock"]
        return {k: out[k] for k in order if k in out}

    # ------------------------------------------------------------------
    @staticmethod
    def _sample_left(s: Side, xi: np.ndarray, P_star: float, p_star: float,
                     u_star: float, to_vacuum: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Left-wave solution (Toro sec. 4.5 / 4.6) on points left of the contact.

        With ``to_vacuum`` the left rarefaction expands to zero density at the
        front S*L (Toro sec. 4.6.1) and points beyond it are vacuum.
        ``P_star`` is the shifted star pressure ``p_star + p_inf`` of this side.
        """
        g = s.gamma
        rho = np.full(xi.shape, s.rho)
        u = np.full(xi.shape, s.u)
        p = np.full(xi.shape, s.p)
        head = s.u - s.c
        if to_vacuum:
            tail = s.u + 2.0 * s.c / (g - 1.0)
            vac = xi >= tail
            rho[vac], u[vac], p[vac] = 0.0, xi[vac], 0.0
        else:
            r = P_star / s.P
            if P_star > s.P:  # shock, Toro (4.50)-(4.52)
                gm = (g - 1.0) / (g + 1.0)
                S = s.u - s.c * math.sqrt((g + 1.0) / (2.0 * g) * r + (g - 1.0) / (2.0 * g))
                star = xi >= S
                rho[star] = s.rho * (r + gm) / (gm * r + 1.0)
                u[star], p[star] = u_star, p_star
                return rho, u, p
            # rarefaction, Toro (4.53)-(4.55)
            tail = u_star - s.c * r ** ((g - 1.0) / (2.0 * g))
            star = xi >= tail
            rho[star] = s.rho * r ** (1.0 / g)
            u[star], p[star] = u_star, p_star
        fan = (xi > head) & (xi < tail)
        if np.any(fan):  # inside the fan, Toro (4.56)
            x = xi[fan]
            base = 2.0 / (g + 1.0) + (g - 1.0) / ((g + 1.0) * s.c) * (s.u - x)
            base = np.maximum(base, 0.0)
            rho[fan] = s.rho * base ** (2.0 / (g - 1.0))
            u[fan] = 2.0 / (g + 1.0) * (s.c + 0.5 * (g - 1.0) * s.u + x)
            p[fan] = s.P * base ** (2.0 * g / (g - 1.0)) - s.p_inf
        return rho, u, p

    def sample(self, xi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Solution ``(rho, u, p)`` at similarity coordinates ``xi = (x - x0)/t``.

        Vectorised over ``xi`` (any shape; scalars give 0-d arrays).  Points
        with ``xi <= u_star`` take the left star state (Toro's convention).
        In vacuum, ``rho = p = 0`` and ``u = xi``.
        """
        xi = np.asarray(xi, dtype=np.float64)
        shape = xi.shape
        xi = xi.reshape(-1)
        L, R = self.left, self.right
        rho = np.empty_like(xi)
        u = np.empty_like(xi)
        p = np.empty_like(xi)

        if self.vacuum == "right":
            rho, u, p = self._sample_left(L, xi, 0.0, 0.0, 0.0, True)
        elif self.vacuum == "left":
            rho, mu, p = self._sample_left(R.mirrored(), -xi, 0.0, 0.0, 0.0, True)
            u = -mu
        elif self.vacuum == "generated":
            lm = xi <= self._front_left
            rm = xi >= self._front_right
            gap = ~(lm | rm)
            rho[lm], u[lm], p[lm] = self._sample_left(L, xi[lm], 0.0, 0.0, 0.0, True)
            r_, mu, p_ = self._sample_left(R.mirrored(), -xi[rm], 0.0, 0.0, 0.0, True)
            rho[rm], u[rm], p[rm] = r_, -mu, p_
            rho[gap], u[gap], p[gap] = 0.0, xi[gap], 0.0
        else:
            lm = xi <= self.u_star
            rm = ~lm
            rho[lm], u[lm], p[lm] = self._sample_left(L, xi[lm], self._P_left, self.p_star,
                                                      self.u_star, False)
            r_, mu, p_ = self._sample_left(R.mirrored(), -xi[rm], self._P_right, self.p_star,
                                          -self.u_star, False)
            rho[rm], u[rm], p[rm] = r_, -mu, p_
        return rho.reshape(shape), u.reshape(shape), p.reshape(shape)

    def solution(self, x, t: float, x0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Solution ``(rho, u, p)`` at positions ``x`` and time ``t >= 0``.

        The initial discontinuity sits at ``x0``.  At ``t = 0`` the initial
        data are returned (left state for ``x < x0``, right state otherwise).
        """
        t = float(t)
        if not math.isfinite(t) or t < 0.0:
            raise ValueError(f"time t must be finite and >= 0, got t={t!r}")
        x = np.asarray(x, dtype=np.float64)
        if t == 0.0:
            lm = x < x0
            L, R = self.left, self.right
            rho = np.where(lm, L.rho, R.rho)
            u = np.where(lm, L.u, R.u)
            p = np.where(lm, L.p, R.p)
            return rho, u, p
        return self.sample((x - x0) / t)

    def __repr__(self) -> str:
        return (f"ExactRiemannSolver(vacuum={self.vacuum!r}, p_star={self.p_star!r}, "
                f"u_star={self.u_star!r}, rho_star_left={self.rho_star_left!r}, "
                f"rho_star_right={self.rho_star_right!r})")


def solve(left_rho: float, left_u: float, left_p: float,
          right_rho: float, right_u: float, right_p: float,
          gamma: float = 1.4) -> ExactRiemannSolver:
    """Convenience wrapper: both sides the same polytropic gas ``gamma``."""
    return ExactRiemannSolver(Side(left_rho, left_u, left_p, gamma),
                              Side(right_rho, right_u, right_p, gamma))
