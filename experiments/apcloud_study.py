"""AP-Cloud against PIC: error against node count and wall time, solver iterations.

    python experiments/apcloud_study.py            # writes experiments/results/apcloud_study.{json,png}
    python experiments/apcloud_study.py experiments/results vlasov   # rerun one case

Runs the three AP-Cloud verification cases (lpjax.apcloud.verify) at their full sizes:
free-space Poisson with analytic solutions (2D Gaussian, 3D Plummer), the highly
non-uniform two-Gaussian charge, and the isothermal-cylinder Vlasov-Poisson equilibrium.
Wall times: best of three calls of the jitted solve after compilation, on this machine's
CPU (recorded in the JSON); setup (tree, neighbours, GFD operators) apart.
"""
from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

import jax

import lpjax
from lpjax.apcloud import verify as V


CASES = {
    "apcloud-poisson": lambda d: V.apcloud_poisson(out=os.path.join(d, "apcloud_poisson.png")),
    "apcloud-nonuniform": lambda d: V.apcloud_nonuniform(ks=(0, 1, 2), pic_ns=(64, 128, 256, 512),
                                                         out=os.path.join(d, "apcloud_nonuniform.png")),
    "vlasov": lambda d: V.vlasov_case(compare_pic=True, out=os.path.join(d, "apcloud_vlasov.png")),
}


def main(out_dir="experiments/results", *only):
    """Run the cases (all, or those named after out_dir), updating the JSON after each one
    (cases already in the JSON and not named are kept)."""
    lpjax.set_precision("float64")
    os.makedirs(out_dir, exist_ok=True)
    path = Path(out_dir, "apcloud_study.json")
    res = json.loads(path.read_text()) if path.exists() else {}
    res["machine"] = {"platform": platform.platform(), "cpus": os.cpu_count(),
                      "jax": jax.__version__, "device": str(jax.devices()[0])}
    for name, fn in CASES.items():
        if only and name not in only:
            continue
        t0 = time.perf_counter()
        res[name] = fn(out_dir)
        res[name]["case_wall_s"] = time.perf_counter() - t0
        path.write_text(json.dumps(res, indent=1))
        r = res[name]
        print(name, "passed" if r["passed"] else "FAILED", {a: r[a] for a in ("n", "errors", "order") if a in r},
              flush=True)
    if all(k in res for k in CASES):
        plot(res, os.path.join(out_dir, "apcloud_study.png"))
    return res


def plot(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P, U = res["apcloud-poisson"], res["apcloud-nonuniform"]
    series = {"Gaussian 2D": (P["apcloud_2d"], P["pic_2d"]), "Plummer 3D": (P["apcloud_3d"], P["pic_3d"]),
              "two Gaussians 2D (0.5, 0.02)": (U["apcloud"], U["pic"])}
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    for (lab, (ap, pc)), col in zip(series.items(), ("C0", "C1", "C2")):
        for runs, style, name in ((ap, "o-", "AP-Cloud"), (pc, "s--", "PIC")):
            e = [r["error"] for r in runs]
            axes[0].loglog([r["solve_s"] for r in runs], e, style, color=col, label=f"{name}, {lab}")
            axes[1].loglog([r["nodes"] for r in runs], e, style, color=col, label=f"{name}, {lab}")
        axes[2].loglog([r["nodes"] for r in ap], [r["iterations"] for r in ap], "o-", color=col, label=f"AP-Cloud, {lab}")
    axes[0].set_xlabel("solve wall time [s] (jitted, CPU)")
    axes[1].set_xlabel("nodes")
    for ax in axes[:2]:
        ax.set_ylabel("max |phi - phi_exact| / max |phi_exact|")
    axes[2].set_xlabel("nodes")
    axes[2].set_ylabel("BiCGSTAB iterations (tol 1e-10)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("AP-Cloud vs PIC, free-space Poisson")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main(*sys.argv[1:])
