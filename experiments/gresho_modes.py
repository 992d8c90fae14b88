"""The growing modes of the LP step around the Gresho vortex, against Rayleigh's criterion.

The Gresho vortex's ring 0.2 < r < 0.4 has a circulation r v_phi = 2 r - 5 r^2 that falls
outwards, so by Rayleigh's criterion it is centrifugally unstable: an axisymmetric
displacement grows at up to sqrt(-Phi), Phi(r) = r^-3 d(r v)^2/dr = 2 (2 - 5 r)(2 - 10 r) / r^2,
which peaks at 3.53 per unit time near r = 0.265 (short waves grow fastest, in the inviscid
limit at that rate). This script linearises two Strang steps of the default scheme
(parities 0 and 1, one dt) around the state at ``--t0`` and finds the largest eigenvalues
by Arnoldi iteration (scipy's ``eigs``) on central finite-difference Jacobian-vector
products (the step has custom VJPs, so forward mode is not available). Positions are
scaled by the spacing h, velocities by the sound speed c, V by 1 and P by c^2, so the
eigenvalues compare across the fields. Candidates are all particles within 4 spacings, taken
once (the linearisation holds the neighbour set).

    python experiments/gresho_modes.py [--n 16] [--t0 0.0] [--cfl 0.4] [--k 4] [--tol 1e-3]
        [--opt key=value ...] [--tag T]

Writes experiments/results/gresho_modes{tag}.json: |lambda| per two steps, the growth rate
ln|lambda| / (2 dt) per unit time, each mode's share in x, u, V, P and its mean radius.
"""
import argparse
import json
import os
import time

import jax
import jax.numpy as jnp
import numpy as np
from scipy.sparse.linalg import LinearOperator, eigs

import lpjax
from lpjax import problems_nd, solver_nd, sweep
from lpjax.config import parse_override
from lpjax.state import Particles


def rayleigh_rate(r):
    """sqrt(-Phi) where Phi < 0 (the ring), else 0: the inviscid short-wave growth rate."""
    r = np.asarray(r, float)
    phi = np.where((r > 0.2) & (r < 0.4), 2 * (2 - 5 * r) * (2 - 10 * r) / np.maximum(r, 1e-9) ** 2, 0.0)
    return np.sqrt(np.maximum(-phi, 0.0))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=16)
    ap.add_argument("--t0", type=float, default=0.0)
    ap.add_argument("--cfl", type=float, default=0.4)
    ap.add_argument("--k", type=int, default=4)
    ap.add_argument("--tol", type=float, default=1e-3)
    ap.add_argument("--opt", nargs="*", default=[], help="sweep.step options, key=value (closure, kappa, ...)")
    ap.add_argument("--tag", default="")
    a = ap.parse_args()
    lpjax.set_precision("float64")
    opts = dict(parse_override(kv) for kv in a.opt)  # values read as YAML, as a scene's overrides
    n = a.n
    prob = problems_nd.gresho_vortex(n)
    st = solver_nd.run(prob, a.t0).state if a.t0 > 0 else prob.state
    N, eos, m, box = st.x.shape[0], prob.eos, st.m, (1.0, 1.0)
    x = np.asarray(st.x)
    d = x[:, None, :] - x[None, :, :]
    d -= np.round(d)
    near = np.hypot(d[..., 0], d[..., 1]) < 4.0 / n
    cand = np.full((N, near.sum(1).max()), N, np.int32)
    for i in range(N):
        js = np.flatnonzero(near[i])
        cand[i, :len(js)] = js
    cand = jnp.asarray(cand)
    K = 40
    dt = a.cfl * float(jnp.min(sweep.dt_ratios(st, eos, sweep.step_pairs(st, cand, K, box), box)))
    h, c = 1.0 / n, float(jnp.max(eos.sound_speed(st.P, st.V)))
    sc = jnp.concatenate([jnp.full(2 * N, h), jnp.full(2 * N, c), jnp.ones(N), jnp.full(N, c * c)])

    def pack(s):
        return jnp.concatenate([s.x.ravel(), s.u.ravel(), s.V, s.P])

    def unpack(z):
        return Particles(z[:2 * N].reshape(N, 2), z[4 * N:5 * N], z[2 * N:4 * N].reshape(N, 2), z[5 * N:6 * N], m)

    def two_steps(z):
        s = unpack(z)
        for parity in (0, 1):
            s, _ = sweep.step(s, eos, cand, dt, parity, order=opts.get("order", 2),
                              limiter=opts.get("limiter", "extremum"), K=K, box=box, surfaces=False,
                              **{k: v for k, v in opts.items() if k not in ("order", "limiter")})
        return pack(s)

    z0, eps = pack(st), 1e-6
    jvp = jax.jit(lambda e: (two_steps(z0 + eps * sc * e) - two_steps(z0 - eps * sc * e)) / (2 * eps) / sc)
    count = [0]

    def matvec(v):
        count[0] += 1
        return np.asarray(jvp(jnp.asarray(np.real(v))))

    t0 = time.time()
    w, v = eigs(LinearOperator((6 * N, 6 * N), matvec=matvec, dtype=np.float64), k=a.k, which="LM", tol=a.tol,
                ncv=max(30, 2 * a.k + 1))
    order = np.argsort(-np.abs(w))
    r = np.hypot(x[:, 0] - 0.5, x[:, 1] - 0.5)
    modes = []
    for k in order:
        vv = np.abs(v[:, k])
        shares = [float(np.linalg.norm(vv[lo:hi])) for lo, hi in ((0, 2 * N), (2 * N, 4 * N), (4 * N, 5 * N), (5 * N, 6 * N))]
        amp = np.hypot(vv[0:2 * N:2], vv[1:2 * N:2]) ** 2
        modes.append({"abs_lambda": float(abs(w[k])), "arg_lambda": float(np.angle(w[k])),
                      "rate": float(np.log(abs(w[k])) / (2 * dt)), "shares_x_u_V_P": shares,
                      "mean_r": float(np.sum(amp * r) / np.sum(amp))})
    rr = np.linspace(0.2, 0.4, 2001)
    out = {"command": "python experiments/gresho_modes.py " + f"--n {n} --t0 {a.t0:g} --cfl {a.cfl:g} --k {a.k} --tol {a.tol:g}"
                      + (f" --opt {' '.join(a.opt)}" if a.opt else "") + (f" --tag {a.tag}" if a.tag else ""),
           "n": n, "t0": a.t0, "dt": dt, "options": opts, "matvecs": count[0], "wall_s": time.time() - t0,
           "rayleigh_max_rate": float(rayleigh_rate(rr).max()), "rayleigh_argmax_r": float(rr[np.argmax(rayleigh_rate(rr))]),
           "modes": modes, "date": time.strftime("%Y-%m-%d %H:%M")}
    for md in modes:
        print(f"|lambda| {md['abs_lambda']:.5f} rate {md['rate']:.2f} (Rayleigh max {out['rayleigh_max_rate']:.2f}) "
              f"shares x,u,V,P {np.round(md['shares_x_u_V_P'], 3)} mean r {md['mean_r']:.3f}", flush=True)
    path = os.path.join(os.path.dirname(__file__), "results", f"gresho_modes{a.tag}.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    print("wrote", path, f"({count[0]} matvecs, {out['wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
