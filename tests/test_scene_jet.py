"""The mercury jet scene (lpjax.scene_jet): its config, the physics its step is built
from, its symmetry, and the cavitation model's effect on the disruption velocity."""
import json

import numpy as np
import pytest

from lpjax import cli, scene_jet, scene_nd, solver_nd
from lpjax.config import ConfigError
from lpjax.scene1d import CONFIG_DIR


@pytest.mark.parametrize("name", ["mercury-jet.yaml", "mercury-jet-full.yaml"])
def test_shipped_jet_scenes_load_and_build_only_their_physics(name):
    cfg = scene_nd.load_case(CONFIG_DIR / name)
    assert cfg == scene_nd.resolve(cfg)
    p = scene_nd.build_problem(cfg)
    r = cfg["scene"]["radius"]
    assert p.walls is None and p.gravity is None and p.box is None and p.surfaces
    assert np.all(np.linalg.norm(np.asarray(p.state.x), axis=1) <= r)
    assert hasattr(p.eos, "cavitate")  # a liquid under tension: the cavitation model is in


@pytest.mark.parametrize("override, match", [
    ("scene.colour=red", "unknown config key 'scene.colour'"),
    ("gravity=9.81", "unknown config key 'gravity'"),  # the jet declares no gravity
    ("material.p_cavitation=1e5", "p_cavitation must be < 0"),
    ("material.p_cavitation=-5e9", "p_cavitation must be > -P_inf"),
    ("beam.sigma_y=0", "beam.sigma_y must be > 0"),
    ("scene.n=4", "scene.n must be >= 8"),
])
def test_bad_jet_scene_is_refused_naming_the_key(override, match):
    with pytest.raises(ConfigError, match=match):
        p = scene_nd.load_case(CONFIG_DIR / "mercury-jet.yaml", [override])
        scene_nd.build_problem(p)


def _run(t_end, **material):
    over = ["scene.n=12"] + [f"material.{k}={v}" for k, v in material.items()]
    prob = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "mercury-jet.yaml", over))
    return solver_nd.run(prob, t_end)


def test_disruption_is_symmetric_and_faster_across_the_narrow_beam_axis():
    """A centred beam on a lattice symmetric in x and y: the disruption velocities in +x and
    -x (and +y, -y) agree to round-off; with sigma_y < sigma_x the pressure gradient, and
    so the disruption, is larger along y. Mass is exact."""
    res = _run(1e-5)
    d = scene_jet.disruption(res.state)
    assert abs(d["v_x+"] - d["v_x-"]) < 1e-9 * d["v_x"]
    assert abs(d["v_y+"] - d["v_y-"]) < 1e-9 * d["v_y"]
    assert d["v_y"] > 1.1 * d["v_x"] > 0
    assert res.conservation["mass_rel_change"] == 0.0


def test_cavitation_lets_the_outer_layer_fly_off():
    """The interface half of the cavitation model (P* floored at p_cavitation): with
    mercury's -0.1 MPa the surface layer separates and keeps its velocity from 10 to
    40 us; a liquid that could hold -1.5 GPa pulls it back (the velocity drops)."""
    v = {}
    for pc in (-1e5, -1.5e9):
        a = scene_jet.disruption(_run(1e-5, p_cavitation=pc).state)["v_y"]
        b = scene_jet.disruption(_run(4e-5, p_cavitation=pc).state)["v_y"]
        v[pc] = b / a
    assert v[-1e5] > 0.95, v
    assert v[-1.5e9] < 0.9, v


def test_cli_runs_the_jet_scene(tmp_path, capsys):
    rc = cli.main(["run", "mercury-jet", "scene.n=8", "--t-end", "2e-6", "--output-dir", str(tmp_path),
                   "--no-progress", "output.snapshots=2"])
    assert rc == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    h = json.loads(line)
    assert h["kind"] == "mercury-jet" and h["v_x"] > 0 and h["v_y"] > 0
    run_dir = next(tmp_path.iterdir())
    for f in ("disruption.png", "summary.json", "particles.xdmf", "frame_00000.png"):
        assert (run_dir / f).exists(), f


def test_pulse_with_a_length_is_counted_in_the_energy_and_softens_the_rise():
    """beam.pulse_length: the rise is delivered over tau (solver_nd.Pulse) instead of being
    in the initial pressure. The internal energy it adds is the run's energy input: a liquid
    that holds its tension (no released tension, which adds energy) then conserves energy
    to round-off once the input is counted. With mercury's cavitation, a 2 us pulse
    (longer than the beam's acoustic time sigma_y / c = 0.55 us) lets the heated core
    relieve while it is heated: at 4 us v_y is 11.4 m/s against 14.5 after the
    instantaneous pulse (n = 16; docs/applications.md)."""
    over = ["scene.n=16"]
    base = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "mercury-jet.yaml", over))
    prob = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "mercury-jet.yaml",
                                                     over + ["beam.pulse_length=2e-6"]))
    assert base.pulse is None and prob.pulse is not None
    assert np.all(np.asarray(prob.state.P) == 0.0)  # nothing deposited before the pulse starts
    np.testing.assert_array_equal(np.asarray(prob.pulse.dP), np.asarray(base.state.P))
    v = scene_jet.disruption(solver_nd.run(prob, 4e-6).state)["v_y"]
    v0 = scene_jet.disruption(solver_nd.run(base, 4e-6).state)["v_y"]
    assert 0.6 * v0 < v < 0.9 * v0
    tense = scene_nd.build_problem(scene_nd.load_case(
        CONFIG_DIR / "mercury-jet.yaml", over + ["beam.pulse_length=2e-6", "material.p_cavitation=-1.5e9"]))
    res = solver_nd.run(tense, 4e-6)
    c = res.conservation
    assert res.diagnostics["pulse_energy_in"] > 0
    assert abs(c["energy_rel_drift"]) < 1e-12 < abs(c["energy_rel_change"])


def test_bad_pulse_is_refused():
    with pytest.raises(ConfigError, match="beam.pulse_length must be >= 0"):
        scene_nd.load_case(CONFIG_DIR / "mercury-jet.yaml", ["beam.pulse_length=-1e-6"])
    with pytest.raises(ValueError, match="pulse length must be > 0"):
        solver_nd.Pulse(np.zeros(3), 0.0)
    from lpjax import adjoint
    prob = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "mercury-jet.yaml",
                                                     ["scene.n=8", "beam.pulse_length=2e-6"]))
    with pytest.raises(ValueError, match="pulse with a length"):
        adjoint.plan(prob, 1e-6)
