"""Throughput of the 1D LP step: particle-steps per second, compile time apart.

Problem: the Sod shock tube (rho, u, P) = (1, 0, 1) | (0.125, 0, 0.1) on [0, 1] with walls,
uniform particles, CFL 0.5. Configurations: N in {1e3, 1e4, 1e5} x order {1, 2} x
float64/float32 with the "conservative" scheme, and the "pressure" scheme at order 2
(both precisions). N = 100 is added as an extra point that exposes the fixed per-step
cost. ``chunk`` (steps per compiled ``lax.scan``) is 256, the :func:`lpjax.run` default,
except 128 at N = 1e5 (there the host work per chunk is negligible and a 128-step chunk
keeps the full benchmark within ~10 minutes on 2 cores).

Method, per configuration:

* Fixed step counts, filling whole chunks. A compiled chunk always executes all ``chunk``
  scan iterations (steps after t_end are masked, not skipped), so the timed run aims at
  95 % of a whole number of chunks: ~4 chunks at N <= 1e3, 2 at 1e4, 1 at 1e5. t_end is
  found by a short secant/bisection search on runs at N_cal = min(N, 1000): with uniform
  spacing the discrete Sod solution is self-similar in (N t, step) until a wave reaches a
  wall, so the step count reached at time t depends only on N t and the search is cheap.
  (The step rate depends on the scheme: the pressure form takes ~6x more steps than the
  conservative one to reach the same t on this problem.)
* Warm-up: one run of a few steps (N t = 1). It compiles the chunk for that
  shape/dtype/configuration, then executes it once in full. compile_s = warm-up wall
  time - the steady time of one chunk (timed median / chunks executed).
* Probe: one untimed run to that t_end at N itself; if its step count falls outside
  [ACCEPT, 1] x chunks x chunk (float32 rounding or the pressure form's sensitivity can
  shift it from the N_cal count), t_end is rescaled once in proportion.
* Timed: ``repeats`` runs (3) of the same t_end from the initial state; the median wall
  time is reported, with the spread (max - min) / min of the repeats. :func:`lpjax.run`
  returns host values (it syncs after every chunk), so its ``wall_time`` covers all
  device work.
* Throughput = N * steps / median wall, steps = the steps taken to t_end.
* A fit wall/step = a + b N per (order, scheme, precision) splits the cost into a fixed
  part a (dispatch, scan bookkeeping, reductions' latency) and a per-particle part b.

Cores: by default the process pins itself to ONE core (``--cores 1``) before JAX starts:
on this 2-core machine one core was faster than two at every size measured (small fused
kernels; docs/performance.md, "Threads"). History: GFD used to factor its stencils with
jaxlib 0.10.2's batched LAPACK QR, which deadlocked XLA's 2-thread intra-op pool at
N = 1e5 (11 of 12 processes, all threads idle in ``jax::ParallelBatchMap``); lpjax.gfd now
uses its own QR (no LAPACK call in the compiled step) and ``--cores all`` runs at 1e5.
A watchdog still turns any hang into a stack dump and exit after 600 s.

Run:  python experiments/bench_1d.py            (full, ~6-8 min on a 2-core CPU)
      python experiments/bench_1d.py --quick    (~1 min: N = 1e3, 1e4; one chunk; 1 repeat)
      python experiments/bench_1d.py --cores all --sizes 1000 10000   (threads comparison)
Prints a markdown table and writes JSON to experiments/results/bench_1d.json (--quick,
--cores, --sizes, --xla-defaults add a suffix, e.g. bench_1d_quick.json, so the full result is kept).
Programs compile with lpjax's compiler options (lpjax.compiler); --xla-defaults uses XLA's.
"""
from __future__ import annotations

import argparse
import faulthandler
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

jax = lpjax = None  # imported in main(), after the CPU affinity is set

LEFT, RIGHT = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)
CFL = 0.5
CAL_N = 1000          # t_end search at min(N, CAL_N) particles
FILL = 0.95           # timed runs aim at this fraction of their chunks
ACCEPT = 0.90         # ... and accept a step count in [ACCEPT, 1] x chunks x chunk
WARM_NT = 1.0         # warm-up span in N t: a few steps, one call of the compiled chunk
APRIORI_STEPS_PER_NT = 6.7  # conservative Sod, CFL 0.5 (measured); first guess only

# N -> (chunk, timed chunks)
PLAN_FULL = {100: (256, 4), 1_000: (256, 4), 10_000: (256, 2), 100_000: (128, 1)}
PLAN_QUICK = {1_000: (256, 1), 10_000: (256, 1)}

WATCHDOG_S = 600      # a configuration that takes longer is stuck: dump stacks and exit

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "results" / "bench_1d.json"


def configs(sizes):
    """(N, order, scheme, precision) in run order (ascending N: the t_end search at
    N = CAL_N reuses that configuration's compiled chunk)."""
    return [(n, order, scheme, prec)
            for n in sizes
            for prec in ("float64", "float32")
            for order, scheme in ((1, "conservative"), (2, "conservative"), (2, "pressure"))]


def problem(n, prec):
    return lpjax.riemann_problem(LEFT, RIGHT, n=n, precision=prec)


def find_tau(n_cal, order, scheme, prec, chunk, n_chunks, log):
    """N t at which a run takes between ACCEPT and 1 times n_chunks * chunk steps."""
    cap = n_chunks * chunk
    target, low = FILL * cap, ACCEPT * cap
    p = problem(n_cal, prec)
    kw = dict(order=order, scheme=scheme, cfl=CFL, chunk=256)
    lo, hi = 0.0, math.inf
    tau = target / APRIORI_STEPS_PER_NT
    best = None
    for it in range(10):
        steps = lpjax.run(p, tau / n_cal, **kw).steps
        log.append({"N_cal": n_cal, "order": order, "scheme": scheme, "precision": prec,
                    "tau": tau, "steps": steps})
        if low <= steps <= cap:
            return tau, steps
        if steps < low:
            lo, best = tau, (tau, steps)
        else:
            hi = tau
        guess = tau * target / max(steps, 1)
        tau = guess if lo < guess < hi else (0.5 * (lo + hi) if hi < math.inf else 2 * tau)
    if best is None:
        raise RuntimeError(f"no t_end found for {cap} steps ({order}, {scheme}, {prec})")
    return best


def bench_one(n, order, scheme, prec, chunk, n_chunks, repeats, taus, log):
    p = problem(n, prec)
    kw = dict(order=order, scheme=scheme, cfl=CFL, chunk=chunk)
    warm = lpjax.run(p, WARM_NT / n, **kw)
    if not 0 < warm.steps <= chunk:
        raise RuntimeError(f"warm-up took {warm.steps} steps, not within one chunk ({chunk})")
    n_cal = min(n, CAL_N)
    key = (n_cal, order, scheme, prec, n_chunks * chunk)
    if key not in taus:
        if n_cal != n and (n_cal, order, scheme, prec) not in {k[:4] for k in taus}:
            raise RuntimeError(f"N = {n_cal} must run before N = {n} (t_end search)")
        taus[key] = find_tau(n_cal, order, scheme, prec, chunk, n_chunks, log)
    t_end = taus[key][0] / n
    cap = n_chunks * chunk
    # the search ran at N_cal; rounding (float32) and the pressure form's sensitivity can
    # shift the count at N: one proportional correction from a probe run at N itself
    probe = lpjax.run(p, t_end, **kw).steps
    retuned = not ACCEPT * cap <= probe <= cap
    if retuned:
        t_end *= FILL * cap / probe
    walls, steps = [], None
    for _ in range(repeats):
        r = lpjax.run(p, t_end, **kw)
        walls.append(r.wall_time)
        if steps is not None and r.steps != steps:
            raise RuntimeError(f"step count changed between repeats: {steps} -> {r.steps}")
        steps = r.steps
    if r.state.x.dtype != np.dtype(prec):
        raise RuntimeError(f"state dtype {r.state.x.dtype}, asked for {prec}")
    med = statistics.median(walls)
    executed = math.ceil(steps / chunk)
    return {
        "N": n, "order": order, "scheme": scheme, "precision": prec, "chunk": chunk,
        "t_end": t_end, "steps": steps, "chunks_executed": executed,
        "wall_s": walls, "median_wall_s": med, "min_wall_s": min(walls),
        "spread": (max(walls) - min(walls)) / min(walls),
        "probe_steps": probe, "t_end_retuned": retuned,
        "us_per_step": 1e6 * med / steps,
        "ns_per_particle_step": 1e9 * med / (steps * n),
        "particle_steps_per_s": n * steps / med,
        "warmup_steps": warm.steps, "warmup_wall_s": warm.wall_time,
        "compile_s": warm.wall_time - med / executed,
    }


def fit_cost(rows):
    """Fit wall/step = a + b N per (order, scheme, precision), relative least squares."""
    groups = {}
    for r in rows:
        groups.setdefault((r["order"], r["scheme"], r["precision"]), []).append(r)
    fits = []
    for (order, scheme, prec), rs in groups.items():
        if len(rs) < 2:
            continue
        N = np.array([r["N"] for r in rs], float)
        t = np.array([r["median_wall_s"] / r["steps"] for r in rs])
        A = np.stack([np.ones_like(N), N], 1) / t[:, None]   # relative residuals
        (a, b), *_ = np.linalg.lstsq(A, np.ones_like(t), rcond=None)
        fits.append({"order": order, "scheme": scheme, "precision": prec,
                     "fixed_us_per_step": 1e6 * a, "ns_per_particle_step": 1e9 * b,
                     "N_half": a / b if (a > 0 and b > 0) else None,
                     "max_rel_residual": float(np.max(np.abs(a + b * N - t) / t))})
    return fits


def machine():
    import jaxlib
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "jax": jax.__version__,
        "jaxlib": getattr(jaxlib, "__version__", None),
        "lpjax": lpjax.__version__,
        "devices": [str(d) for d in jax.devices()],
        "backend": jax.default_backend(),
        "XLA_FLAGS": os.environ.get("XLA_FLAGS", ""),
    }


def markdown(rows, fits):
    lines = [
        "| N | order | scheme | precision | chunk | steps | median wall [s] | us/step"
        " | ns/particle-step | Mparticle-steps/s | spread | compile [s] |",
        "|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['N']:,} | {r['order']} | {r['scheme']} | {r['precision']} | {r['chunk']} "
            f"| {r['steps']} | {r['median_wall_s']:.3f} | {r['us_per_step']:,.0f} "
            f"| {r['ns_per_particle_step']:,.0f} | {r['particle_steps_per_s'] / 1e6:.2f} "
            f"| {r['spread']:.0%} | {r['compile_s']:.2f} |")
    if fits:
        lines += ["", "Fit of wall time per step = a + b N over the sizes above:", "",
                  "| order | scheme | precision | a: fixed [us/step] | b [ns/particle-step]"
                  " | N where b N = a | max rel. residual |",
                  "|---:|---|---|---:|---:|---:|---:|"]
        for f in fits:
            nh = f"{f['N_half']:,.0f}" if f["N_half"] else "-"
            lines.append(f"| {f['order']} | {f['scheme']} | {f['precision']} "
                         f"| {f['fixed_us_per_step']:.1f} | {f['ns_per_particle_step']:.0f} "
                         f"| {nh} | {f['max_rel_residual']:.0%} |")
    return "\n".join(lines)


def pin_cores(spec):
    """Restrict this process to `spec` cores ("all" or a count) before JAX starts.

    XLA:CPU sizes its intra-op thread pool from the affinity mask when the CPU client
    is created, so this must run before the first JAX computation.
    """
    avail = sorted(os.sched_getaffinity(0))
    if spec == "all":
        return avail
    k = int(spec)
    if not 1 <= k <= len(avail):
        raise SystemExit(f"--cores {spec}: this process may use {len(avail)} cores")
    use = avail[-k:]
    os.sched_setaffinity(0, use)
    return use


def main(argv=None):
    global jax, lpjax
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="~1 minute: N = 1e3 and 1e4 only, one timed chunk, one repeat")
    ap.add_argument("--repeats", type=int, default=None, help="timed runs per config (3; quick: 1)")
    ap.add_argument("--cores", default="1",
                    help="cores to run on: a count (default 1, the faster here) or 'all'")
    ap.add_argument("--sizes", type=int, nargs="+", default=None,
                    help="run only these N (from the plan: 100 1000 10000 100000; quick: 1000 10000)")
    ap.add_argument("--out", type=Path, default=None,
                    help="JSON path (default experiments/results/bench_1d.json; other "
                         "options add a suffix: bench_1d_quick.json, bench_1d_cores-all_N1000-10000.json)")
    ap.add_argument("--xla-defaults", action="store_true",
                    help="compile with XLA's default options, not lpjax's (lpjax.compiler); adds _xla_defaults")
    args = ap.parse_args(argv)

    cores = pin_cores(args.cores)
    import jax as _jax
    import lpjax as _lpjax
    jax, lpjax = _jax, _lpjax
    lpjax.set_precision("float64")  # float32 problems are built in float32 explicitly
    if args.xla_defaults:
        lpjax.compiler.CPU_OPTIONS.clear()
    plan = PLAN_QUICK if args.quick else PLAN_FULL
    if args.sizes:
        full = {**PLAN_FULL, **PLAN_QUICK} if args.quick else PLAN_FULL
        bad = [n for n in args.sizes if n not in full]
        if bad:
            raise SystemExit(f"--sizes {bad}: not in the plan {sorted(full)}")
        plan = {n: full[n] for n in args.sizes}
        if any(n > CAL_N for n in plan) and CAL_N not in plan:
            raise SystemExit(f"N > {CAL_N} needs N = {CAL_N} in --sizes (t_end search)")
    repeats = args.repeats or (1 if args.quick else 3)
    tag = ("_quick" if args.quick else "") + ("" if args.cores == "1" else f"_cores-{args.cores}") \
        + ("_N" + "-".join(map(str, sorted(plan))) if args.sizes else "") \
        + ("_xla_defaults" if args.xla_defaults else "")
    out = args.out or DEFAULT_OUT.with_name(f"bench_1d{tag}.json")
    print(f"running on core(s) {cores} of {os.cpu_count()}; jax {jax.__version__}, "
          f"{jax.devices()}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    taus, log, rows = {}, [], []
    for n, order, scheme, prec in configs(sorted(plan)):
        chunk, n_chunks = plan[n]
        faulthandler.dump_traceback_later(WATCHDOG_S, exit=True)
        r = bench_one(n, order, scheme, prec, chunk, n_chunks, repeats, taus, log)
        faulthandler.cancel_dump_traceback_later()
        rows.append(r)
        print(f"[{time.perf_counter() - t0:6.1f} s] N={n:>6} order={order} {scheme:12s} {prec}: "
              f"{r['steps']} steps, {r['median_wall_s']:.3f} s, "
              f"{r['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s, "
              f"compile {r['compile_s']:.2f} s", file=sys.stderr, flush=True)
    total = time.perf_counter() - t0
    fits = fit_cost(rows)
    table = markdown(rows, fits)
    print(table)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "command": " ".join(["python", "experiments/bench_1d.py"] + argv),
        "quick": args.quick, "repeats": repeats, "cfl": CFL,
        "problem": {"name": "sod", "left": LEFT, "right": RIGHT, "domain": [0.0, 1.0],
                    "boundary": "wall/wall", "layout": "uniform", "limiter": "extremum"},
        "machine": {**machine(), "cores_used": cores}, "total_wall_s": total, "results": rows, "fits": fits,
        "t_end_search": log, "markdown": table,
    }, indent=2))
    print(f"\nwrote {out} ({total:.0f} s total)", file=sys.stderr)


if __name__ == "__main__":
    main()
