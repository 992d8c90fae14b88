"""The shape of the 2D Sedov front (docs/verification.md, "sedov: the front's shape"): the
same blast on the default lattice at three resolutions, on a jittered lattice, on lattices
turned by 5, 30 and 45 degrees, and with two other energy deposits, measured with
lpjax.verify_nd.sedov_measures (the verify case's numbers: the peak radius it is held to,
the half-height radius, the front per 15-degree sector, the particles thrown ahead, the
energy beyond the shock and, in the periodic box, the particles' volumes over the box's).

    python experiments/sedov_anisotropy.py            (about 8 minutes on this machine)
    python experiments/sedov_anisotropy.py --variants turned5-41 --tag _turned5

Writes experiments/results/sedov_anisotropy.json (rows merged by variant: a run replaces
the rows of the variants it ran) and sedov_anisotropy{TAG}.png (density coloured over the
particles of this run's variants, the self-similar shock drawn in).

Variants (order 2, CFL 0.4, t = 0.5, E = 1, gamma 1.4; lpjax.problems_nd.sedov unless said):
* lattice-41, lattice-61, lattice-81: the verify case's problem (its quick and default sizes,
  and finer);
* jitter-41: each particle moved by up to 5% of the spacing per axis (uniform, seed 0);
* turned5-41, turned30-41, turned45-41 (turnedA-n: by A degrees): the lattice turned, a
  disk of radius 1.15 in free space (its edge a free surface, cold gas at P0 = 1e-6), so
  no lattice line is along a sweep axis;
* centre-41: all the energy in the centre particle;
* gauss-41: the energy spread with a Gaussian of one spacing (cut at four);
* NAME@R: the variant NAME run with ``jump_ratio=R`` (lpjax.solver_nd.run; ``inf``: the
  closure leaves no particle out), for example ``turned45-41@inf``.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"
L, GAMMA, T_END = 1.2, 1.4, 0.5


def _deposit(r, h, how):
    if how == "centre":
        w = (r < 0.5 * h).astype(float)
    elif how == "gauss":
        w = np.exp(-0.5 * (r / h) ** 2) * (r < 4 * h)
    else:  # problems_nd.sedov's own weights
        w = np.clip(1 - r / (2.0 * h), 0, None) ** 2
    return 1e-6 + (GAMMA - 1) * w / w.sum() / h ** 2


def problem(name):
    name = name.split("@")[0]
    import equinox as eqx
    import jax.numpy as jnp

    from lpjax import problems_nd
    from lpjax.eos import PolytropicGas
    from lpjax.solver_nd import ProblemND

    kind, n = name.rsplit("-", 1)
    n = int(n)
    h = 2 * L / n
    if kind.startswith("turned"):
        k = np.arange(-n, n + 1) * h
        g = np.stack(np.meshgrid(k, k, indexing="ij"), -1).reshape(-1, 2)
        a = np.radians(float(kind[len("turned"):]))
        x = g @ np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]).T
        x = x[np.linalg.norm(x, axis=1) <= 1.15]
        eos = PolytropicGas(GAMMA)
        st = problems_nd.make_state(x + L, np.ones(len(x)), np.zeros_like(x),
                                    _deposit(np.linalg.norm(x, axis=1), h, "kernel"), h * h, "float64", eos)
        return ProblemND(st, eos, None, "sedov-turned", surfaces=True)
    prob = problems_nd.sedov(n)
    st = prob.state
    x = np.asarray(st.x)
    if kind == "jitter":
        x = x + 0.05 * h * np.random.default_rng(0).uniform(-1, 1, size=x.shape)
        st = eqx.tree_at(lambda s: s.x, st, jnp.asarray(x))
    if kind in ("centre", "gauss"):
        st = eqx.tree_at(lambda s: s.P, st, jnp.asarray(_deposit(np.linalg.norm(x - L, axis=1), h, kind)))
    return dataclasses.replace(prob, state=st)


def run(name):
    from lpjax import solver_nd, verify_nd
    from lpjax.errors import LPError

    prob = problem(name)
    base, _, ratio = name.partition("@")
    n = int(base.rsplit("-", 1)[1])
    opts = {"jump_ratio": float(ratio)} if ratio else {}
    t0 = time.perf_counter()
    try:
        res = solver_nd.run(prob, T_END, **opts)
    except LPError as e:  # a stop (non-physical or non-finite state) is a result here
        return {"variant": name, "outcome": f"stopped: {type(e).__name__}: {e}",
                "wall_s": time.perf_counter() - t0}, None
    m = verify_nd.sedov_measures(res.state, T_END, 2, spacing=2 * L / n,
                                 box_volume=float(np.prod(prob.box)) if prob.box else None)
    fr = np.array([np.nan if f is None else f for f in m["front_by_sector"]])
    axes = [0, 6, 12, 18]
    m["front_on_axes"] = float(np.nanmean(fr[axes]))
    m["front_elsewhere_median"] = float(np.nanmedian(np.delete(fr, axes)))
    return {"variant": name, "outcome": "ok", "particles": int(prob.state.n), "steps": res.steps,
            "wall_s": time.perf_counter() - t0, "energy_rel_drift": res.conservation["energy_rel_drift"],
            **m}, res.state


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="*",
                    default=["lattice-41", "lattice-61", "lattice-81", "jitter-41", "turned5-41", "turned30-41",
                             "turned45-41", "centre-41", "gauss-41"])
    ap.add_argument("--tag", default="", help="suffix of the PNG's name")
    a = ap.parse_args(argv)
    import lpjax
    lpjax.set_precision("float64")
    rows, states = [], {}
    for name in a.variants:
        row, st = run(name)
        rows.append(row)
        if st is not None:
            states[name] = (np.asarray(st.x) - L, np.asarray(st.rho))
        if row["outcome"] == "ok":
            print(f"{name}: peak {row['rel_error']:+.3f}, half height {row['rel_error_half_height']:+.3f}, "
                  f"front on the axes {row['front_on_axes']:.3f} R, elsewhere {row['front_elsewhere_median']:.3f} R, "
                  f"thrown ahead {row['thrown_ahead']}, energy beyond 1.05 R {row['energy_share_beyond']:.3f}, "
                  f"volume / box {row.get('volume_over_box', float('nan')):.2f}, peak rho {row['peak_density']:.2f}, "
                  f"{row['steps']} steps, {row['wall_s']:.0f} s", flush=True)
        else:
            print(f"{name}: {row['outcome']}", flush=True)
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / "sedov_anisotropy.json"
    old = json.loads(path.read_text())["rows"] if path.exists() else []
    ran = {r["variant"] for r in rows}
    for r in rows:
        r["date"] = time.strftime("%Y-%m-%d")
    merged = [r for r in old if r["variant"] not in ran] + rows
    path.write_text(json.dumps({"command": "python experiments/sedov_anisotropy.py [--variants ...]",
                                "rows": merged}, indent=1))
    if states:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from lpjax.exact_nd import sedov_shock_radius
        R = float(sedov_shock_radius(T_END, 1.0, 1.0, GAMMA, 2))
        fig, axs = plt.subplots(1, len(states), figsize=(3.2 * len(states), 3.4), squeeze=False)
        for ax, (name, (x, rho)) in zip(axs[0], states.items()):
            ax.scatter(x[:, 0], x[:, 1], c=rho, s=1, vmin=0, vmax=4)
            ax.add_patch(plt.Circle((0, 0), R, fill=False, color="r", lw=0.8))
            ax.set_xlim(-1.2, 1.2)
            ax.set_ylim(-1.2, 1.2)
            ax.set_aspect("equal")
            ax.set_title(name, fontsize=9)
        fig.tight_layout()
        fig.savefig(RESULTS / f"sedov_anisotropy{a.tag}.png", dpi=90)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
