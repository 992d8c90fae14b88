"""Tests for lpjax.scene1d (case schema, problem building, runs, snapshots, restart)
and lpjax.plotting. Small particle counts: the whole file runs in seconds."""

import json
import textwrap

import numpy as np
import pytest

from lpjax import scene1d, scene_nd
from lpjax.config import ConfigError, load_config, validate
from lpjax.io import list_snapshots, read_snapshot
from lpjax.plotting import plot_profiles

CONFIGS = scene1d.CONFIG_DIR
CASE_FILES = sorted(p.name for p in CONFIGS.glob("*.yaml") if p.name != "defaults.yaml"
                    and not scene_nd.is_scene_nd(load_config(p)))  # 2D scenes: test_scene_nd.py
SMALL = ["scene.n=64", "output.progress=false", "output.plot=false"]


def sod(tmp_path, *overrides, **settings):
    return scene1d.load_case(CONFIGS / "sod.yaml", [*SMALL, *overrides],
                             {"output.dir": str(tmp_path), **settings})


def write(path, text):
    path.write_text(textwrap.dedent(text))
    return path


# ----------------------------------------------------------------------------- configs
def test_shipped_cases_are_there():
    assert {"sod.yaml", "toro-123.yaml", "toro-strong.yaml", "vacuum-expansion.yaml",
            "smooth-wave.yaml"} <= set(CASE_FILES)


@pytest.mark.parametrize("name", CASE_FILES)
def test_each_config_loads_validates_and_builds(name):
    cfg = scene1d.load_case(CONFIGS / name)
    assert cfg == scene1d.resolve(cfg)  # resolving is idempotent
    p = scene1d.build_problem(cfg)
    assert p.state.n == cfg["scene"]["n"]
    assert p.name == cfg["scene"]["name"] == name.removesuffix(".yaml")
    for q in ("x", "V", "u", "P", "m"):
        assert np.all(np.isfinite(np.asarray(getattr(p.state, q))))


def test_defaults_yaml_holds_every_numerics_and_output_default():
    d = load_config(CONFIGS / "defaults.yaml")
    assert set(d) == {"numerics", "output"}
    ref = validate({"scene": {"t_end": 1.0}}, scene1d.SCHEMA)
    for sec in ("numerics", "output"):
        assert d[sec] == ref[sec]  # every key, at the schema's default


def test_sod_case_values():
    s = scene1d.load_case(CONFIGS / "sod.yaml")["scene"]
    assert (s["left"], s["right"], s["gamma"], s["n"], s["t_end"], s["boundary"]) == (
        [1.0, 0.0, 1.0], [0.125, 0.0, 0.1], 1.4, 400, 0.2, ["wall", "wall"])


# ----------------------------------------------------------------------------- schema
def test_kind_specific_keys_are_not_required_elsewhere(tmp_path):
    wave = scene1d.resolve({"scene": {"kind": "smooth-wave", "t_end": 0.1, "n": 32}})
    assert wave["scene"]["amplitude"] == 1e-3 and wave["scene"]["left"] is None
    assert wave["scene"]["boundary"] == ["periodic", "periodic"]
    col = scene1d.resolve({"scene": {"kind": "vacuum-column", "left": [1, 0, 1], "t_end": 0.1}})
    assert col["scene"]["boundary"] == ["wall", "vacuum"] and col["scene"]["domain"] == [0, 0.5]
    rie = scene1d.resolve({"scene": {"left": [1, 0, 1], "right": [1, 0, 1], "t_end": 0.1}})
    assert rie["scene"]["x0"] == 0.5 and rie["scene"]["amplitude"] is None


@pytest.mark.parametrize("scene, match", [
    ({"kind": "riemann", "right": [1, 0, 1]}, "'scene.left'"),
    ({"kind": "vacuum-column"}, "'scene.left'"),
    ({"kind": "riemann", "left": [1, 0, 1], "right": [1, 0, 1], "amplitude": 0.1},
     "scene.amplitude is not used by scene.kind 'riemann'"),
    ({"kind": "smooth-wave", "left": [1, 0, 1]}, "scene.left is not used"),
    ({"kind": "smooth-wave", "boundary": ["wall", "wall"]}, "scene.boundary"),
    ({"kind": "riemann", "left": [1, 0], "right": [1, 0, 1]}, r"scene.left must be a list \[rho"),
    ({"kind": "riemann", "left": [1, 0, 1], "right": [1, 0, 0]}, "scene.right: pressure"),
    ({"kind": "riemann", "left": [1, 0, 1], "right": [1, 0, 1], "x0": 2.0}, "scene.x0"),
    ({"kind": "riemann", "left": [1, 0, 1], "right": [1, 0, 1], "domain": [1, 0]},
     "scene.domain"),
    ({"kind": "riemann", "left": [1, 0, 1], "right": [1, 0, 1], "boundary": ["wall", "x"]},
     "unknown right boundary 'x'"),
    ({"kind": "smooth-wave", "amplitude": 0.7}, "scene.amplitude"),
])
def test_bad_scene_is_rejected_naming_the_key(scene, match):
    with pytest.raises(ConfigError, match=match):
        scene1d.resolve({"scene": {"t_end": 0.1, **scene}})


def test_missing_t_end_and_unknown_key_in_a_file(tmp_path):
    f = write(tmp_path / "c.yaml", f"""
        extends: {CONFIGS / 'defaults.yaml'}
        scene: {{kind: smooth-wave, n: 32}}
        """)
    with pytest.raises(ConfigError, match="missing required config key 'scene.t_end'"):
        scene1d.load_case(f)
    with pytest.raises(ConfigError, match=r"'numerics.cf'.*valid keys under 'numerics': "
                                          r"cfl, chunk, limiter, method, order, precision, scheme, sph"):
        scene1d.load_case(f, ["scene.t_end=1", "numerics.cf=0.3"])


# ----------------------------------------------------------------------------- exact
def test_exact_solution_interval():
    cfg = scene1d.load_case(CONFIGS / "sod.yaml")
    p = scene1d.build_problem(cfg)
    fn, (lo, hi), _ = scene1d.exact_solution(cfg, p, 0.2)
    assert (lo, hi) == (-np.inf, np.inf)
    rho, u, P = fn(np.array([0.1, 0.9]))
    np.testing.assert_allclose(rho, [1.0, 0.125])
    # toro-123 between walls: the shocks reflected at the walls meet the fans before 0.15
    walls = scene1d.load_case(CONFIGS / "toro-123.yaml", ["scene.boundary=[wall,wall]"])
    fn, interval, why = scene1d.exact_solution(walls, scene1d.build_problem(walls), 0.15)
    assert fn is None and "wall" in why
    # a vacuum end: exact only right of the end's rarefaction head, x > a + (u + c) t
    vac = scene1d.load_case(CONFIGS / "toro-123.yaml", ["scene.boundary=[vacuum,vacuum]"])
    fn, (lo, hi), _ = scene1d.exact_solution(vac, scene1d.build_problem(vac), 0.15)
    c = np.sqrt(1.4 * 0.4)
    np.testing.assert_allclose([lo, hi], [(-2 + c) * 0.15, 1 + (2 - c) * 0.15])


# ----------------------------------------------------------------------------- runs
def test_snapshots_match_result(tmp_path, capsys):
    cfg = sod(tmp_path, "output.snapshots=2")
    res, run_dir = scene1d.run_case(cfg)
    out = capsys.readouterr().out.strip().splitlines()
    h = json.loads(out[-1])
    assert h["case"] == "sod" and h["n"] == 64 and h["steps"] == res.steps
    assert h["l1_rho"] < 0.03 and abs(h["mass_rel_change"]) < 1e-14
    assert json.loads((run_dir / "summary.json").read_text())["l1_rho"] == h["l1_rho"]
    assert any(line.startswith("L1 density error") for line in out)

    snaps = list_snapshots(run_dir)
    assert [p.name for p in snaps] == ["snap_00000.h5", "snap_00001.h5", "snap_00002.h5"]
    assert (run_dir / "particles.xdmf").is_file() and (run_dir / "config.yaml").is_file()
    assert not (run_dir / "profiles.png").exists()  # output.plot=false
    first, mid, last = (read_snapshot(p) for p in snaps)
    assert [first.time, mid.time, last.time] == [0.0, 0.1, 0.2]
    assert first.step == 0 and last.step == res.steps and 0 < mid.step < res.steps
    assert set(last.fields) == {"x", "rho", "V", "u", "P", "m", "e"}
    for q in ("x", "rho", "u", "P", "m"):
        np.testing.assert_array_equal(last.fields[q], getattr(res, q))
    np.testing.assert_array_equal(last.fields["V"], np.asarray(res.state.V))
    np.testing.assert_allclose(last.fields["e"], last.fields["P"] * last.fields["V"] / 0.4,
                               rtol=1e-14)
    p0 = scene1d.build_problem(cfg)
    np.testing.assert_array_equal(first.fields["x"], np.asarray(p0.state.x))
    assert last.config == cfg and last.attrs["case"] == "sod" and last.attrs["index"] == 2
    assert scene1d.resolve(load_config(run_dir / "config.yaml")) == cfg


def test_restart_reproduces_straight_run(tmp_path, capsys):
    cfg = sod(tmp_path, "output.snapshots=4")
    straight, d1 = scene1d.run_case(cfg)
    mid = d1 / "snap_00002.h5"
    assert read_snapshot(mid).time == 0.1
    again, d2 = scene1d.run_case(cfg, restart=mid)
    assert d2 != d1 and "restart" in d2.name
    assert [p.name for p in list_snapshots(d2)] == [f"snap_0000{i}.h5" for i in (2, 3, 4)]
    assert again.t == straight.t and again.steps == straight.steps
    for q in ("x", "V", "u", "P", "m"):
        np.testing.assert_allclose(np.asarray(getattr(again.state, q)),
                                   np.asarray(getattr(straight.state, q)), rtol=0, atol=1e-12)
    for i in (3, 4):  # the later snapshots coincide too
        a, b = read_snapshot(d1 / f"snap_0000{i}.h5"), read_snapshot(d2 / f"snap_0000{i}.h5")
        assert (a.time, a.step) == (b.time, b.step)
        np.testing.assert_allclose(a.fields["P"], b.fields["P"], rtol=0, atol=1e-12)
    h = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert h["restart_from"] == str(mid.resolve())


def test_restart_checks(tmp_path, capsys):
    cfg = sod(tmp_path, "output.snapshots=1", "scene.t_end=0.05")
    _, d = scene1d.run_case(cfg)
    with pytest.raises(ValueError, match="not before scene.t_end"):
        scene1d.run_case(cfg, restart=d / "snap_00001.h5")
    with pytest.raises(ValueError, match="n = 32 particles"):
        scene1d.run_case(sod(tmp_path, "scene.n=32", "scene.t_end=0.05"),
                         restart=d / "snap_00000.h5")
    (tmp_path / "junk.h5").write_text("not hdf5")
    with pytest.raises(ValueError, match="HDF5"):
        scene1d.run_case(cfg, restart=tmp_path / "junk.h5")
    with pytest.raises(FileNotFoundError):
        scene1d.run_case(cfg, restart=tmp_path / "missing.h5")


def test_named_run_dir_is_not_overwritten(tmp_path, capsys):
    cfg = sod(tmp_path, "output.snapshots=1", "scene.t_end=0.02", "output.name=mine")
    _, d = scene1d.run_case(cfg)
    assert d == tmp_path / "mine"
    with pytest.raises(ValueError, match="already holds snapshots"):
        scene1d.run_case(cfg)


@pytest.mark.parametrize("case, overrides, l1_max", [
    ("vacuum-expansion.yaml", ["scene.n=32", "scene.t_end=0.02"], 0.05),
    ("smooth-wave.yaml", ["scene.n=32", "scene.t_end=0.05", "numerics.precision=float32"], 1e-5),
])
def test_other_kinds_run_with_exact_solution_and_plot(tmp_path, capsys, case, overrides, l1_max):
    cfg = scene1d.load_case(CONFIGS / case, [*overrides, "output.progress=false",
                                             "output.snapshots=1"], {"output.dir": str(tmp_path)})
    res, d = scene1d.run_case(cfg)
    h = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert h["l1_rho"] is not None and h["l1_rho"] < l1_max
    assert (d / "profiles.png").stat().st_size > 1000
    if "float32" in overrides:
        assert read_snapshot(d / "snap_00001.h5").fields["x"].dtype == np.float32


# ----------------------------------------------------------------------------- plotting
def test_plot_profiles(tmp_path):
    x = np.linspace(0, 1, 20)
    out = plot_profiles(x, {"rho": x, "u": -x}, {"x": np.linspace(0, 1, 5), "rho": np.ones(5)},
                        tmp_path / "sub" / "p.png", "t")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    plot_profiles(x, {"P": x}, None, tmp_path / "q.png", "")
    with pytest.raises(ValueError, match="shape"):
        plot_profiles(x, {"rho": x[:3]}, None, tmp_path / "r.png", "")
