"""Throughput of the 2D/3D LP step: particle-steps per second, where the time goes, and
the peak memory, compile time apart.

Problem: a smooth periodic flow on a lattice (2D: the Yee vortex of lpjax.problems_nd;
3D: a Taylor-Green velocity field u = 0.1 (sin x cos y cos z, -cos x sin y cos z, 0) on
rho = P = 1, gamma 1.4, in the periodic box [0, 2 pi)^3). Configurations: dimension 2
and 3 x N about 1e4 and 1e5 x order 1 and 2 x float64 and float32; CFL 0.4, limiter
"extremum", area closure on (lpjax.geometry.CLOSURE_ITERS iterations).

Method, per configuration, each in its own process (so that its peak resident memory is
its own):
* allocate the neighbour set and the pair capacity K as lpjax.solver_nd.run does;
* compile the solver's chunk (``chunk`` steps in one lax.scan) and run it once (compile_s
  is that first call minus one steady call);
* time ``repeats`` further calls of the same chunk (the steps are real: the state moves
  on; no step is masked); throughput = N x chunk / median wall;
* time shares of one sweep along x, each part jitted alone and timed as the median of 5
  calls: pair compaction from the jax-md candidates ("pairs"), the fits, pair areas and
  their closure ("geometry"), and the whole sweep; "update" is the sweep minus the two
  (one-sided slopes, limiter, Riemann fluxes, the update and its ladder). The neighbour
  rebuild (jax-md cell list, forced by moving every particle beyond the skin) is timed
  alone as well, with how many steps of the timed chunks actually rebuilt the list;
* peak memory = the process's maximum resident set (ru_maxrss) at the end.

Run:  python experiments/bench_nd.py --repeats 1   (full, 29 min on this 2-core CPU; docs numbers)
      python experiments/bench_nd.py --quick    (N = 1e4 only, about 3 min)
Prints a markdown table and writes JSON to experiments/results/bench_nd.json
(bench_nd_quick.json with --quick). Every program is compiled with lpjax's compiler
options (lpjax.compiler); ``--xla-defaults`` compiles with XLA's defaults instead, for an
A/B comparison (the JSON name then ends in ``_xla_defaults``). ``--pair-radius min|max|C`` sets
the pair radius rule of a ``--one`` row (default lpjax.pairs.PAIR_RADIUS).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def _problem(dim, N, precision, pkg="lpjax"):
    """The benchmark's problem, built by package ``pkg`` (another checkout of lpjax imported
    under another name, for experiments/step_ab.py)."""
    import importlib

    import numpy as np

    problems_nd = importlib.import_module(f"{pkg}.problems_nd")
    PolytropicGas = importlib.import_module(f"{pkg}.eos").PolytropicGas
    ProblemND = importlib.import_module(f"{pkg}.solver_nd").ProblemND

    if dim == 2:
        return problems_nd.yee_vortex(int(round(N ** 0.5)), precision=precision)
    n = int(round(N ** (1 / 3)))
    L = 2 * np.pi
    x, h = problems_nd.lattice((n,) * 3, (0,) * 3, (L,) * 3)
    X, Y, Z = x.T
    u = 0.1 * np.stack([np.sin(X) * np.cos(Y) * np.cos(Z), -np.cos(X) * np.sin(Y) * np.cos(Z), 0 * X], 1)
    eos = PolytropicGas(1.4)
    st = problems_nd.make_state(x, np.ones(len(x)), u, np.ones(len(x)), h.prod(), precision, eos)
    return ProblemND(st, eos, (L,) * 3, "taylor-green-3d", surfaces=False)


def _median_time(fn, *args, n=5):
    import jax

    jax.block_until_ready(fn(*args))
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def run_one(dim, N, order, precision, chunk, repeats, xla_defaults=False, pair_radius=None):
    import jax
    import jax.numpy as jnp

    if precision == "float64":
        jax.config.update("jax_enable_x64", True)
    from lpjax import compiler, geometry, neighbours, pairs, solver_nd, sweep

    if xla_defaults:
        compiler.CPU_OPTIONS.clear()

    prob = _problem(dim, N, precision)
    st, eos = prob.state, prob.eos
    box = tuple(float(b) for b in prob.box)
    dt_ = st.x.dtype
    t0 = time.perf_counter()
    rule = pairs.check_pair_radius(pairs.PAIR_RADIUS if pair_radius is None else pair_radius)
    nset, K = solver_nd._allocate(st, box, pair_radius=rule)
    alloc_s = time.perf_counter() - t0
    fn = solver_nd._chunk_fn(order, "extremum", K, box, False, chunk, True, geometry.CLOSURE_ITERS,
                             pair_radius=rule)

    def call(s, ns):
        out = fn(s, ns, eos, jnp.asarray(0.0, dt_), jnp.asarray(1e9, dt_), jnp.asarray(0.4, dt_),
                 jnp.asarray(0, jnp.int32))
        jax.block_until_ready(out)
        return out

    t0 = time.perf_counter()
    out = call(st, nset)
    first = time.perf_counter() - t0
    if int(out[3]) != 0:
        raise RuntimeError(f"chunk stopped with status {int(out[3])} (reallocation needed): enlarge head room")
    walls, rebuilt, s, ns = [], 0, out[0], out[1]
    for _ in range(repeats):
        ref = ns.nbrs.reference_position
        t0 = time.perf_counter()
        out = call(s, ns)
        walls.append(time.perf_counter() - t0)
        if int(out[3]) != 0:
            raise RuntimeError(f"chunk stopped with status {int(out[3])}")
        rebuilt += int(bool(jnp.any(out[1].nbrs.reference_position != ref)))
        s, ns = out[0], out[1]
    wall = statistics.median(walls)

    # shares of one x sweep, at the state reached
    cand = ns.idx
    dt = sweep.stable_dt(s, eos, sweep.step_pairs(s, cand, K, box, None, rule), 0.4, box)
    r = pairs.search_radius(s.volume, dim)
    f_pairs = compiler.jit(lambda x, r, c: pairs.compact(x, r, c, K, box, rule))
    P = f_pairs(s.x, r, cand)

    def geom(P, vol, r):
        g = geometry.build(P, vol, r, False)
        A = jnp.where(P.mask, geometry.pair_area(P, g, 0), 0.0)
        return geometry.close(P, A, g.surface)

    f_geom = compiler.jit(geom)
    f_sweep = compiler.jit(lambda s, c, dt: sweep.sweep(s, eos, c, 0, dt, order=order, limiter="extremum",
                                                   K=K, box=box, surfaces=False, pair_radius=rule)[0])
    t_pairs = _median_time(f_pairs, s.x, r, cand)
    t_geom = _median_time(f_geom, P, s.volume, r)
    t_sweep = _median_time(f_sweep, s, cand, dt)
    shift = jnp.asarray(neighbours_shift(ns), dt_)
    f_nbr = compiler.jit(lambda ns, x: neighbours.update(ns, x))
    t_rebuild = _median_time(f_nbr, ns, s.x + shift)
    n_sweeps = 3 if dim == 2 else 5
    step_s = wall / chunk
    return {
        "dim": dim, "N": int(st.n), "order": order, "precision": precision, "pair_radius": rule, "K": K,
        "candidates_M": int(cand.shape[1]), "chunk": chunk, "repeats": repeats,
        "median_wall_s": wall, "walls_s": walls, "particle_steps_per_s": st.n * chunk / wall,
        "compile_s": first - wall, "allocate_s": alloc_s,
        "sweep_s": t_sweep, "pairs_s": t_pairs, "geometry_s": t_geom,
        "update_s": max(t_sweep - t_pairs - t_geom, 0.0), "sweeps_per_step": n_sweeps,
        "step_s": step_s, "rebuild_s": t_rebuild, "chunks_that_rebuilt": rebuilt,
        "peak_rss_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def neighbours_shift(ns):
    """A uniform displacement past the skin, so that jax-md's update rebuilds."""
    return ns.cutoff * max(ns.skin, 0.05) * 1.01


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--one", nargs=4, metavar=("DIM", "N", "ORDER", "PRECISION"), help=argparse.SUPPRESS)
    ap.add_argument("--chunk", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--xla-defaults", action="store_true", help="compile with XLA's default options")
    from lpjax.cli import _pair_radius_arg
    ap.add_argument("--pair-radius", type=_pair_radius_arg, default=None, metavar="min|max|C",
                    help="the pair radius rule of --one (default lpjax.pairs.PAIR_RADIUS)")
    a = ap.parse_args(argv)
    if a.one:
        dim, N, order, prec = int(a.one[0]), int(a.one[1]), int(a.one[2]), a.one[3]
        chunk = a.chunk or (16 if N <= 20000 else 4)
        print(json.dumps(run_one(dim, N, order, prec, chunk, a.repeats, a.xla_defaults, a.pair_radius)))
        return 0
    sizes = (10_000,) if a.quick else (10_000, 100_000)
    rows = []
    for dim in (2, 3):
        for N in sizes:
            for order in (1, 2):
                for prec in ("float64", "float32"):
                    cmd = [sys.executable, __file__, "--one", str(dim), str(N), str(order), prec,
                           "--repeats", str(1 if a.quick else a.repeats)] + (["--xla-defaults"] if a.xla_defaults else [])
                    t0 = time.perf_counter()
                    p = subprocess.run(cmd, capture_output=True, text=True)
                    if p.returncode != 0:
                        print(p.stderr[-3000:], file=sys.stderr)
                        rows.append({"dim": dim, "N": N, "order": order, "precision": prec,
                                     "error": p.stderr.strip().splitlines()[-1]})
                        continue
                    row = json.loads(p.stdout.strip().splitlines()[-1])
                    row["process_wall_s"] = time.perf_counter() - t0
                    rows.append(row)
                    print(f"{dim}D N={row['N']:>6} order {order} {prec}: {row['particle_steps_per_s']:.3g} "
                          f"particle-steps/s, peak {row['peak_rss_MiB']:.0f} MiB", flush=True)
    print()
    print("| dim | N | order | precision | particle-steps/s | step (s) | compile (s) | pairs | geometry | update | "
          "rebuild (s) | K | M | peak RSS (MiB) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "error" in r:
            print(f"| {r['dim']} | {r['N']} | {r['order']} | {r['precision']} | failed: {r['error']} |")
            continue
        sw = r["sweep_s"]
        print(f"| {r['dim']} | {r['N']} | {r['order']} | {r['precision']} | {r['particle_steps_per_s']:.3g} | "
              f"{r['step_s']:.3g} | {r['compile_s']:.1f} | {r['pairs_s'] / sw:.0%} | {r['geometry_s'] / sw:.0%} | "
              f"{r['update_s'] / sw:.0%} | {r['rebuild_s']:.3g} | {r['K']} | {r['candidates_M']} | "
              f"{r['peak_rss_MiB']:.0f} |")
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / (("bench_nd_quick" if a.quick else "bench_nd") + ("_xla_defaults" if a.xla_defaults else "") + ".json")
    meta = {"machine": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count(),
            "python": platform.python_version(), "date": time.strftime("%Y-%m-%d"),
            "compiler_options": "xla defaults" if a.xla_defaults else "lpjax.compiler.CPU_OPTIONS"}
    out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
