"""Tests for the lpjax command line (lpjax.cli.main, in process; one real subprocess)."""

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest

from lpjax import scene1d
from lpjax.cli import main
from lpjax.config import load_config
from lpjax.io import list_snapshots, read_snapshot

SOD = str(scene1d.CONFIG_DIR / "sod.yaml")


def run_cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def only_dir(parent):
    dirs = [p for p in parent.iterdir() if p.is_dir()]
    assert len(dirs) == 1, dirs
    return dirs[0]


def test_run_sod_writes_everything(tmp_path, capsys):
    rc, out, err = run_cli(capsys, "run", SOD, "scene.n=64", "output.snapshots=2",
                           "--output-dir", tmp_path, "--no-progress")
    assert rc == 0, err
    h = json.loads(out.strip().splitlines()[-1])
    assert h["case"] == "sod" and h["n"] == 64 and h["t"] == 0.2
    assert set(h) >= {"case", "n", "t", "l1_rho", "mass_rel_change", "energy_rel_change",
                      "steps", "wall_time_s"}
    assert 0 < h["l1_rho"] < 0.03
    assert abs(h["mass_rel_change"]) < 1e-14 and abs(h["energy_rel_change"]) < 1e-12
    d = only_dir(tmp_path)
    assert d.name.startswith("sod-") and h["run_dir"] == str(d)
    for f in ("config.yaml", "particles.xdmf", "profiles.png", "summary.json"):
        assert (d / f).is_file(), f
    assert (d / "profiles.png").read_bytes()[:4] == b"\x89PNG"
    assert [p.name for p in list_snapshots(d)] == [f"snap_0000{i}.h5" for i in range(3)]
    with h5py.File(d / "snap_00002.h5") as f:  # readable with plain h5py
        assert f.attrs["time"] == 0.2 and f.attrs["step"] == h["steps"]
        assert f["rho"].shape == (64,)
    cfg = scene1d.resolve(load_config(d / "config.yaml"))
    assert cfg["scene"]["n"] == 64 and cfg["output"]["snapshots"] == 2
    assert cfg["output"]["dir"] == str(tmp_path) and cfg["output"]["progress"] is False
    assert "snap_00002.h5" in (d / "particles.xdmf").read_text()


def test_run_by_name_with_t_end_then_restart_from_stored_config(tmp_path, capsys):
    rc, out, err = run_cli(capsys, "run", "sod", "scene.n=64", "--t-end", "0.1",
                           "--output-dir", tmp_path, "output.snapshots=2",  # after the flags
                           "--no-progress", "output.plot=false")
    assert rc == 0, err
    first = json.loads(out.strip().splitlines()[-1])
    assert first["t"] == 0.1
    d1 = only_dir(tmp_path)
    # no CONFIG: the case stored in the snapshot is used, with overrides on top
    rc, out, err = run_cli(capsys, "run", "--restart", d1 / "snap_00001.h5", "output.plot=false",
                           "--output-dir", tmp_path / "r")
    assert rc == 0, err
    again = json.loads(out.strip().splitlines()[-1])
    assert again["t"] == 0.1 and again["steps"] == first["steps"]
    d2 = only_dir(tmp_path / "r")
    a, b = read_snapshot(d1 / "snap_00002.h5"), read_snapshot(d2 / "snap_00002.h5")
    np.testing.assert_allclose(a.fields["rho"], b.fields["rho"], rtol=0, atol=1e-12)


def test_run_sod_with_the_sph_baseline(tmp_path, capsys):
    """numerics.method=sph runs the same case with lpjax.sph (equal-mass particles, M4,
    the symmetric form, Monaghan's viscosity): the same outputs, an L1 density error of
    a first-order-accurate method at n = 100 (docs/sph.md: 1.5e-2 at 100 particles), and
    energy conserved to the integrator's error. A restart is refused (SPH starts from the
    scene's state)."""
    args = ("run", SOD, "numerics.method=sph", "scene.n=100", "scene.layout=equal-mass", "output.snapshots=1",
            "numerics.cfl=0.3", "--output-dir", tmp_path, "--no-progress")
    rc, out, err = run_cli(capsys, *args)
    assert rc == 0, err
    h = json.loads(out.strip().splitlines()[-1])
    assert h["method"] == "sph" and h["t"] == 0.2
    assert 0 < h["l1_rho"] < 0.02
    assert abs(h["mass_rel_change"]) < 1e-14 and abs(h["energy_rel_change"]) < 1e-3
    d = only_dir(tmp_path)
    assert [p.name for p in list_snapshots(d)] == ["snap_00000.h5", "snap_00001.h5"]
    assert read_snapshot(d / "snap_00001.h5").time == 0.2
    rc, out, err = run_cli(capsys, "run", "--restart", d / "snap_00000.h5", "numerics.method=sph",
                           "--output-dir", tmp_path / "r")
    assert rc == 2 and "restart is for LP runs" in err
    rc, out, err = run_cli(capsys, "run", SOD, "numerics.method=sph", "numerics.sph.kernel=gauss",
                           "--output-dir", tmp_path / "bad")
    assert rc == 2 and "numerics.sph.kernel" in err


def test_unknown_key_fails_naming_key_and_valid_keys(tmp_path, capsys):
    rc, out, err = run_cli(capsys, "run", SOD, "numerics.cfll=0.3", "--output-dir", tmp_path)
    assert rc == 2
    assert err.startswith("lpjax: error: ") and "Traceback" not in err
    assert "'numerics.cfll'" in err
    assert "cfl, chunk, limiter, method, order, precision, scheme, sph" in err
    assert not any(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize("args, names", [
    (["scene.left=[-1,0,1]"], ["scene.left", "density"]),
    (["scene.gamma=1.0"], ["scene.gamma"]),
    (["numerics.cfl=1.5"], ["numerics.cfl", "CFL"]),
    (["scene.t_end=-1"], ["scene.t_end"]),
    (["--t-end", "-1"], ["scene.t_end"]),
    (["scene.n=3"], ["scene.n", "particle count"]),
    (["scene.n=64.5"], ["scene.n"]),
    (["output.snapshots=0"], ["output.snapshots"]),
    (["numerics.order=3"], ["numerics.order", "valid choices: 2, 1"]),
    (["scene.kind=smooth-wave"], ["scene.left is not used"]),
])
def test_bad_input_fails_with_clear_message(tmp_path, capsys, args, names):
    rc, out, err = run_cli(capsys, "run", SOD, *args, "--output-dir", tmp_path)
    assert rc == 2, err
    assert err.startswith("lpjax: error: ") and "Traceback" not in err
    for name in names:
        assert name in err


@pytest.mark.parametrize("argv, match", [
    (["run", "no-such-case"], "config file not found"),
    (["run"], "needs a CONFIG"),
    (["run", "--restart", "missing.h5"], "missing.h5"),
    (["run", SOD, "notanoverride"], "malformed override"),
])
def test_usage_errors(tmp_path, capsys, monkeypatch, argv, match):
    monkeypatch.chdir(tmp_path)
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 2 and match in err and "Traceback" not in err


def test_unknown_flag_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", SOD, "--no-progress", "--bogus"])
    assert exc.value.code == 2 and "--bogus" in capsys.readouterr().err


def test_exit_status_in_a_real_process(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "lpjax.cli", "run", SOD, "scene.gamma=1.0",
                           "--output-dir", str(tmp_path)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("lpjax: error: scene.gamma")
    assert "Traceback" not in proc.stderr


def test_list(capsys):
    rc, out, err = run_cli(capsys, "list")
    assert rc == 0
    for name in ("defaults.yaml", "sod.yaml", "toro-123.yaml", "toro-strong.yaml",
                 "vacuum-expansion.yaml", "smooth-wave.yaml"):
        assert name in out
    assert "riemann" in out and "vacuum-column" in out


def test_verify_unknown_name_lists_valid_ones(tmp_path, capsys):
    rc, out, err = run_cli(capsys, "verify", "nope", "--output-dir", tmp_path)
    assert rc == 2 and err.startswith("lpjax: error: ")
    try:
        from lpjax import verify
    except ImportError:
        pytest.skip("lpjax.verify not available")
    for name in verify.CASES:
        assert name in err


def test_verify_calls_run_case(tmp_path, capsys, monkeypatch):
    try:
        from lpjax import verify
    except ImportError:
        pytest.skip("lpjax.verify not available")
    calls = []
    monkeypatch.setattr(verify, "CASES", {"fake": None})
    monkeypatch.setattr(verify, "run_case", lambda name, output_dir, quick, options: calls.append(
        (name, output_dir, quick, options)) or {"passed": True})
    assert run_cli(capsys, "verify", "fake", "--output-dir", tmp_path, "--quick")[0] == 0
    assert run_cli(capsys, "verify", "fake", "--shock-volume", "3")[0] == 0
    assert run_cli(capsys, "verify", "fake", "--pair-radius", "max")[0] == 0
    assert run_cli(capsys, "verify", "fake", "--pair-radius", "2.5")[0] == 0
    assert calls == [("fake", str(tmp_path), True, {}), ("fake", "runs/verify", False, {"shock_volume": 3.0}),
                     ("fake", "runs/verify", False, {"pair_radius": "max"}),
                     ("fake", "runs/verify", False, {"pair_radius": 2.5})]
    for bad in ("mean", "0.5"):  # argparse: neither a rule nor a cap >= 1
        with pytest.raises(SystemExit):
            run_cli(capsys, "verify", "fake", "--pair-radius", bad)
        assert f"must be 'min', 'max' or a number C >= 1; got {bad!r}" in capsys.readouterr().err
    monkeypatch.setattr(verify, "run_case", lambda name, output_dir, quick, options: {"passed": False})
    assert run_cli(capsys, "verify", "fake")[0] == 1


def test_verify_passes_solver_options_to_the_2d_cases_only(tmp_path, capsys, monkeypatch):
    """--shock-volume reaches the 2D/3D case's solver_nd.run options and is recorded in its
    JSON; a case that runs no 2D/3D solver refuses it before running, naming the cases that
    take it; a ratio that is not one is refused by the solver's check."""
    from lpjax import verify

    calls = []

    def fake_noh(out=None, **kw):
        calls.append(kw)
        return {"case": "noh", "passed": True}

    monkeypatch.setitem(verify.CASES, "noh", fake_noh)
    assert run_cli(capsys, "verify", "noh", "--quick", "--shock-volume", "3", "--output-dir", tmp_path)[0] == 0
    assert calls == [dict(n=24, shock_volume=3.0)]
    import json
    assert json.loads((tmp_path / "noh.json").read_text())["solver_options"] == {"shock_volume": 3.0}
    rc, _, err = run_cli(capsys, "verify", "sod", "--shock-volume", "3", "--output-dir", tmp_path)
    assert rc == 2 and "'sod' takes no solver options" in err and "noh" in err
    rc, _, err = run_cli(capsys, "verify", "sod-2d", "--quick", "--shock-volume", "1", "--output-dir", tmp_path)
    assert rc == 2 and "shock_volume must be None (off) or a finite pressure ratio > 1" in err
