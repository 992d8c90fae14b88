"""Bad input fails with a clear message; a run that goes bad stops and says where."""
import jax.numpy as jnp
import numpy as np
import pytest

import lpjax
from lpjax.state import Particles

SOD_L, SOD_R = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)


@pytest.mark.parametrize("left,match", [((-1.0, 0, 1), "density must be > 0"),
                                        ((0.0, 0, 1), "density must be > 0"),
                                        ((1.0, 0, -1), "pressure must be > 0"),
                                        ((1.0, 0, 0.0), "pressure must be > 0"),
                                        ((np.nan, 0, 1), "density must be finite"),
                                        ((1.0, np.inf, 1), "velocity must be finite")])
def test_non_physical_states_are_refused(left, match):
    with pytest.raises(ValueError, match=match):
        lpjax.riemann_problem(left, SOD_R)


def test_bad_gamma_particle_count_and_geometry():
    with pytest.raises(ValueError, match="gamma must be finite and > 1"):
        lpjax.riemann_problem(SOD_L, SOD_R, gamma=1.0)
    with pytest.raises(ValueError, match="particle count n must be an integer >= 8"):
        lpjax.riemann_problem(SOD_L, SOD_R, n=3)
    with pytest.raises(ValueError, match="x0=1.5 must lie inside"):
        lpjax.riemann_problem(SOD_L, SOD_R, x0=1.5)
    with pytest.raises(ValueError, match="unknown left boundary 'mirror'"):
        lpjax.riemann_problem(SOD_L, SOD_R, boundary=("mirror", "wall"))
    with pytest.raises(ValueError, match="periodic at both ends"):
        lpjax.riemann_problem(SOD_L, SOD_R, boundary=("periodic", "wall"))
    with pytest.raises(ValueError, match="p_inf must be finite and >= 0"):
        lpjax.StiffenedGas(4.4, -1.0)


@pytest.mark.parametrize("kw,match", [(dict(t_end=0.0), "t_end must be finite and > 0"),
                                      (dict(t_end=-1.0), "t_end must be finite and > 0"),
                                      (dict(cfl=1.5), r"CFL must lie in \(0, 1\]"),
                                      (dict(cfl=0.0), r"CFL must lie in \(0, 1\]"),
                                      (dict(order=3), "order must be 1 or 2"),
                                      (dict(scheme="sph"), "scheme must be one of"),
                                      (dict(limiter="minmod"), "limiter must be one of")])
def test_bad_numerics_are_refused(kw, match):
    p = lpjax.riemann_problem(SOD_L, SOD_R, n=16)
    args = dict(t_end=0.1) | kw
    with pytest.raises(ValueError, match=match):
        lpjax.run(p, args.pop("t_end"), **args)


def test_non_finite_run_stops_naming_step_time_and_particle():
    p = lpjax.riemann_problem(SOD_L, SOD_R, n=32)
    s = p.state
    bad = Particles(s.x, s.V, s.u.at[7].set(jnp.nan), s.P, s.m)  # bypasses the builder checks
    with pytest.raises(lpjax.NonFiniteStateError, match=r"step 1, t = 0, particle \d+") as e:
        lpjax.run(p, 0.1, state=bad)
    assert e.value.step == 1 and e.value.particle in (6, 7, 8)


def test_unrecoverable_state_stops_with_the_particle():
    p = lpjax.riemann_problem(SOD_L, SOD_R, n=32)
    s = p.state
    bad = Particles(s.x, s.V, s.u, s.P.at[20].set(-0.5), s.m)  # negative pressure
    with pytest.raises(lpjax.NonPhysicalStateError, match="particle 20") as e:
        lpjax.run(p, 0.1, state=bad)
    assert e.value.step == 1


def test_precision_setting_is_validated():
    with pytest.raises(ValueError, match="precision must be one of float64, float32"):
        lpjax.set_precision("float16")
