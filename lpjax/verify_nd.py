"""2D/3D verification cases for ``lpjax verify NAME`` (registered in :mod:`lpjax.verify`).

Each case runs the default 2D/3D scheme (:mod:`lpjax.sweep`: conservative pair fluxes,
order 2, limiter "extremum", CFL 0.4), writes a PNG, and returns a JSON-able dict with the
measured numbers, the bar it is held to, and ``passed``. The vortex and shock cases
(``yee``, ``sod_2d``, ``sedov``, ``noh``, ``gresho``) pass ``**options`` on to
:func:`lpjax.solver_nd.run` (for instance ``dissipation="normal"``, ``closure=0``), so a
variant is measured by the same code and norm. Exact references come from
:mod:`lpjax.exact_nd` and :mod:`lpjax.riemann_exact`.
"""
from __future__ import annotations

import numpy as np

from . import exact_nd, problems_nd, solver_nd
from .riemann_exact import ExactRiemannSolver, Side


def _scatter_plot(path, title, r, y, r_ex=None, y_ex=None, ylabel=""):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    ax.plot(r, y, ".", ms=2, label="lpjax")
    if r_ex is not None:
        ax.plot(r_ex, y_ex, "k-", lw=1, label="exact")
    ax.set_xlabel("r" if "r" in title else "x")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def yee(ns=(32, 64, 128), t_end=1.0, out=None, **options):
    """Yee isentropic vortex (gamma 1.4, beta 5, stationary, periodic [0, 10)^2): L1 errors
    of density and velocity magnitude over the particles at t_end. Bar: order >= 1.8 in
    density and in velocity (the issue's bar)."""
    e_rho, e_u, info = [], [], []
    for n in ns:
        prob = problems_nd.yee_vortex(n)
        res = solver_nd.run(prob, t_end, **options)
        er, eu = yee_errors(res.state)
        e_rho.append(er)
        e_u.append(eu)
        info.append({"steps": res.steps, "wall_s": res.wall_time,
                     "energy_rel_drift": res.conservation["energy_rel_drift"]})
    from .verify import fitted_order  # here: verify imports this module at its end

    o_rho, o_u = fitted_order(ns, e_rho), fitted_order(ns, e_u)
    if out:
        r = np.hypot(*(np.asarray(res.state.x) - 5.0).T)
        vphi = np.hypot(*np.asarray(res.state.u).T)
        rr = np.linspace(0, 5, 400)
        _, ux, uy, _ = exact_nd.yee_state(rr, 0 * rr)
        _scatter_plot(out, f"Yee vortex t={t_end}, {ns[-1]}^2: |u| against r", r, vphi, rr, np.hypot(ux, uy), "|u|")
    return {"case": "yee", "passed": bool(o_rho >= 1.8 and o_u >= 1.8), "n": list(ns), "t": t_end,
            "l1_density": e_rho, "l1_velocity": e_u, "order_density": o_rho, "order_velocity": o_u,
            "runs": info, "bar": "order >= 1.8 in density and velocity"}


def sod_2d(n=100, out=None, **options):
    """2D Sod at t = 0.2 along x and along the lattice diagonal: L1 density error against
    the exact 1D solution on [0, 1] (the 1D default gives 1.20e-3 at 400 particles, 4.84e-3
    at 100). Bar: L1 <= 1e-2 both ways, and the two within a factor 1.5 (isotropy)."""
    ex = ExactRiemannSolver(Side(1.0, 0.0, 1.0), Side(0.125, 0.0, 0.1), 1.4)
    outd = {}
    for diag in (False, True):
        prob = problems_nd.sod_2d(n, diagonal=diag)
        res = solver_nd.run(prob, 0.2, **options)
        x = np.asarray(res.state.x[:, 0]) / prob.meta["scale"]
        sel = (x > 0) & (x < 1)
        rho = np.asarray(res.state.rho)
        err = float(np.mean(np.abs(rho[sel] - ex.solution(x[sel], 0.2, 0.5)[0])))
        outd["diagonal" if diag else "x"] = {"l1_density": err, "particles": int(prob.state.n),
                                             "steps": res.steps, "wall_s": res.wall_time}
        if out and not diag:
            xe = np.linspace(0, 1, 1000)
            _scatter_plot(out, f"Sod 2D t=0.2, {n} per unit length", x[sel], rho[sel], xe,
                          ex.solution(xe, 0.2, 0.5)[0], "rho")
    ex_, ed = outd["x"]["l1_density"], outd["diagonal"]["l1_density"]
    return {"case": "sod-2d", "passed": bool(max(ex_, ed) <= 1e-2 and max(ex_, ed) / min(ex_, ed) <= 1.5),
            "n": n, **outd, "bar": "L1 <= 1e-2 along x and along the diagonal, ratio <= 1.5"}


def sedov(n=61, dim=2, t_end=0.5, out=None, **options):
    """Sedov blast (gamma 1.4, E = 1, rho0 = 1): shock radius, taken where the binned
    density peaks, against the self-similar R(t) (exact_nd.sedov_shock_radius). Bar: 2%.
    ``dim`` 3 is the case ``sedov-3d`` (n^3 particles; 25 by default, 21 with --quick).

    Also reported, for the shape of the front: the radius where the density binned over
    annuli one lattice spacing wide falls through half its peak (interpolated), the front
    per 15-degree sector in 2D (:func:`sedov_fronts`), the number of particles that
    stand beyond 1.1 R and move outwards (u_r > 0.2, a third of the post-shock speed at
    t = 0.5: gas thrown ahead of the shock), and the mean |rho - rho_exact(r)| over the particles
    (exact_nd.sedov_profile)."""
    prob = problems_nd.sedov(n, dim=dim)
    res = solver_nd.run(prob, t_end, **options)
    m = sedov_measures(res.state, t_end, dim, spacing=2 * 1.2 / n, box_volume=float(np.prod(prob.box)))
    if out:
        r = np.linalg.norm(np.asarray(res.state.x, float) - 1.2, axis=1)
        rr = np.linspace(0.0, r.max(), 600)
        _scatter_plot(out, f"Sedov {dim}D t={t_end}: density against r", r, np.asarray(res.state.rho), rr,
                      exact_nd.sedov_profile(rr, t_end, 1.0, 1.0, 1.4, dim)[0], "rho")
    c = res.conservation
    return {"case": f"sedov-{dim}d", "passed": bool(abs(m["rel_error"]) <= 0.02), "n": n,
            "particles": int(prob.state.n), **m,
            "energy_rel_drift": c["energy_rel_drift"], "steps": res.steps, "wall_s": res.wall_time,
            "diagnostics": res.diagnostics, "bar": "|R - R_exact| / R_exact <= 2%"}


def sedov_measures(state, t_end, dim, spacing, centre=1.2, box_volume=None):
    """The numbers :func:`sedov` reports for a blast state (E = 1, rho0 = 1, gamma 1.4)
    centred at ``centre`` on every axis, ``spacing`` the initial lattice spacing. With
    ``box_volume`` (a periodic box's area or volume) also the particles' volumes summed
    over it, sum_i m_i V_i / |box|, which a consistent partition of the box holds at 1,
    and the share of the energy held by particles beyond 1.05 R, which the exact blast
    holds at 0."""
    xc = np.asarray(state.x, float) - centre
    r = np.linalg.norm(xc, axis=1)
    rho = np.asarray(state.rho, float)
    edges = np.linspace(0, 1.2, 121)
    prof = annulus_means(r, rho, edges, empty=0.0)
    centres = 0.5 * (edges[1:] + edges[:-1])
    R_num = float(centres[np.argmax(prof)])
    R_ex = float(exact_nd.sedov_shock_radius(t_end, 1.0, 1.0, 1.4, dim))
    rho_ex = exact_nd.sedov_profile(r, t_end, 1.0, 1.0, 1.4, dim)[0]
    ur = np.sum(xc * np.asarray(state.u, float), axis=1) / np.where(r > 0, r, 1.0)
    R_half = sedov_half_height_radius(r, rho, spacing)
    m = {"shock_radius": R_num, "exact_radius": R_ex, "rel_error": (R_num - R_ex) / R_ex,
         "peak_density": float(prof.max()), "peak_exact": (1.4 + 1) / (1.4 - 1),
         "half_height_radius": R_half, "rel_error_half_height": (R_half - R_ex) / R_ex,
         "thrown_ahead": int(np.sum((r > 1.1 * R_ex) & (ur > 0.2))),
         "l1_density_exact": float(np.mean(np.abs(rho - rho_ex)))}
    m_i = np.asarray(state.m, float)
    energy = m_i * (np.asarray(state.P, float) / rho / (1.4 - 1.0) + 0.5 * np.sum(np.asarray(state.u, float) ** 2, axis=1))
    m["energy_share_beyond"] = float(np.sum(energy[r > 1.05 * R_ex]) / np.sum(energy))
    if box_volume is not None:
        m["volume_over_box"] = float(np.sum(m_i / rho) / box_volume)
    if dim == 2:
        fr = sedov_fronts(xc, rho) / R_ex
        m["front_by_sector"] = [None if np.isnan(f) else float(f) for f in fr]
        m["front_rel_min_median_max"] = [float(np.nanmin(fr) - 1), float(np.nanmedian(fr) - 1),
                                         float(np.nanmax(fr) - 1)]
    return m


def annulus_means(r, values, edges, empty=np.nan):
    """The mean of ``values`` over the particles in each annulus edges[k] <= r < edges[k+1]
    (len(edges) - 1 of them), ``empty`` where an annulus holds none."""
    r, values = np.asarray(r, float), np.asarray(values, float)
    k = np.digitize(r, edges)
    return np.array([values[k == i].mean() if np.any(k == i) else empty for i in range(1, len(edges))])


def sedov_half_height_radius(r, rho, width, rho0=1.0):
    """Outermost radius where the density averaged over annuli ``width`` wide falls through
    rho0 + (peak - rho0) / 2, interpolated linearly between the annuli's centres: the
    middle of a captured front. Empty annuli are skipped."""
    r = np.asarray(r, float)
    edges = np.arange(0.0, r.max() + width, width)
    p = annulus_means(r, rho, edges)
    held = ~np.isnan(p)
    c, p = 0.5 * (edges[1:] + edges[:-1])[held], p[held]
    if not p.max() > rho0:
        raise ValueError(f"no front: the annulus-averaged density never exceeds the ambient {rho0}")
    half = rho0 + 0.5 * (p.max() - rho0)
    i = np.flatnonzero(p > half)[-1]
    if i + 1 == len(p):
        return float(c[i])
    return float(c[i] + (c[i + 1] - c[i]) * (p[i] - half) / (p[i] - p[i + 1]))


def sedov_fronts(x, rho, sectors=24, threshold=2.0, count=3):
    """The front of a 2D blast per angular sector: in each of ``sectors`` equal sectors about
    the origin of ``x`` (offsets from the blast's centre, (N, 2)), centred on the angles
    2 pi k / sectors (so that the axes, k = 0, sectors / 4, ..., are sector centres), the
    mean radius of the ``count`` outermost particles denser than ``threshold`` (in units of
    the ambient density; the exact profile is above 2 only within 0.1 R behind the shock).
    NaN where a sector holds no such particle."""
    x, rho = np.asarray(x, float), np.asarray(rho, float)
    r = np.hypot(x[:, 0], x[:, 1])
    a = np.arctan2(x[:, 1], x[:, 0])
    k = np.mod(np.round(a / (2 * np.pi) * sectors).astype(int), sectors)
    out = np.full(sectors, np.nan)
    for s in range(sectors):
        rs = np.sort(r[(k == s) & (rho > threshold)])
        if len(rs):
            out[s] = rs[-count:].mean()
    return out


def gresho_vphi(state):
    """(r, v_phi) of every particle about the Gresho vortex's centre (0.5, 0.5)."""
    d = np.asarray(state.x, float) - 0.5
    r = np.hypot(d[:, 0], d[:, 1])
    u = np.asarray(state.u, float)
    return r, (-u[:, 0] * d[:, 1] + u[:, 1] * d[:, 0]) / np.where(r > 0, r, 1.0)


def yee_errors(state):
    """(L1 density, L1 |u - u_exact|) over the particles of the Yee vortex, centre (5, 5)."""
    x = np.asarray(state.x) - 5.0
    rho, ux, uy, _ = exact_nd.yee_state(x[:, 0], x[:, 1])
    u = np.asarray(state.u)
    return (float(np.mean(np.abs(np.asarray(state.rho) - rho))),
            float(np.mean(np.hypot(u[:, 0] - ux, u[:, 1] - uy))))


def gresho_angular_momentum(state) -> float:
    """Total angular momentum sum_i m_i (d_i x u_i) about the Gresho vortex's centre; the
    exact flow keeps it (an axisymmetric pressure exerts no torque)."""
    d, u = np.asarray(state.x, float) - 0.5, np.asarray(state.u, float)
    return float(np.sum(np.asarray(state.m) * (d[:, 0] * u[:, 1] - d[:, 1] * u[:, 0])))


def gresho_error(state) -> float:
    """Mean over particles of |v_phi - v_phi,exact| (the norm of PyClaw's reference run)."""
    r, vphi = gresho_vphi(state)
    return float(np.mean(np.abs(vphi - exact_nd.gresho_state(r)[0])))


NOH_PLATEAU = (0.08, 0.16)  # the annulus lo < r < hi that Noh's post-shock density is read on


def noh_post_shock_density(state) -> float:
    """Median density on NOH_PLATEAU, 0.08 < r < 0.16, inside the shock (r = 0.2 at t = 0.6)."""
    r = np.linalg.norm(np.asarray(state.x, float), axis=1)
    rho = np.asarray(state.rho, float)
    lo, hi = NOH_PLATEAU
    return float(np.median(rho[(r > lo) & (r < hi)]))


def noh(n=40, t_end=0.6, out=None, **options):
    """Noh 2D (gamma 5/3, u0 = 1): post-shock density against the exact 16, shock at
    r = 0.2 at t = 0.6; the wall-heating dip is the density deficit near the centre."""
    prob = problems_nd.noh(n, dim=2)
    res = solver_nd.run(prob, t_end, **options)
    r = np.linalg.norm(np.asarray(res.state.x), axis=1)
    rho = np.asarray(res.state.rho)
    plateau = noh_post_shock_density(res.state)
    dip = float(rho[r < 0.04].mean()) if np.any(r < 0.04) else float("nan")
    if out:
        rr = np.linspace(1e-3, 0.8, 400)
        _scatter_plot(out, f"Noh 2D t={t_end}: density against r", r, rho, rr,
                      exact_nd.noh_state(rr, t_end, 2)[0], "rho")
    rel = (plateau - 16.0) / 16.0
    return {"case": "noh", "passed": bool(abs(rel) <= 0.05), "n": n, "particles": int(prob.state.n),
            "post_shock_density": plateau, "exact": 16.0, "rel_error": rel, "centre_density": dip,
            "steps": res.steps, "wall_s": res.wall_time, "diagnostics": res.diagnostics,
            "bar": "median density on 0.08 < r < 0.16 within 5% of 16"}


def vacuum_disk(ns=(16, 32), dim=2, t_end=0.1, out=None, **options):
    """A disk (ball) of gas, rho = P = 1, gamma 1.4, expanding into vacuum: mass conserved
    exactly, the fastest particle against the escape speed 2 c0 / (gamma - 1) (approached
    only as the outer particle's mass goes to zero, as in 1D: docs/verification.md)."""
    esc = exact_nd.vacuum_front_speed(np.sqrt(1.4), 1.4)
    rows = []
    for n in ns:
        prob = problems_nd.vacuum_ball(n, dim=dim)
        res = solver_nd.run(prob, t_end, **options)
        sp = np.linalg.norm(np.asarray(res.state.u), axis=1)
        c = res.conservation
        rows.append({"n": n, "front_speed": float(sp.max()), "front_over_escape": float(sp.max() / esc),
                     "mass_rel_drift": c["mass_rel_drift"], "energy_rel_drift": c["energy_rel_drift"],
                     "reallocations": res.diagnostics["reallocations"], "wall_s": res.wall_time})
    if out:
        r = np.linalg.norm(np.asarray(res.state.x), axis=1)
        _scatter_plot(out, f"vacuum {dim}D t={t_end}: |u| against r", r,
                      np.linalg.norm(np.asarray(res.state.u), axis=1), ylabel="|u|")
    ok = all(rw["mass_rel_drift"] == 0.0 and abs(rw["energy_rel_drift"]) < 1e-10 for rw in rows)
    rising = all(b["front_speed"] > a["front_speed"] for a, b in zip(rows, rows[1:]))
    return {"case": "vacuum-disk" if dim == 2 else "vacuum-ball", "passed": bool(ok and rising),
            "escape_speed": esc, "runs": rows,
            "bar": "mass exact, energy to 1e-10, front speed rising towards 2c/(gamma-1) with resolution"}


def gresho(ns=(32, 64, 128), t_end=1.0, out=None, **options):
    """Gresho-Chan vortex (gamma 5/3, rho = 1, P0 = 5, periodic unit square): L1 error of
    v_phi over all particles (mean |v_phi - v_phi,exact|, the norm of PyClaw's reference
    run) at t_end. Bar (the issue's aim): below PyClaw's unsplit second-order scheme at
    equal count, 1.88e-2, 7.6e-3, 2.67e-3, 9.3e-4 at 32^2 .. 256^2 (t = 1)."""
    pyclaw = {32: 1.88e-2, 64: 7.6e-3, 128: 2.67e-3, 256: 9.3e-4}
    errs, info = [], []
    for n in ns:
        prob = problems_nd.gresho_vortex(n)
        res = solver_nd.run(prob, t_end, **options)
        r, vphi = gresho_vphi(res.state)
        errs.append(gresho_error(res.state))
        info.append({"n": n, "steps": res.steps, "wall_s": res.wall_time,
                     "energy_rel_drift": res.conservation["energy_rel_drift"],
                     "pyclaw_t1": pyclaw.get(n)})
    from .verify import fitted_order

    if out:
        rr = np.linspace(0, 0.7, 400)
        _scatter_plot(out, f"Gresho t={t_end}, {ns[-1]}^2: v_phi against r", r, vphi, rr,
                      exact_nd.gresho_state(rr)[0], "v_phi")
    below = [e < pyclaw[n] for n, e in zip(ns, errs) if n in pyclaw] if t_end == 1.0 else []
    return {"case": "gresho", "passed": bool(below and all(below)), "n": list(ns), "t": t_end,
            "gamma": 5.0 / 3.0, "norm": "mean over particles of |v_phi - exact|",
            "l1_vphi": errs, "order": fitted_order(ns, errs) if len(ns) > 1 else None, "runs": info,
            "bar": "below PyClaw (unsplit, second order) at every equal count, t = 1"}


def _cubic_spline_gradient(d, h):
    """grad_i W(|x_i - x_j|, h) of the 2D cubic spline (M4), d = x_i - x_j."""
    r = np.linalg.norm(d, axis=-1)
    q = r / h
    sigma = 10 / (7 * np.pi * h * h)
    dw = np.where(q < 1, -3 * q + 2.25 * q * q, np.where(q < 2, -0.75 * (2 - q) ** 2, 0.0)) * sigma / h
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(r[..., None] > 0, dw[..., None] * d / r[..., None], 0.0)


def disorder(ns=(16, 32, 64, 128), jitter=0.2, out=None):
    """Gradient of f = sin(2 pi x) cos(2 pi y) on a periodic unit lattice jittered by 20% of
    the spacing: the second-order one-sided GFD fit (lpjax.stencil + lpjax.gfd, 12 rows)
    against the SPH kernel gradient sum_j V_j (f_j - f_i) grad W (cubic spline, h = 1.3 dx,
    form [1] of the seminar) on the same points; RMS error of df/dx. Bar: GFD order >= 1.8,
    SPH not converging (its error stalls at O(1) of the gradient scale)."""
    import jax.numpy as jnp

    from . import gfd, neighbours, stencil
    from .verify import fitted_order

    f = lambda p: np.sin(2 * np.pi * p[..., 0]) * np.cos(2 * np.pi * p[..., 1])  # noqa: E731
    fx = lambda p: 2 * np.pi * np.cos(2 * np.pi * p[..., 0]) * np.cos(2 * np.pi * p[..., 1])  # noqa: E731
    e_gfd, e_sph = [], []
    for n in ns:
        h = 1.0 / n
        g = np.stack(np.meshgrid(*[(np.arange(n) + 0.5) * h] * 2, indexing="ij"), -1).reshape(-1, 2)
        x = g + jitter * h * np.random.default_rng(n).uniform(-1, 1, g.shape)
        nset = neighbours.allocate(jnp.asarray(x), 3.0 * h, box=1.0, periodic=True)
        d, valid = neighbours.offsets(nset, jnp.asarray(x))
        st = stencil.one_sided(nset.idx, d, valid, jnp.full(len(x), 3.0 * h), 0, 1, 12)
        st = stencil.with_offsets(st, jnp.asarray(x), 1.0)
        C, ok = gfd.operators(st.d, st.mask, 2)
        if not bool(jnp.all(ok)):
            raise RuntimeError("a one-sided stencil was degenerate on the jittered lattice")
        fv = f(x)
        df = np.where(np.asarray(st.mask), fv[np.asarray(st.idx)] - fv[:, None], 0.0)
        e_gfd.append(float(np.sqrt(np.mean((np.einsum("nk,nk->n", np.asarray(C[:, 0, :]), df) - fx(x)) ** 2))))
        cidx, cd, cv = np.asarray(nset.idx), np.asarray(d), np.asarray(valid)
        dW = np.where(cv[..., None], _cubic_spline_gradient(np.where(cv[..., None], -cd, 0.0), 1.3 * h), 0.0)
        fj = np.where(cv, fv[np.where(cv, cidx, 0)], 0.0)
        sx = np.sum(h * h * np.where(cv, fj - fv[:, None], 0.0) * dW[..., 0], axis=1)
        e_sph.append(float(np.sqrt(np.mean((sx - fx(x)) ** 2))))
    o_gfd, o_sph = fitted_order(ns, e_gfd), fitted_order(ns, e_sph)
    if out:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5, 4))
        ax.loglog(ns, e_gfd, "o-", label=f"GFD, one-sided, 2nd order (order {o_gfd:.2f})")
        ax.loglog(ns, e_sph, "s-", label=f"SPH kernel gradient (order {o_sph:.2f})")
        ax.set_xlabel("particles per axis")
        ax.set_ylabel("RMS error of df/dx")
        ax.set_title(f"gradient on a lattice jittered by {jitter:.0%}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out, dpi=110)
        plt.close(fig)
    return {"case": "disorder", "passed": bool(o_gfd >= 1.8 and o_sph < 0.5), "n": list(ns), "jitter": jitter,
            "rms_gfd": e_gfd, "rms_sph": e_sph, "order_gfd": o_gfd, "order_sph": o_sph,
            "bar": "GFD order >= 1.8; SPH order < 0.5 (no convergence)"}


CASES_ND = {"gresho": gresho, "disorder": disorder, "yee": yee, "sod-2d": sod_2d, "sedov": sedov, "noh": noh, "vacuum-disk": vacuum_disk,
            "vacuum-ball": lambda out=None, **kw: vacuum_disk(dim=3, out=out, **kw),
            "sedov-3d": lambda n=25, out=None, **kw: sedov(n=n, dim=3, out=out, **kw)}
QUICK_ND = {"gresho": dict(ns=(32, 64)), "disorder": dict(ns=(16, 32, 64)), "yee": dict(ns=(32, 64)), "sod-2d": dict(n=50), "sedov": dict(n=41), "noh": dict(n=24),
            "vacuum-disk": dict(ns=(12, 24)), "vacuum-ball": dict(ns=(8, 12)), "sedov-3d": dict(n=21)}
# the cases that pass keyword arguments on to solver_nd.run (lpjax verify NAME --shock-volume R, --pair-radius C)
SOLVER_OPTION_CASES = ("gresho", "yee", "sod-2d", "sedov", "sedov-3d", "noh", "vacuum-disk", "vacuum-ball")
