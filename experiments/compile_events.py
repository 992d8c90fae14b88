"""Where a run's compile time goes: every XLA compile of one solver_nd.run, by the lpjax
line that dispatched it (docs/performance.md, "Allocation compiled, not dispatched op by
op", "Head room that grows with each reallocation").

    python experiments/compile_events.py [--problem line-sod] [--t-end T] [--headroom fixed] [--tag NAME]

The default problem is the line-Sod test of tests/test_sweep.py (problems_nd.line_sod: 100
particles in a row between two walls, to t = 0.2). Also: ``vacuum-disk`` (the vacuum-disk
test, 12 across, t = 0.12), ``sedov`` and ``noh`` (their ``lpjax verify --quick`` runs,
41^2 to t = 0.5 and 24 per unit length to t = 0.6). A listener on JAX's compile-duration
event records each compile with the Python stack that caused it; compiles of the chunk
(``run_chunk``) are counted apart from everything else ("eager": single operations
dispatched from the host, each compiled on its own). ``--headroom fixed`` allocates as
lpjax did before 2026-12-22: the same margins at every reallocation, the cutoff margin
times 1.5 only when outgrown within one step (solver_nd.Headroom grows what was outgrown).
Writes experiments/results/compile_events{TAG}.json and prints the table.
"""
from __future__ import annotations

import argparse
import collections
import json
import time
import traceback
from pathlib import Path

from jax import monitoring

import lpjax
from lpjax import problems_nd, solver_nd

EVENT = "/jax/core/compile/backend_compile_duration"
PROBLEMS = {"line-sod": (lambda: problems_nd.line_sod(100), 0.2),
            "vacuum-disk": (lambda: problems_nd.vacuum_ball(12, dim=2), 0.12),
            "sedov": (lambda: problems_nd.sedov(41), 0.5),
            "noh": (lambda: problems_nd.noh(24, dim=2), 0.6)}


def _fixed(self, why, dim, steps):
    """The head room before 2026-12-22: unchanged, but the cutoff margin times 1.5 when a
    chunk was outgrown at its first step (the rule tested the chunk's steps, not the
    steps since the allocation: the same right after a reallocation)."""
    return solver_nd.Headroom(1.5 * self.margin if steps == 0 else self.margin, self.capacity, self.box_margin)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", choices=sorted(PROBLEMS), default="line-sod")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--headroom", choices=("grown", "fixed"), default="grown")
    ap.add_argument("--tag", default="")
    args = ap.parse_args()
    lpjax.set_precision("float64")
    sites = collections.defaultdict(lambda: {"compiles": 0, "seconds": 0.0, "programs": set()})

    def listen(name, secs, **kw):
        if name != EVENT:
            return
        fn = kw.get("fun_name", "")
        frames = [f for f in traceback.extract_stack() if "/lpjax/" in f.filename]
        where = "chunk" if "run_chunk" in fn else \
            " <- ".join(f"{f.filename.split('/')[-1]}:{f.lineno}" for f in frames[-2:][::-1]) or "(outside lpjax)"
        sites[where]["compiles"] += 1
        sites[where]["seconds"] += secs
        sites[where]["programs"].add(fn)

    monitoring.register_event_duration_secs_listener(listen)
    if args.headroom == "fixed":
        solver_nd.Headroom.grown = _fixed
    make, t_end = PROBLEMS[args.problem]
    t_end = t_end if args.t_end is None else args.t_end
    prob = make()
    t0 = time.perf_counter()
    res = solver_nd.run(prob, t_end)
    wall = time.perf_counter() - t0
    rows = sorted(({"where": k, "compiles": v["compiles"], "seconds": v["seconds"],
                    "programs": sorted(v["programs"])[:6]} for k, v in sites.items()),
                  key=lambda r: -r["seconds"])
    eager = [r for r in rows if r["where"] != "chunk"]
    out = {"problem": args.problem, "t_end": t_end, "headroom": args.headroom, "steps": res.steps,
           "reallocations": res.diagnostics["reallocations"],
           "reallocation_causes": res.diagnostics["reallocation_causes"], "wall_s": wall,
           "chunk_compiles": sum(r["compiles"] for r in rows if r["where"] == "chunk"),
           "chunk_compile_s": sum(r["seconds"] for r in rows if r["where"] == "chunk"),
           "eager_compiles": sum(r["compiles"] for r in eager),
           "eager_compile_s": sum(r["seconds"] for r in eager), "sites": rows,
           "date": time.strftime("%Y-%m-%d")}
    path = Path(__file__).parent / "results" / f"compile_events{args.tag}.json"
    path.write_text(json.dumps(out, indent=1))
    print(f"wall {wall:.1f} s, {res.steps} steps, {out['reallocations']} reallocations "
          f"{out['reallocation_causes']}")
    print(f"chunk: {out['chunk_compiles']} compiles, {out['chunk_compile_s']:.1f} s; "
          f"eager: {out['eager_compiles']} compiles, {out['eager_compile_s']:.1f} s")
    for r in rows[:15]:
        print(f"{r['seconds']:7.2f} s {r['compiles']:4d} x  {r['where']}  {r['programs'][:3]}")


if __name__ == "__main__":
    main()
