"""PySPH (https://pysph.readthedocs.io, 1.0b2) beside LP on lpjax's Sod and Gresho cases
(issue 6, the external-peer trade study), the way experiments/peers.py runs PyClaw: same
cases, same norms, the time of a second identical run.

PySPH lives in its own virtualenv, not the project's (this script imports no lpjax):

    python3 -m venv /tmp/pysphenv && . /tmp/pysphenv/bin/activate
    pip install --upgrade pip && pip install pysph

That built the sdist pysph-1.0b2 with no pins on Python 3.11.7 / gcc 12.2 (Debian 12):
pip 26.3.1, Cython 3.3.2, numpy 2.4.6, compyle 0.9.1, cyarray 1.2, mako 1.4.3,
Beaker 1.14.1, pytools 2026.1.1, setuptools 65.5.0. (``pip download --no-binary :all:``
fails: it forces the build dependencies from source too; plain ``pip install`` does not.)
At run time PySPH generates Cython for each scheme's equations and compiles it with the
system C++ compiler into ``$HOME/.pysph/source`` (compyle); nothing else is needed.

    /tmp/pysphenv/bin/python experiments/pysph_peer.py [--quick] [--out experiments/results/pysph_peer.json]

What runs: PySPH's own example problems, their classes and their solver settings, with the
end time changed to lpjax's:
- Sod: ``pysph.examples.gas_dynamics.sod_shocktube.SodShockTube`` (gamma 1.4, domain
  [-0.5, 0.5] with mirror walls, diaphragm at 0, constant-mass particles, --nl left
  particles and nl/8 right, h = 1.2 dx, fixed dt = 1e-4) to t = 0.2 (the example stops at
  0.15); x is shifted by +0.5 onto lpjax's [0, 1] with the diaphragm at 0.5. No wave
  reaches a wall by t = 0.2.
- Gresho: PySPH 1.0b2 ships no Gresho example, so the vortex (rho = 1, P0 = 5, gamma 5/3,
  periodic unit square, centre (0.5, 0.5), the same initial state as
  lpjax.problems_nd.gresho_vortex) is set up on PySPH's periodic 2D gas-dynamics example,
  ``pysph.examples.gas_dynamics.kelvin_helmholtz_instability.KHInstability``: its schemes
  and their parameters, its cubic lattice (n x n, m = dx^2), h = 1.5 dx, fixed dt = 1e-3;
  only the particles and the end time are replaced.
Both keep the examples' fixed time step whatever n: 2000 steps to t = 0.2 on Sod
((c + |u|) dt / h about 0.03 at nl = 160, 0.13 at 640, with h = 1.2 dx of the dense side),
1000 to t = 1 on Gresho (about 0.08 at 32^2, 0.17 at 64^2, h = 1.5 dx), so PySPH's times
are not at its largest stable step. Kernels are the schemes'
defaults (TSPH, GSPH: Gaussian; CRKSPH: quintic spline; MAGMA2: Wendland C6, ndes = 50 and
its own adaptive h); each row's JSON records the kernel, integrator, dt, steps and the
scheme's parameters.
Each row is a fresh process with a fresh compile cache (its own $HOME) run twice: the
first run's time includes PySPH's code generation and C++ compilation (like LP's
first-run time with JIT compilation), the second run loads the cached module; the time
reported is the second run's ``solver.solve()`` (``setup_s`` beside it: building the
particles, neighbour search and loading the module). Serial (PySPH's default, no OpenMP).
PySPH itself generates and compiles one module per Application: a second Application in
the same process numbers its equation groups on and recompiles, hence the two processes.

Norms (as peers.py and lpjax.tradeoff): Sod (t = 0.2): L1 density error
sum_i |rho_i - rho_exact(x_i)| m_i / rho_i over the real (non-ghost) particles, i.e.
lpjax.verify.l1_density_error as lpjax's SPH/LP Sod rows (tradeoff._sod_error), the exact
solution from the exact Riemann solver below (Toro's; p* = 0.30313, u* = 0.92745 and the
plateaux checked on start; it agrees with lpjax.riemann_exact to round-off). A Sod row's n is
the example's --nl (left particles), ``particles`` the total, 9 nl / 8 (lpjax's n).
Gresho (t = 1, or 0.5 with --quick): mean over particles of |v_phi - v_phi,exact(r)|,
v_phi,exact = 5 r (r < 0.2), 2 - 5 r (0.2 <= r < 0.4), 0 beyond (lpjax.verify_nd.gresho_error).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

GAMMA_SOD = 1.4
GAMMA_GRESHO = 5.0 / 3.0
SOD_T = 0.2
SOD_LEFT, SOD_RIGHT = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)  # (rho, u, p)


# ----------------------------------------------------------------------------- exact Sod

def _star(left, right, g):
    """Toro's exact Riemann solver, star region (p*, u*), Newton on the pressure function."""
    (rl, ul, pl), (rr, ur, pr) = left, right
    cl, cr = np.sqrt(g * pl / rl), np.sqrt(g * pr / rr)

    def f(p, r, pk, c):
        if p > pk:  # shock
            A, B = 2.0 / ((g + 1) * r), (g - 1) / (g + 1) * pk
            q = np.sqrt(A / (p + B))
            return (p - pk) * q, q * (1 - 0.5 * (p - pk) / (p + B))
        pr_ = (p / pk) ** ((g - 1) / (2 * g))  # rarefaction
        return 2 * c / (g - 1) * (pr_ - 1), (p / pk) ** (-(g + 1) / (2 * g)) / (r * c)

    p = max(1e-8, 0.5 * (pl + pr))
    for _ in range(100):
        fl, dl = f(p, rl, pl, cl)
        fr, dr = f(p, rr, pr, cr)
        dp = (fl + fr + ur - ul) / (dl + dr)
        p = max(1e-10, p - dp)
        if abs(dp) < 1e-14 * p:
            break
    fl, _ = f(p, rl, pl, cl)
    fr, _ = f(p, rr, pr, cr)
    return p, 0.5 * (ul + ur) + 0.5 * (fr - fl)


def exact_riemann_density(x, t, x0=0.5, left=SOD_LEFT, right=SOD_RIGHT, g=GAMMA_SOD):
    """Exact density at positions x and time t of the Riemann problem left | right at x0."""
    ps, us = _star(left, right, g)
    s = (np.asarray(x, float) - x0) / t
    rho = np.empty_like(s)
    gm = (g - 1) / (g + 1)
    for side, (r, u, p), sign in ((s <= us, left, -1.0), (s > us, right, 1.0)):
        c = np.sqrt(g * p / r)
        ss = s[side]
        if ps > p:  # shock on this side
            rs = r * (ps / p + gm) / (gm * ps / p + 1)
            S = u + sign * c * np.sqrt((g + 1) / (2 * g) * ps / p + (g - 1) / (2 * g))
            out = np.where(sign * ss > sign * S, r, rs)
        else:  # rarefaction
            rs = r * (ps / p) ** (1 / g)
            cs = c * (ps / p) ** ((g - 1) / (2 * g))
            head, tail = u + sign * c, us + sign * cs
            fan = r * (2 / (g + 1) - sign * (g - 1) / ((g + 1) * c) * (u - ss)) ** (2 / (g - 1))
            out = np.where(sign * ss >= sign * head, r, np.where(sign * ss <= sign * tail, rs, fan))
        rho[side] = out
    return rho


def _check_exact():
    ps, us = _star(SOD_LEFT, SOD_RIGHT, GAMMA_SOD)
    assert abs(ps - 0.30313) < 1e-5 and abs(us - 0.92745) < 1e-5, (ps, us)
    # the plateaux of Sod at t = 0.2 (Toro): rho*_L = 0.42632, rho*_R = 0.26557
    r = exact_riemann_density(np.array([0.0, 0.6, 0.8, 0.9, 1.0]), 0.2)
    assert np.allclose(r, [1.0, 0.42632, 0.26557, 0.125, 0.125], atol=1e-5), r
    return ps, us


def gresho_vphi_exact(r):
    r = np.asarray(r, float)
    return np.where(r < 0.2, 5 * r, np.where(r < 0.4, 2 - 5 * r, 0.0))


def gresho_pressure(r, P0=5.0):
    r = np.asarray(r, float)
    rs = np.maximum(r, 1e-300)
    return P0 + np.where(r < 0.2, 12.5 * r**2,
                         np.where(r < 0.4, 12.5 * r**2 - 20 * r + 4 * np.log(5 * rs) + 4, 4 * np.log(2) - 2))


# ----------------------------------------------------------------------------- PySPH apps (worker side)

def _sod_app(t_end):
    import pysph.examples.gas_dynamics.sod_shocktube as sod
    sod.tf = t_end  # read by SodShockTube.consume_user_options; everything else is the example's
    return sod.SodShockTube


def _gresho_app(n, t_end):
    import pysph.examples.gas_dynamics.kelvin_helmholtz_instability as khi
    from pysph.base.utils import get_particle_array as gpa
    from pysph.tools import uniform_distribution as ud
    khi.tf = t_end  # read by KHInstability.configure_scheme

    class Gresho(khi.KHInstability):
        def initialize(self):
            super().initialize()  # hdx = 1.5
            self.nx = n
            self.dx = self.dy = 1.0 / n

        def create_particles(self):
            x, y = ud.uniform_distribution_cubic2D(self.dx, 0.0, 1.0, 0.0, 1.0)[:2]
            x, y = x.ravel(), y.ravel()
            dx, dy = x - 0.5, y - 0.5
            r = np.hypot(dx, dy)
            vphi, p = gresho_vphi_exact(r), gresho_pressure(r)
            rs = np.where(r > 0, r, 1.0)
            rho = np.ones_like(x)
            h = self.hdx * self.dx
            fluid = gpa(name="fluid", x=x, y=y, u=-vphi * dy / rs, v=vphi * dx / rs, rho=rho, p=p,
                        e=p / ((GAMMA_GRESHO - 1) * rho), m=self.dx * self.dx * rho, h=h, h0=h)
            self.scheme.setup_properties([fluid])
            return [fluid]

    return Gresho


def worker(case, scheme, n, t_end, outdir):
    """One PySPH run in this process; prints one JSON line."""
    import compyle.config
    t0 = time.perf_counter()
    if case == "sod":
        app = _sod_app(t_end)(output_dir=outdir)
        argv = ["--nl", str(n)]
    else:
        app = _gresho_app(n, t_end)(output_dir=outdir)
        argv = []
    app.setup(["--scheme", scheme, "--disable-output", "-q", *argv])
    t1 = time.perf_counter()
    app.solver.solve()
    t2 = time.perf_counter()
    pa = app.particles[0]
    nr = pa.num_real_particles
    real = np.asarray(pa.tag[:nr]) == 0
    x, rho, m = (np.asarray(a[:nr], float)[real] for a in (pa.x, pa.rho, pa.m))
    if case == "sod":
        x = x + 0.5  # the example's [-0.5, 0.5], diaphragm 0 -> lpjax's [0, 1], diaphragm 0.5
        err = float(np.sum(np.abs(rho - exact_riemann_density(x, app.solver.t)) * m / rho))
    else:
        y, u, v = (np.asarray(a[:nr], float)[real] for a in (pa.y, pa.u, pa.v))
        dx, dy = np.mod(x, 1.0) - 0.5, np.mod(y, 1.0) - 0.5
        r = np.hypot(dx, dy)
        vphi = (-u * dy + v * dx) / np.where(r > 0, r, 1.0)
        err = float(np.mean(np.abs(vphi - gresho_vphi_exact(r))))
    s = app.solver
    print("PYSPH_ROW " + json.dumps({
        "error": err, "finite": bool(np.all(np.isfinite(rho))), "particles": int(real.sum()),
        "setup_s": t1 - t0, "solve_s": t2 - t1, "t": float(s.t), "steps": int(s.count),
        "dt": float(s.dt), "adaptive_timestep": bool(s.adaptive_timestep),
        "kernel": type(s.kernel).__name__, "integrator": type(s.integrator).__name__,
        "openmp": bool(compyle.config.get_config().use_openmp),
        "hdx": float(app.hdx), "scheme_params": _scheme_params(app.scheme.scheme)}), flush=True)


def _scheme_params(sch):
    out = {"class": type(sch).__name__}
    for k, v in vars(sch).items():
        if isinstance(v, (int, float, bool, str)) and not k.startswith("_"):
            out[k] = v
    return out


# ----------------------------------------------------------------------------- driver

def run_row(case, scheme, n, t_end, timeout):
    """Two identical runs, each its own process, sharing a fresh compile cache (a fresh
    $HOME): the first compiles, the second is timed."""
    runs = []
    with tempfile.TemporaryDirectory(prefix="pysph_peer_") as home:
        env = dict(os.environ, HOME=home)
        for _ in range(2):
            cmd = [sys.executable, os.path.abspath(__file__), "--worker", case, scheme, str(n), repr(t_end),
                   os.path.join(home, "out")]
            t0 = time.perf_counter()
            try:
                p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
            except subprocess.TimeoutExpired:
                return {"status": f"timeout > {timeout} s"}
            wall = time.perf_counter() - t0
            line = [ln for ln in p.stdout.splitlines() if ln.startswith("PYSPH_ROW ")]
            if p.returncode or not line:
                return {"status": "failed", "stderr_tail": (p.stderr or p.stdout)[-1500:]}
            r = json.loads(line[-1][len("PYSPH_ROW "):])
            r["process_s"] = wall
            runs.append(r)
    first, second = runs
    row = {k: v for k, v in second.items() if k not in ("setup_s", "solve_s", "process_s")}
    row.update(status="ok" if second["finite"] else "non-finite",
               wall_s=second["solve_s"], setup_s=second["setup_s"],
               wall_first_s=first["setup_s"] + first["solve_s"], setup_first_s=first["setup_s"],
               process_s=second["process_s"], process_first_s=first["process_s"],
               error_first=first["error"])
    return row


SOD_SCHEMES = ("tsph", "gsph", "crk")  # PySPH's sod_shocktube scheme names (also: adke, mpm, psph, magma2)
GRESHO_SCHEMES = ("crksph", "magma2", "tsph")  # kelvin_helmholtz_instability's (also: gsph, adke, mpm, psph)


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        case, scheme, n, t_end, outdir = sys.argv[2:7]
        return worker(case, scheme, int(n), float(t_end), outdir)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="Gresho to t = 0.5 (the trade study's quick time)")
    ap.add_argument("--out", default="experiments/results/pysph_peer.json")
    ap.add_argument("--sod-schemes", default=",".join(SOD_SCHEMES))
    ap.add_argument("--gresho-schemes", default=",".join(GRESHO_SCHEMES))
    ap.add_argument("--sod-nl", default="160,320,640", help="left-state particles (total = nl * 9/8)")
    ap.add_argument("--gresho-n", default="32,64")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per process")
    a = ap.parse_args()
    ps, us = _check_exact()
    t_gresho = 0.5 if a.quick else 1.0
    import pysph
    rows = []

    def emit(row):
        rows.append(row)
        print({k: row.get(k) for k in ("case", "scheme", "n", "particles", "error", "wall_s", "wall_first_s",
                                       "status")}, flush=True)
        _write(a, rows, ps, us, t_gresho, pysph.__version__)

    for scheme in filter(None, a.sod_schemes.split(",")):
        for nl in map(int, filter(None, a.sod_nl.split(","))):
            emit({"case": "sod", "code": f"PySPH {scheme}", "scheme": scheme, "n": nl,
                  **run_row("sod", scheme, nl, SOD_T, a.timeout)})
    for scheme in filter(None, a.gresho_schemes.split(",")):
        for n in map(int, filter(None, a.gresho_n.split(","))):
            emit({"case": "gresho", "t_end": t_gresho, "code": f"PySPH {scheme}", "scheme": scheme, "n": n,
                  **run_row("gresho", scheme, n, t_gresho, a.timeout)})
    print(f"wrote {a.out}")


def _write(a, rows, ps, us, t_gresho, version):
    os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
    cmd = "/tmp/pysphenv/bin/python experiments/pysph_peer.py" + " ".join([""] + sys.argv[1:])
    with open(a.out, "w") as f:
        json.dump({"command": cmd, "pysph": version, "python": sys.version.split()[0],
                   "exact_sod_star": {"p": ps, "u": us},
                   "cases": {"sod": {"t": SOD_T, "gamma": GAMMA_SOD, "norm": "sum |rho - rho_exact| m / rho",
                                     "setup": "pysph.examples.gas_dynamics.sod_shocktube, tf -> 0.2, x + 0.5"},
                             "gresho": {"t": t_gresho, "gamma": GAMMA_GRESHO, "P0": 5.0,
                                        "norm": "mean over particles |v_phi - v_phi_exact|",
                                        "setup": "kelvin_helmholtz_instability's schemes and dt, Gresho particles"}},
                   "timing": "wall_s: solver.solve() of the second of two identical runs (separate processes, "
                             "shared fresh compile cache); wall_first_s: setup + solve of the first, with "
                             "PySPH's code generation and compilation",
                   "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
