"""Time to build calibrate's row Jacobian, by jax.jacrev (a vmapped batch of pullbacks)
or by one jax.vjp pullback (docs/calibration.md, "Building the Jacobian").

    python experiments/jacobian_build.py rev
    python experiments/jacobian_build.py vjp

Run each in its own process (a second build in one process would find JAX's caches
warm). The scene is the test scene of tests/test_calibrate.py (n = 8, 0.3 ms). Prints the
tracing-and-lowering time and XLA's compile time of the one-output Jacobian.
"""
from __future__ import annotations

import sys
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import lpjax
from lpjax import calibrate
from lpjax.calibrate import PARAMETERS, _predict
from lpjax.scene_nd import load_case


def jac_rev(theta, arrays, plan, rho0, intensity, outputs):
    def f(th):
        y, status = _predict(arrays, plan, rho0, dict(zip(PARAMETERS, th)), intensity)
        y = y[jnp.asarray(outputs)]
        return y, (y, status)

    J, (y, status) = jax.jacrev(f, has_aux=True)(theta)
    return y, J, status


def main():
    how = sys.argv[1] if len(sys.argv) > 1 else "vjp"
    if how not in ("rev", "vjp"):
        raise SystemExit("usage: jacobian_build.py rev|vjp")
    lpjax.set_precision("float64")
    cfg = load_case("configs/powder-trough.yaml", ["scene.n=8", "scene.t_end=3e-4"])
    model = calibrate.SplashModel(cfg)
    truth = {"gruneisen": 1.2, "c0": 100.0}
    model.make_plan(truth, np.array([1e11, 2e11, 4e11]))
    args = calibrate._row_inputs(model, truth, 4e11)
    if how == "rev":
        fn, last = jac_rev, (0,)
    else:  # lpjax's: one vjp pullback, the cotangent an argument
        fn, last = calibrate._row_pullback, jnp.asarray([1.0, 0.0], args[0].dtype)
    t0 = time.perf_counter()
    lowered = eqx.filter_jit(fn, compiler_options=lpjax.compiler.options()).lower(*args, last)
    t1 = time.perf_counter()
    lowered.compile()
    t2 = time.perf_counter()
    print(f"{how}: trace and lower {t1 - t0:.1f} s, XLA compile {t2 - t1:.1f} s")


if __name__ == "__main__":
    main()
