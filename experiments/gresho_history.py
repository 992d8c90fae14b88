"""Gresho vortex: the L1 error of v_phi against time at several resolutions, and where it sits.

Runs ``solver_nd.run(problems_nd.gresho_vortex(n), t_end, output_times=...)`` with the
default scheme (options by ``--opt key=value``) and records, at every output time, the L1
error of v_phi over the particles (``verify_nd.gresho_error``, PyClaw's norm), the same
split over the core (r < 0.2, solid rotation), the ring (0.2 < r < 0.4, the shear) and
the outside (r > 0.4, at rest), the density's scatter (exact 1 everywhere), the mean
|u_r| (exact 0) and the angular momentum against its start. The orders between
resolutions at each time say whether the error converges early and stalls later.

    python experiments/gresho_history.py [--ns 32 64 128] [--times 0.05 0.1 0.25 0.5 1]
        [--opt key=value ...] [--P0 P] [--tag T] [--plot-n N]

Writes experiments/results/gresho_history{tag}.json.
"""
import argparse
import json
import os
import platform
import time

import numpy as np

import lpjax
from lpjax import exact_nd, problems_nd, solver_nd, verify_nd
from lpjax.config import parse_override

ANNULI = {"core": (0.0, 0.2), "ring": (0.2, 0.4), "outside": (0.4, 2.0)}


def snapshot(state, t, steps, L0, frames=None):
    r, vphi = verify_nd.gresho_vphi(state)
    err = np.abs(vphi - exact_nd.gresho_state(r)[0])
    d = np.asarray(state.x, float) - 0.5
    u = np.asarray(state.u, float)
    ur = (u[:, 0] * d[:, 0] + u[:, 1] * d[:, 1]) / np.where(r > 0, r, 1.0)
    rho = np.asarray(state.rho, float)
    if frames is not None:
        frames.append((t, np.asarray(state.x, float) % 1.0, rho))
    out = {"t": t, "steps": steps, "l1": float(err.mean()),
           "rho_std": float(rho.std()), "rho_mean_abs_dev": float(np.mean(np.abs(rho - 1.0))),
           "ur_mean_abs": float(np.mean(np.abs(ur))),
           "angular_momentum_rel": verify_nd.gresho_angular_momentum(state) / L0 - 1.0}
    for name, (lo, hi) in ANNULI.items():
        sel = (r >= lo) & (r < hi)
        # each annulus' share of the whole L1 sum (mean over all particles)
        out[f"l1_{name}"] = float(err[sel].sum() / len(err))
    return out


def plot(frames, n, path, scale=0.02):
    """1/V - 1 (the density's deviation; exact 0) over the particles at each output time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(1, len(frames), figsize=(4.2 * len(frames), 4.4), squeeze=False)
    for ax, (t, x, rho) in zip(axs[0], frames):
        sc = ax.scatter(x[:, 0], x[:, 1], c=rho - 1.0, s=0.5, cmap="RdBu", vmin=-scale, vmax=scale)
        ax.set_title(f"{n}^2, t = {t:.3g}: std {rho.std():.1e}", fontsize=9)
        ax.set_aspect(1)
        ax.set_xticks([]), ax.set_yticks([])
    fig.colorbar(sc, ax=axs[0].tolist(), shrink=0.8, label="1/V - 1")
    fig.savefig(path, dpi=80)
    print("wrote", path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ns", type=int, nargs="+", default=[32, 64, 128])
    ap.add_argument("--times", type=float, nargs="+", default=[0.05, 0.1, 0.25, 0.5, 1.0])
    ap.add_argument("--opt", nargs="*", default=[], help="solver_nd.run options, key=value")
    ap.add_argument("--P0", type=float, default=5.0, help="the background pressure (5: Liska & Wendroff's)")
    ap.add_argument("--tag", default="")
    ap.add_argument("--plot-n", type=int, default=None,
                    help="at this n, plot 1/V - 1 at every output time (gresho_history{tag}_n{N}.png)")
    a = ap.parse_args()
    lpjax.set_precision("float64")
    opts = dict(parse_override(kv) for kv in a.opt)  # values read as YAML, as a scene's overrides
    rows = []
    for n in a.ns:
        prob = problems_nd.gresho_vortex(n, P0=a.P0)
        L0 = verify_nd.gresho_angular_momentum(prob.state)
        frames = [] if n == a.plot_n else None
        t0 = time.time()
        res = solver_nd.run(prob, max(a.times), output_times=a.times,
                            on_output=lambda s, t, k: snapshot(s, t, k, L0, frames), **opts)
        if frames:
            plot(frames, n, os.path.join(os.path.dirname(__file__), "results", f"gresho_history{a.tag}_n{n}.png"))
        snaps = res.snapshots
        rows.append({"n": n, "wall_s": time.time() - t0, "history": snaps})
        print(n, " ".join(f"t={s['t']:.3g}: l1 {s['l1']:.4g} rho_std {s['rho_std']:.3g}" for s in snaps), flush=True)
    orders = []
    for i, t in enumerate(sorted(a.times)):
        e = [rw["history"][i]["l1"] for rw in rows]
        orders.append({"t": t, "l1": e, "orders": [float(np.log2(x / y)) for x, y in zip(e, e[1:])]})
    for o in orders:
        print(o, flush=True)
    out = {"command": "python experiments/gresho_history.py " + " ".join(
               [f"--ns {' '.join(map(str, a.ns))}", f"--times {' '.join(map(str, a.times))}"]
               + ([f"--opt {' '.join(a.opt)}"] if a.opt else []) + ([f"--tag {a.tag}"] if a.tag else [])
               + ([f"--plot-n {a.plot_n}"] if a.plot_n else []) + ([f"--P0 {a.P0:g}"] if a.P0 != 5.0 else [])),
           "options": opts, "gamma": 5.0 / 3.0, "P0": a.P0,
           "norm": "mean over particles of |v_phi - v_phi,exact| (PyClaw's)",
           "machine": platform.processor() or platform.machine(), "date": time.strftime("%Y-%m-%d %H:%M"),
           "runs": rows, "orders": orders}
    path = os.path.join(os.path.dirname(__file__), "results", f"gresho_history{a.tag}.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    print("wrote", path)


if __name__ == "__main__":
    main()
