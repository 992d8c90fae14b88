"""External peers beside LP, in one script on one machine (issue 6): PyClaw (clawpack's
second-order finite-volume code) on Sod and on the Gresho vortex, against lpjax's LP
order 2 on the same cases, same norms, same resolutions.

PyClaw is an optional extra: ``pip install -e .[peers]`` (clawpack 5.14.0 builds Fortran:
Debian's gfortran first, ``apt-get install gfortran``). The LP rows come from
:func:`lpjax.tradeoff.run_setting` (time of a second identical run, compile cached; the
first run's time with compilation beside it). The PyClaw rows are timed the same way
(its Fortran is compiled when installed).

    python experiments/peers.py [--quick] [--out experiments/results/peers.json]

Norms: Sod (gamma 1.4, walls, t = 0.2): L1 density error sum |rho - rho_exact| dx.
Gresho (gamma 5/3, P0 = 5, periodic unit square): mean over cells / particles of
|v_phi - v_phi,exact| at t (1, or 0.5 with --quick, the trade study's quick time).
PyClaw: Roe solvers with Harten's entropy fix (1D euler_with_efix, 2D euler_4wave with
transverse_waves = 2, i.e. unsplit), the MC limiter, CFL 0.9 / 0.8.
"""
import argparse
import json
import os
import time

import numpy as np

from lpjax import exact_nd, tradeoff
from lpjax.riemann_exact import ExactRiemannSolver, Side


def pyclaw_sod(n, t_end=0.2):
    from clawpack import pyclaw, riemann
    solver = pyclaw.ClawSolver1D(riemann.euler_with_efix_1D)
    solver.kernel_language = "Fortran"
    solver.limiters = pyclaw.limiters.tvd.MC
    solver.bc_lower[0] = solver.bc_upper[0] = pyclaw.BC.wall
    solver.cfl_desired, solver.cfl_max = 0.9, 1.0
    domain = pyclaw.Domain([pyclaw.Dimension(0.0, 1.0, n, name="x")])
    state = pyclaw.State(domain, 3)
    g = 1.4
    state.problem_data.update(gamma=g, gamma1=g - 1, efix=True)
    x = state.grid.x.centers
    rho = np.where(x < 0.5, 1.0, 0.125)
    p = np.where(x < 0.5, 1.0, 0.1)
    state.q[0], state.q[1], state.q[2] = rho, 0.0, p / (g - 1)
    claw = _controller(pyclaw, state, domain, solver, t_end)
    t0 = time.perf_counter()
    claw.run()
    wall = time.perf_counter() - t0
    q = claw.frames[-1].q
    ex = ExactRiemannSolver(Side(1.0, 0.0, 1.0, gamma=g), Side(0.125, 0.0, 0.1, gamma=g))
    err = float(np.sum(np.abs(q[0] - ex.solution(x, t_end, 0.5)[0])) / n)
    return err, wall


def pyclaw_gresho(n, t_end):
    from clawpack import pyclaw, riemann
    solver = pyclaw.ClawSolver2D(riemann.euler_4wave_2D)
    solver.transverse_waves = 2
    solver.limiters = pyclaw.limiters.tvd.MC
    solver.all_bcs = pyclaw.BC.periodic
    solver.cfl_desired, solver.cfl_max = 0.8, 1.0
    domain = pyclaw.Domain([0.0, 0.0], [1.0, 1.0], [n, n])
    sol = pyclaw.Solution(4, domain)
    g = 5.0 / 3.0
    sol.problem_data["gamma"] = g
    xx, yy = domain.grid.p_centers
    dx, dy = xx - 0.5, yy - 0.5
    r = np.hypot(dx, dy)
    vphi, P = exact_nd.gresho_state(r, gamma=g)
    rs = np.where(r > 0, r, 1.0)
    u, v = -vphi * dy / rs, vphi * dx / rs
    sol.q[0] = 1.0
    sol.q[1], sol.q[2] = u, v
    sol.q[3] = 0.5 * (u**2 + v**2) + P / (g - 1)
    claw = _controller(pyclaw, sol.state, domain, solver, t_end, solution=sol)
    t0 = time.perf_counter()
    claw.run()
    wall = time.perf_counter() - t0
    q = claw.frames[-1].q
    uu, vv = q[1] / q[0], q[2] / q[0]
    vphi_num = (-uu * dy + vv * dx) / rs
    err = float(np.mean(np.abs(vphi_num - vphi)))
    return err, wall


def _controller(pyclaw, state, domain, solver, t_end, solution=None):
    claw = pyclaw.Controller()
    claw.tfinal = t_end
    claw.solution = solution if solution is not None else pyclaw.Solution(state, domain)
    claw.solver = solver
    claw.num_output_times = 1
    claw.keep_copy = True
    claw.output_format = None
    claw.verbosity = 0
    return claw


def lp_row(case, n, quick):
    row = tradeoff.run_setting(case, tradeoff.setting("lp2", n), quick=quick)
    return {"code": "lpjax LP order 2", "n": n, "error": row["error"], "wall_s": row["wall_s"],
            "wall_first_s": row["wall_first_s"], "status": row["status"], "particles": row["particles"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="Gresho to t = 0.5 at 32^2 and 64^2 only")
    ap.add_argument("--out", default="experiments/results/peers.json")
    a = ap.parse_args()
    t_gresho = 0.5 if a.quick else 1.0
    rows = []
    pyclaw_sod(100)  # warm: the imports and first calls are not timed
    for n in (100, 200, 400, 800):
        err, wall = pyclaw_sod(n)
        rows.append({"case": "sod", "code": "PyClaw (Roe, MC)", "n": n, "error": err, "wall_s": wall})
        rows.append({"case": "sod", **lp_row("sod", n, True)})
        print(rows[-2], "\n", rows[-1], flush=True)
    for n in ((32, 64) if a.quick else (32, 64, 128)):
        err, wall = pyclaw_gresho(n, t_gresho)
        rows.append({"case": "gresho", "t": t_gresho, "code": "PyClaw (Roe, unsplit, MC)", "n": n,
                     "error": err, "wall_s": wall})
        if n <= 64:  # LP at 128^2 and t = 1 takes tens of minutes here
            rows.append({"case": "gresho", "t": t_gresho, **lp_row("gresho", n, a.quick)})
        print(rows[-2], "\n", rows[-1], flush=True)
    os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
    with open(a.out, "w") as f:
        json.dump({"command": "python experiments/peers.py" + (" --quick" if a.quick else ""), "rows": rows}, f,
                  indent=1)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
