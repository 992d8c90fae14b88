"""Cost of a neighbour-list rebuild: jax-md's one-piece Dense build against lpjax's
cell-by-cell build of the same list (lpjax.dense_list), in time and memory.

Problems: those of experiments/bench_nd.py (2D Yee vortex lattice; 3D Taylor-Green
lattice, periodic), at about 1e4 and 1e5 particles, float64. The list's cutoff, skin and
head room are those lpjax.solver_nd.run allocates (solver_nd._allocate). Per builder and
size, each in its own process (its peak resident memory is its own):
* allocate_s: the allocation (host; it includes compiling the build), twice, the second
  time reported as well;
* rebuild_s: the median of 5 jitted updates that must rebuild (every particle moved past
  half the skin);
* update_temp_MB: XLA's temporary memory of the compiled update (both branches of the
  skin's lax.cond), from ``compiled.memory_analysis()``;
* peak_rss_MiB: the process's maximum resident set at the end;
* checksum: sum over the list of idx * (column + 1), so that the two builders' lists can
  be compared (they must be equal).

Run:  python experiments/neighbour_rebuild.py          (about 5 minutes on this 2-core CPU)
      python experiments/neighbour_rebuild.py --dims 3 --builders lpjax cells/2 --tag _cells
Prints a markdown table; writes experiments/results/neighbour_rebuild{tag}.json. A builder
``cells/Q`` is lpjax's build on cells of 1/Q of the cutoff (``dense_list.neighbor_list``'s
``divisions``): its rows hold the same candidates as the others', in another order, which
``row_sets`` (the checksum of the sorted rows) compares.
"""
from __future__ import annotations

import argparse
import json
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
sys.path.insert(0, str(Path(__file__).resolve().parent))


def run_one(dim, N, builder, options="xla"):
    import jax
    import jax.numpy as jnp
    import numpy as np
    from jax_md import partition, space

    import lpjax
    lpjax.set_precision("float64")
    from bench_nd import _problem, neighbours_shift
    from lpjax import compiler, neighbours, solver_nd

    prob = _problem(dim, N, "float64")
    st = prob.state
    box = tuple(float(b) for b in prob.box)
    ns, K = solver_nd._allocate(st, box)  # lpjax's list (cell by cell) and its parameters
    if builder == "jax-md":
        L = jnp.asarray(ns.box, st.x.dtype)
        disp = space.periodic(L)[0] if ns.periodic else space.free()[0]
        fn = partition.neighbor_list(disp, L, ns.cutoff, dr_threshold=ns.skin * ns.cutoff,
                                     capacity_multiplier=ns.capacity_multiplier, format=partition.Dense)
    elif builder.startswith("cells/"):  # lpjax's build on cells of 1/q of the cutoff
        from lpjax import dense_list
        L = jnp.asarray(ns.box, st.x.dtype)
        disp = space.periodic(L)[0] if ns.periodic else space.free()[0]
        fn = dense_list.neighbor_list(disp, L, ns.cutoff, ns.skin * ns.cutoff, ns.capacity_multiplier,
                                      divisions=int(builder.split("/")[1]))
    else:
        fn = ns.fn
    x = neighbours._shift(st.x, ns.origin, ns.periodic)
    allocs = []
    for _ in range(2):
        t0 = time.perf_counter()
        nbrs = fn.allocate(x)
        jax.block_until_ready(nbrs.idx)
        allocs.append(time.perf_counter() - t0)
    x1 = x + jnp.asarray(neighbours_shift(ns), x.dtype)
    if ns.periodic:
        x1 = jnp.mod(x1, jnp.asarray(ns.box, x.dtype))
    opts = compiler.options() if options == "lpjax" else None  # lpjax's solvers compile with these
    upd = jax.jit(lambda nb, y: nb.update(y), compiler_options=opts).lower(nbrs, x1).compile()
    mem = upd.memory_analysis()
    out = upd(nbrs, x1)
    jax.block_until_ready(out.idx)
    ts = []
    for _ in range(5):
        t0 = time.perf_counter()
        jax.block_until_ready(upd(nbrs, x1).idx)
        ts.append(time.perf_counter() - t0)
    idx = np.asarray(out.idx, np.int64)
    return {"dim": dim, "N": int(st.n), "builder": builder, "options": options, "M": int(idx.shape[1]),
            "cell_capacity": int(nbrs.cell_list_capacity), "allocate_first_s": allocs[0],
            "allocate_s": allocs[1], "rebuild_s": statistics.median(ts),
            "update_temp_MB": mem.temp_size_in_bytes / 1e6,
            "overflow": int(out.error.code),
            "checksum": int(np.sum(idx * (np.arange(idx.shape[1]) + 1))),
            "row_sets": int(np.sum(np.sort(idx, axis=1) * (np.arange(idx.shape[1]) + 1))),
            "peak_rss_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--one", nargs=3, metavar=("DIM", "N", "BUILDER"), help=argparse.SUPPRESS)
    ap.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000])
    ap.add_argument("--dims", type=int, nargs="*", default=[2, 3])
    ap.add_argument("--builders", nargs="*", default=["jax-md", "lpjax"],
                    help="jax-md, lpjax (the list lpjax allocates) or cells/Q (lpjax's build on cells of "
                         "1/Q of the cutoff)")
    ap.add_argument("--options", choices=["xla", "lpjax"], default="xla",
                    help="compile the update with XLA's defaults or with lpjax.compiler.options(), the "
                         "options lpjax's solvers compile with")
    ap.add_argument("--tag", default="", help="suffix of the JSON's name")
    a = ap.parse_args(argv)
    if a.one:
        print(json.dumps(run_one(int(a.one[0]), int(a.one[1]), a.one[2], a.options)))
        return 0
    rows = []
    for dim in a.dims:
        for N in a.sizes:
            for builder in a.builders:
                p = subprocess.run([sys.executable, __file__, "--one", str(dim), str(N), builder,
                                    "--options", a.options],
                                   capture_output=True, text=True)
                if p.returncode != 0:
                    err = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else f"exit {p.returncode}"
                    rows.append({"dim": dim, "N": N, "builder": builder, "error": err})
                    print(f"{dim}D N={N} {builder}: failed: {err}", flush=True)
                    continue
                r = json.loads(p.stdout.strip().splitlines()[-1])
                rows.append(r)
                print(f"{dim}D N={r['N']} {builder}: rebuild {r['rebuild_s']:.3g} s, temp {r['update_temp_MB']:.0f} MB, "
                      f"peak {r['peak_rss_MiB']:.0f} MiB", flush=True)
    print()
    print("| dim | N | builder | M | rebuild (s) | allocate (s) | update temp (MB) | peak RSS (MiB) | same list |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "error" in r:
            print(f"| {r['dim']} | {r['N']} | {r['builder']} | failed: {r['error']} |")
            continue
        twin = [q for q in rows if q.get("dim") == r["dim"] and q.get("N") == r["N"] and q is not r and "error" not in q]
        # the same candidates in every row; lpjax's 3D list is built on half-size cells, so its
        # rows come in another order than jax-md's
        same = "-" if not twin or twin[0]["M"] != r["M"] or twin[0]["row_sets"] != r["row_sets"] else \
            "yes" if twin[0]["checksum"] == r["checksum"] else "yes (another order)"
        print(f"| {r['dim']} | {r['N']} | {r['builder']} | {r['M']} | {r['rebuild_s']:.3g} | {r['allocate_s']:.3g} | "
              f"{r['update_temp_MB']:.0f} | {r['peak_rss_MiB']:.0f} | {same} |")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"neighbour_rebuild{a.tag}.json").write_text(json.dumps(
        {"machine": platform.node(), "processor": platform.processor(), "date": time.strftime("%Y-%m-%d"),
         "command": " ".join(["python experiments/neighbour_rebuild.py"] + (argv or sys.argv[1:])), "rows": rows},
        indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
