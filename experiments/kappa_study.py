"""LP's neighbour count in 2D: the search radius kappa (local spacings) against error and
time, on the trade study's 2D cases (issue 6; ``solver_nd.run(kappa=...)``,
``numerics.kappa`` in a scene file, ``tradeoff.setting("lp2", n, kappa=...)``).

For each of gresho (32^2, t = 0.5), sedov (31^2, t = 0.5) and powder (n = 10, t = 0.2 ms,
against the study's n = 20 reference) it runs LP order 2 at kappa = 2.0, the default 2.5
and 3.0 through :func:`lpjax.tradeoff.run_setting` (quick mode: caches cleared, run twice,
the second run timed), and writes every row.

    python experiments/kappa_study.py [CASE ...]   (about 15 min on this 2-core machine)

JSON: experiments/results/kappa_study.json (the rows, as the trade study's).
"""
import json
import sys
from pathlib import Path

import lpjax

OUT = Path(__file__).resolve().parent / "results" / "kappa_study.json"
SIZES = {"gresho": 32, "sedov": 31, "powder": 10}


def main(cases):
    lpjax.set_precision("float64")
    from lpjax import tradeoff
    out = {}
    for case in cases:
        c = tradeoff.get_case(case)
        ctx = {"reference": c.reference(c, True)} if c.reference is not None else {}
        rows = []
        for kappa in (2.0, None, 3.0):
            s = tradeoff.setting("lp2", SIZES[case], cfl=0.4, **({} if kappa is None else {"kappa": kappa}))
            row = tradeoff.run_setting(c, s, quick=True, context=ctx)
            print(case, kappa, row["error"], row["wall_s"], row["wall_first_s"], row["steps"], row["status"], flush=True)
            rows.append(row)
        out[case] = rows
        OUT.write_text(json.dumps(out, indent=1, default=str))


if __name__ == "__main__":
    main(sys.argv[1:] or list(SIZES))
