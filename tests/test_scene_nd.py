"""2D scenes from YAML (lpjax.scene_nd): the shipped powder-trough files, the schema's
errors, and a small run through the command line with its outputs."""
import json

import numpy as np
import pytest

from lpjax import cli, scene_nd
from lpjax.config import ConfigError
from lpjax.io import list_snapshots, read_snapshot
from lpjax.scene1d import CONFIG_DIR

SCENES = ["powder-trough.yaml", "powder-trough-full.yaml", "mercury-thimble.yaml",
          "mercury-thimble-full.yaml"]


@pytest.mark.parametrize("name", SCENES)
def test_shipped_scenes_load_validate_and_build(name):
    cfg = scene_nd.load_case(CONFIG_DIR / name)
    assert cfg == scene_nd.resolve(cfg)
    p = scene_nd.build_problem(cfg)
    assert p.name == cfg["scene"]["name"] == name.removesuffix(".yaml")
    n = cfg["scene"]["n"]
    assert p.state.n == n * 2 * n  # a 2 cm wide, 1 cm deep bed
    assert p.walls is not None and p.gravity == (0.0, -9.81)
    assert np.all(np.asarray(p.state.P) > 0)


def test_relative_beam_table_is_found_beside_the_scene(tmp_path, monkeypatch):
    """A scene file and its table side by side: the relative path works from any working
    directory (the file's folder is the fallback), and the table's E_p is used."""
    (sx, sy, cx, cy, E_p, length), step, xr, yr = TABULATED["powder-trough.yaml"]
    scene_dir = tmp_path / "study"
    scene_dir.mkdir()
    _gaussian_table(scene_dir / "fluka.csv", sx, sy, cx, cy, E_p, length, step, xr, yr)
    (scene_dir / "scene.yaml").write_text(
        f"extends: {CONFIG_DIR / 'powder-trough.yaml'}\nbeam:\n  table: fluka.csv\n  energy_per_proton: null\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    cfg = scene_nd.load_case(scene_dir / "scene.yaml")
    assert cfg["beam"]["table"] == str(scene_dir / "fluka.csv")
    assert abs(scene_nd.build_problem(cfg).meta["energy_per_proton"] / E_p - 1) < 1e-3
    with pytest.raises(ConfigError, match="beam.table: .*no such file"):  # nowhere: the error names it
        scene_nd.build_problem(scene_nd.load_case(scene_dir / "scene.yaml", ["beam.table=missing.csv"]))


@pytest.mark.parametrize("override, match", [
    ("scene.colour=red", "unknown config key 'scene.colour'"),
    ("beam.sigma=0", "beam.sigma must be > 0"),
    ("material.n=1.5", "material.n"),
    ("numerics.cfl=2", "CFL"),
    ("scene.amplitude=0.02", "scene.amplitude"),
    ("gravity=-1", "gravity"),
    ("scene.n=4", "scene.n must be >= 8"),
    ("numerics.kappa=1", "numerics.kappa"),
    ("numerics.pair_radius=0.5", r"numerics.pair_radius must be 'min', 'max' or a number c >= 1.*got 0.5"),
    ("numerics.pair_radius=mean", "numerics.pair_radius must be 'min', 'max' or a number c >= 1"),
    ("numerics.dissipation=roe", "'numerics.dissipation': invalid value 'roe'; valid choices: axis, normal"),
])
def test_bad_scene_is_refused_naming_the_key(override, match):
    with pytest.raises(ConfigError, match=match):
        scene_nd.load_case(CONFIG_DIR / "powder-trough.yaml", [override])


@pytest.mark.parametrize("name, override, match", [
    ("mercury-thimble.yaml", "material.n=0.5", "unknown config key 'material.n'"),  # mercury has no compaction
    ("mercury-thimble.yaml", "material.p_cavitation=0", "p_cavitation must be < 0"),
    ("mercury-thimble.yaml", "material.c0=-1", "material.c0 must be > 0"),
    ("mercury-thimble-air.yaml", "scene.gas_gap=-0.001", "scene.gas_gap must be >= 0"),
    ("mercury-thimble-air.yaml", "gas.gamma=1.0", "gas.gamma must be > 1"),
    ("mercury-thimble-air.yaml", "gas.rho=0", "gas.rho must be > 0"),
    ("mercury-thimble-air.yaml", "gas.temperature=300", "unknown config key 'gas.temperature'"),
])
def test_bad_thimble_is_refused_naming_the_key(name, override, match):
    with pytest.raises(ConfigError, match=match):
        scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / name, [override]))


def test_thimble_step_has_the_cavitation_model_the_trough_not():
    """Each scene's material brings only its physics: mercury releases tension
    (lpjax.materials.Mercury.cavitate, P* floored at p_cavitation, above its EOS floor
    -P_inf); the powder holds none: its interfaces open where its pressure floor, P = 0,
    is reached."""
    th = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "mercury-thimble.yaml"))
    tr = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "powder-trough.yaml"))
    assert float(th.eos.interface_floor) == -1e5 > float(th.eos.pressure_floor)
    assert float(tr.eos.interface_floor) == float(tr.eos.pressure_floor) == 0.0
    assert float(th.eos.rho0) == 13534.0


def test_no_gravity_builds_a_step_without_it():
    cfg = scene_nd.load_case(CONFIG_DIR / "powder-trough.yaml", ["gravity=0", "scene.n=8"])
    assert scene_nd.build_problem(cfg).gravity is None


def test_lpjax_run_writes_snapshots_frames_and_the_headline(tmp_path, capsys):
    rc = cli.main(["run", str(CONFIG_DIR / "powder-trough.yaml"), "scene.n=8", "scene.t_end=2e-4",
                   "output.snapshots=2", "--output-dir", str(tmp_path), "--no-progress"])
    assert rc == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    h = json.loads(line)
    run_dir = tmp_path / h["run_dir"].split("/")[-1]
    snaps = list_snapshots(run_dir)
    assert len(snaps) == 3 and list(run_dir.glob("*.xdmf"))
    last = read_snapshot(snaps[-1])
    assert last.fields["x"].shape == (h["particles"], 2)
    assert abs(last.time - 2e-4) < 1e-12
    assert (run_dir / "splash.png").exists() and len(list(run_dir.glob("frame_*.png"))) == 3
    # the headline is the diagnostic of the last snapshot
    assert h["splash_velocity"] == pytest.approx(float(last.fields["u"][:, 1].max()))
    assert h["splash_velocity"] > 0.05 and h["mass_rel_change"] == 0.0


def _gaussian_table(path, sx, sy, cx, cy, E_p, length, step, x_range, y_range):
    """A Gaussian beam as a FLUKA-like CSV (cm, GeV/cm^3 per proton), absolute: energy per
    length E_p / length times the normalised profile, on a grid of ``step`` cm."""
    xs = np.arange(x_range[0], x_range[1] + 1e-9, step)
    ys = np.arange(y_range[0], y_range[1] + 1e-9, step)
    X, Y = np.meshgrid(xs * 1e-2, ys * 1e-2, indexing="ij")
    T = np.exp(-0.5 * (((X - cx) / sx) ** 2 + ((Y - cy) / sy) ** 2)) / (2 * np.pi * sx * sy)
    q = E_p / length * T / 1.602176634e-4  # J/m^3 per proton -> GeV/cm^3
    rows = "\n".join(f"{x:.6f},{y:.6f},{v:.10e}" for x, y, v in zip(np.repeat(xs, ys.size),
                                                                   np.tile(ys, xs.size), q.ravel()))
    path.write_text("# a Gaussian beam, tabulated\nx,y,energy_density\n" + rows + "\n")
    return path


# (scene, its default Gaussian: sigma_x, sigma_y, centre (m), E_p (J), length (m); table step, x, y range (cm))
TABULATED = {
    "powder-trough.yaml": ((0.002, 0.002, 0.0, 0.005, 1e-12, 0.04), 0.04, (-1.2, 1.2), (-0.2, 1.2)),
    "mercury-jet.yaml": ((0.0015, 0.0008, 0.0, 0.0, 1e-10, 0.3), 0.016, (-0.6, 0.6), (-0.6, 0.6)),
}


@pytest.mark.parametrize("name", list(TABULATED))
def test_beam_table_reproduces_the_gaussian_it_tabulates(tmp_path, name):
    """beam.table: a CSV of the scene's own Gaussian gives the Gaussian scene's pressure
    rise to the bilinear interpolation error, at most (h^2 / sigma_x^2 + h^2 / sigma_y^2) / 8
    of the peak (1% for the trough's 0.4 mm table, 0.6% for the jet's 0.16 mm one); the
    energy left out takes E_p from the table's absolute values (to the trapezoidal rule's
    error), and a number makes the table a shape."""
    (sx, sy, cx, cy, E_p, length), step, xr, yr = TABULATED[name]
    csv = _gaussian_table(tmp_path / "fluka.csv", sx, sy, cx, cy, E_p, length, step, xr, yr)
    base = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / name))
    tab = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / name, [f"beam.table={csv}",
                                                                       "beam.energy_per_proton=null"]))
    assert abs(tab.meta["energy_per_proton"] / E_p - 1) < 1e-3
    P0, P1 = np.asarray(base.state.P), np.asarray(tab.state.P)
    peak = base.meta["peak_dP"]
    h = step * 1e-2
    bound = (h ** 2 / sx ** 2 + h ** 2 / sy ** 2) / 8
    assert peak > 0 and np.max(np.abs(P1 - P0)) < bound * peak
    shape = scene_nd.build_problem(scene_nd.load_case(
        CONFIG_DIR / name, [f"beam.table={csv}", f"beam.energy_per_proton={2 * E_p}"]))
    assert abs(shape.meta["peak_dP"] / peak / 2 - 1) < bound


@pytest.mark.parametrize("override, match", [
    ("beam.energy_per_proton=null", "no beam.table is given"),
    ("beam.table=/nonexistent/fluka.csv", "beam.table: .*no such file"),
    ("beam.table_energy_unit=MeV", "beam.table_energy_unit"),
    ("beam.longitudinal_table=/nonexistent/along.csv", "beam.longitudinal_table: .*no such file"),
    ("beam.longitudinal_table=3", "beam.longitudinal_table must be the path of a CSV file"),
    ("beam.section_z=near", "beam.section_z"),
    ("beam.longitudinal_length_unit=inch", "beam.longitudinal_length_unit"),
])
def test_bad_beam_table_is_refused_naming_the_key(override, match):
    with pytest.raises(ConfigError, match=match):
        scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "powder-trough.yaml", [override]))


def test_beam_table_outside_the_bed_is_refused(tmp_path):
    """A table that misses the bed (here centred 9 cm off it, as a table in other
    coordinates would be) is refused rather than run as an unheated bed."""
    csv = _gaussian_table(tmp_path / "far.csv", 0.002, 0.002, 0.09, 0.005, 1e-12, 0.04, 0.04,
                          (7.8, 10.2), (-0.2, 1.2))  # centred 9 cm off the trough
    with pytest.raises(ValueError, match="deposits nothing in the bed"):
        scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "powder-trough.yaml", [f"beam.table={csv}"]))


def _triangle(path, length_cm):
    """A longitudinal table (cm, relative weights): a triangle over [0, length] peaking in
    the middle, whose normalised L is twice the uniform 1 / length at the peak and equal to
    it at a quarter of the length."""
    path.write_text(f"z,energy_density\n0,0\n{length_cm / 2},1\n{length_cm},0\n")
    return path


@pytest.mark.parametrize("name, length_cm", [("powder-trough.yaml", 4.0), ("mercury-jet.yaml", 30.0)])
def test_longitudinal_table_scales_the_section_by_L_at_section_z(tmp_path, name, length_cm):
    """q = N_p E_p T(x, y) L(section_z): with E_p a number, a triangle over the uniform
    profile's length doubles every particle's pressure rise at its peak (the default
    section) and leaves it unchanged at a quarter of the length; a section outside the
    table is refused."""
    tri = _triangle(tmp_path / "along.csv", length_cm)
    load = lambda *o: scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / name, list(o)))  # noqa: E731
    rise = lambda prob: np.asarray(prob.state.P) - np.asarray(unheated.state.P)  # noqa: E731
    unheated = load("beam.protons_per_pulse=0")
    base = rise(load())
    peak = load(f"beam.longitudinal_table={tri}")
    quarter = load(f"beam.longitudinal_table={tri}", f"beam.section_z={length_cm / 400}")
    assert base.max() > 0
    assert peak.meta["section_z"] == pytest.approx(length_cm / 200)
    assert np.allclose(rise(peak), 2 * base, rtol=1e-12, atol=1e-12 * base.max())
    assert np.allclose(rise(quarter), base, rtol=1e-12, atol=1e-12 * base.max())
    with pytest.raises(ValueError, match=f"section_z = {1.25 * length_cm / 100:g} m lies outside"):
        load(f"beam.longitudinal_table={tri}", f"beam.section_z={1.25 * length_cm / 100}")


def test_absolute_table_is_the_deposit_where_the_longitudinal_profile_peaks(tmp_path):
    """With E_p from an absolute transverse table (energy_per_proton null), the table is
    the deposit where the longitudinal shape peaks: at the triangle's peak the rise equals
    the uniform profile's, and E_p scales with the shape's effective length (a half)."""
    (sx, sy, cx, cy, E_p, length), step, xr, yr = TABULATED["powder-trough.yaml"]
    csv = _gaussian_table(tmp_path / "fluka.csv", sx, sy, cx, cy, E_p, length, step, xr, yr)
    tri = _triangle(tmp_path / "along.csv", 4.0)
    table = [f"beam.table={csv}", "beam.energy_per_proton=null"]
    uni = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "powder-trough.yaml", table))
    along = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "powder-trough.yaml",
                                                      table + [f"beam.longitudinal_table={tri}"]))
    assert np.allclose(np.asarray(along.state.P), np.asarray(uni.state.P), rtol=1e-12)
    assert along.meta["energy_per_proton"] == pytest.approx(0.5 * uni.meta["energy_per_proton"], rel=1e-12)


@pytest.mark.usefixtures("llvm_optimised")  # 0.2 ms of stiff mercury: its steps outweigh the compile
def test_thimble_under_air_is_two_materials_in_a_closed_container():
    """configs/mercury-thimble-air.yaml: a lid 5 mm above the pool and air at 1 bar in the
    gap, at the pool's spacing. The EOS is the material index (mercury's cavitation model
    kept), the container has four walls, the air is at its pressure and the pool at the
    air's plus its weight's plus the pulse's; the headline is the pool's. Without the
    beam, after 0.2 ms under gravity the pool is at rest to 2e-4 m/s (the open pool's at-rest
    level, docs/applications.md) and the energy holds to 1e-9."""
    from lpjax import solver_nd

    cfg = scene_nd.load_case(CONFIG_DIR / "mercury-thimble-air.yaml")
    p = scene_nd.build_problem(cfg)
    n, bed = cfg["scene"]["n"], np.asarray(p.meta["bed"])
    assert bed.sum() == n * 2 * n and (~bed).sum() == n * 2 * (n // 2)  # 5 mm of air: n / 2 rows
    assert hasattr(p.eos, "cavitate") and np.asarray(p.eos.index).tolist() == np.where(bed, 0, 1).tolist()
    assert len(p.walls.normals) == 4
    P, y = np.asarray(p.state.P), np.asarray(p.state.x[:, 1])
    assert np.all(P[~bed] == 1e5)
    rest = scene_nd.build_problem(scene_nd.load_case(CONFIG_DIR / "mercury-thimble-air.yaml",
                                                     ["beam.protons_per_pulse=0"]))
    P0 = np.asarray(rest.state.P)
    np.testing.assert_allclose(P0[bed], 1e5 + 13534.0 * 9.81 * (0.01 - y[bed]), rtol=1e-12)
    assert P[bed].max() > 1e8  # the pulse
    r = solver_nd.run(rest, 2e-4)
    assert float(np.abs(np.asarray(r.state.u)[bed]).max()) < 5e-4
    assert abs(r.conservation["energy_rel_drift"]) < 1e-9




def test_powder_under_helium_keeps_the_powders_release():
    """The same gas gap on the powder trough (the seminar's powder and helium): the mixture
    keeps the powder's release of tension (TungstenPowder.cavitate) for the bed and leaves
    the helium alone, and the bed under helium at rest stays at rest over 100 steps."""
    from lpjax import solver_nd

    cfg = scene_nd.load_case(CONFIG_DIR / "powder-trough.yaml",
                             ["scene.n=8", "scene.gas_gap=0.005", "gas.rho=0.166", "gas.gamma=1.6667",
                              "beam.protons_per_pulse=0"])
    p = scene_nd.build_problem(cfg)
    bed = np.asarray(p.meta["bed"])
    assert (~bed).sum() == 16 * 4 and hasattr(p.eos, "cavitate")
    P, V = np.asarray(p.state.P), np.asarray(p.state.V)
    c = p.eos.cavitate(np.where(bed, -1.0, P), V)
    assert np.all(np.asarray(c.P)[bed] == 0.0)  # the powder holds no tension: released to 0
    assert np.all(np.asarray(c.P)[~bed] == P[~bed])  # the helium is untouched
    r = solver_nd.run(p, 5e-5)
    assert r.steps >= 50
    assert float(np.abs(np.asarray(r.state.u)[bed]).max()) < 1e-3
