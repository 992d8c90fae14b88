"""Tests for lpjax.io: HDF5 snapshots and the XDMF series."""

import datetime
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest

from lpjax import io as lpio
from lpjax.io import (
    Snapshot,
    list_snapshots,
    read_snapshot,
    snapshot_path,
    write_snapshot,
    write_xdmf,
)

N = 7


def make_fields(dim=3, n=N, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.random((n, dim)) if dim > 1 else rng.random(n)
    return {
        "x": x,
        "v": rng.random((n, dim)).astype(np.float32) if dim > 1 else rng.random(n),
        "rho": rng.random(n),
        "p": rng.random(n).astype(np.float32),
        "id": np.arange(n, dtype=np.int64),
        "phase": np.zeros(n, dtype=np.int8),
    }


# ------------------------------------------------------------- snapshots ---


def test_roundtrip(tmp_path):
    fields = make_fields()
    config = {"numerics": {"cfl": 0.4, "order": 2}, "scene": {"left": [1, 0, 1], "name": "sod"}}
    attrs = {"gamma": 1.4, "note": "hello", "box": np.array([1.0, 2.0, 3.0]), "nthreads": 4}
    out = write_snapshot(
        tmp_path / "deep" / "dir" / "snap_00003.h5",
        fields, time=0.125, step=30, config=config, attrs=attrs,
    )
    assert out == tmp_path / "deep" / "dir" / "snap_00003.h5" and out.is_file()
    assert list(out.parent.iterdir()) == [out]  # no temp files left behind

    snap = read_snapshot(out)
    assert isinstance(snap, Snapshot)
    assert snap.time == 0.125 and isinstance(snap.time, float)
    assert snap.step == 30 and isinstance(snap.step, int)
    assert snap.config == config
    assert list(snap.fields) == list(fields)  # order kept, no derived datasets
    for name, arr in fields.items():
        got = snap.fields[name]
        assert got.dtype == arr.dtype, name
        assert got.shape == arr.shape, name
        np.testing.assert_array_equal(got, arr)
    assert snap.fields["rho"].dtype == np.float64
    assert snap.fields["p"].dtype == np.float32
    assert snap.attrs["gamma"] == 1.4
    assert snap.attrs["note"] == "hello"
    assert snap.attrs["nthreads"] == 4
    np.testing.assert_array_equal(snap.attrs["box"], attrs["box"])


def test_provenance_attrs(tmp_path):
    p = write_snapshot(tmp_path / "s.h5", {"rho": np.ones(3)}, time=0, step=0)
    with h5py.File(p) as f:
        for key in ("time", "step", "lpjax_version", "git_sha", "config_yaml", "created"):
            assert key in f.attrs, key
    snap = read_snapshot(p)
    assert snap.config == {}
    assert snap.attrs["lpjax_version"] == lpio.lpjax_version()
    assert isinstance(snap.attrs["lpjax_version"], str) and snap.attrs["lpjax_version"]
    sha = snap.attrs["git_sha"]
    assert sha == "unknown" or (len(sha) == 40 and all(c in "0123456789abcdef" for c in sha))
    datetime.datetime.fromisoformat(snap.attrs["created"])


def test_git_sha_unknown_without_git(monkeypatch):
    def boom(*a, **k):
        raise FileNotFoundError("git")

    lpio.git_sha.cache_clear()
    monkeypatch.setattr(lpio.subprocess, "run", boom)
    try:
        assert lpio.git_sha() == "unknown"
    finally:
        lpio.git_sha.cache_clear()


def test_accepts_array_likes_and_jax(tmp_path):
    jnp = pytest.importorskip("jax.numpy")
    p = write_snapshot(
        tmp_path / "s.h5",
        {"a": [1.0, 2.0], "b": jnp.arange(4, dtype=jnp.float32)},
        time=1, step=2,
    )
    snap = read_snapshot(p)
    np.testing.assert_array_equal(snap.fields["a"], [1.0, 2.0])
    assert snap.fields["b"].dtype == np.float32


def test_reserved_and_bad_names(tmp_path):
    with pytest.raises(ValueError, match="reserved"):
        write_snapshot(tmp_path / "s.h5", {"a": np.ones(2)}, time=0, step=0, attrs={"time": 1})
    with pytest.raises(ValueError, match="'xyz' is reserved"):
        write_snapshot(tmp_path / "s.h5", {"x": np.ones((2, 2)), "xyz": np.ones((2, 3))},
                       time=0, step=0)
    with pytest.raises(ValueError, match="invalid field name"):
        write_snapshot(tmp_path / "s.h5", {"a/b": np.ones(2)}, time=0, step=0)
    assert not (tmp_path / "s.h5").exists()


def test_read_missing_and_bad_files(tmp_path):
    missing = tmp_path / "nope" / "snap_00000.h5"
    with pytest.raises(FileNotFoundError, match=str(missing)):
        read_snapshot(missing)
    with pytest.raises(FileNotFoundError, match="not a file"):
        read_snapshot(tmp_path)
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    with pytest.raises(OSError, match="junk.h5"):
        read_snapshot(junk)
    with pytest.raises(FileNotFoundError, match="nope"):
        list_snapshots(tmp_path / "nope")


def test_snapshot_path_and_listing(tmp_path):
    assert snapshot_path(tmp_path, 42) == tmp_path / "snap_00042.h5"
    assert snapshot_path("run", 123456).name == "snap_123456.h5"
    with pytest.raises(ValueError):
        snapshot_path(tmp_path, -1)
    for i in (10, 2, 100000, 0):
        write_snapshot(snapshot_path(tmp_path, i), {"rho": np.ones(2)}, time=i, step=i)
    (tmp_path / "other.h5").write_text("")
    (tmp_path / "snap_notes.txt").write_text("")
    names = [p.name for p in list_snapshots(tmp_path)]
    assert names == ["snap_00000.h5", "snap_00002.h5", "snap_00010.h5", "snap_100000.h5"]


# ------------------------------------------------------------------ xdmf ---


def write_run(run_dir, dim, times=(0.0, 0.5, 1.0)):
    for i, t in enumerate(times):
        write_snapshot(snapshot_path(run_dir, i), make_fields(dim, seed=i), time=t, step=10 * i)
    return write_xdmf(run_dir)


def check_xdmf(xdmf: Path, times):
    """Parse the XDMF and check every DataItem against its HDF5 dataset."""
    root = ET.parse(xdmf).getroot()
    assert root.tag == "Xdmf" and root.get("Version") == "3.0"
    (collection,) = root.find("Domain").findall("Grid")
    assert collection.get("GridType") == "Collection"
    assert collection.get("CollectionType") == "Temporal"
    grids = collection.findall("Grid")
    assert [float(g.find("Time").get("Value")) for g in grids] == list(times)
    for grid in grids:
        topo = grid.find("Topology")
        assert topo.get("TopologyType") == "Polyvertex"
        n = int(topo.get("NumberOfElements"))
        for item in grid.iter("DataItem"):
            fname, dset = item.text.strip().split(":")
            assert not Path(fname).is_absolute()
            with h5py.File(xdmf.parent / fname) as f:
                assert dset in f, dset
                ds = f[dset]
                assert item.get("Dimensions") == " ".join(map(str, ds.shape))
                assert int(item.get("Precision")) == ds.dtype.itemsize
                assert ds.shape[0] == n
        geo = grid.find("Geometry")
        assert geo.get("GeometryType") == "XYZ"
        assert geo.find("DataItem").get("Dimensions") == f"{n} 3"
    return grids


def attributes(grid):
    return {a.get("Name"): a for a in grid.findall("Attribute")}


def test_xdmf_3d(tmp_path):
    xdmf = write_run(tmp_path, 3)
    assert xdmf == tmp_path / "particles.xdmf"
    grids = check_xdmf(xdmf, [0.0, 0.5, 1.0])
    g = grids[0]
    assert g.find("Geometry/DataItem").text.strip() == "snap_00000.h5:/x"
    attrs = attributes(g)
    assert set(attrs) == {"v", "rho", "p", "id", "phase"}
    assert attrs["v"].get("AttributeType") == "Vector"
    assert attrs["rho"].get("AttributeType") == "Scalar"
    assert attrs["p"].find("DataItem").get("Precision") == "4"
    assert attrs["id"].find("DataItem").get("NumberType") == "Int"
    assert attrs["phase"].find("DataItem").get("NumberType") == "Char"


@pytest.mark.parametrize("dim", [1, 2])
def test_xdmf_pads_low_dim_positions(tmp_path, dim):
    xdmf = write_run(tmp_path, dim)
    grids = check_xdmf(xdmf, [0.0, 0.5, 1.0])
    g = grids[1]
    assert g.find("Geometry/DataItem").text.strip() == "snap_00001.h5:/xyz"
    with h5py.File(tmp_path / "snap_00001.h5") as f:
        xyz, x = f["xyz"][()], f["x"][()]
    assert xyz.shape == (N, 3)
    np.testing.assert_array_equal(xyz[:, :dim], x.reshape(N, dim))
    np.testing.assert_array_equal(xyz[:, dim:], 0.0)
    attrs = attributes(g)
    assert "xyz" not in attrs and "x" not in attrs
    if dim == 2:
        assert attrs["v"].get("AttributeType") == "Vector"
        assert attrs["v"].find("DataItem").text.strip() == "snap_00001.h5:/v_3d"
        assert attrs["v"].find("DataItem").get("Precision") == "4"  # float32 kept
        assert "v_3d" not in attrs
    else:
        assert attrs["v"].get("AttributeType") == "Scalar"
    # padded copies don't show up as fields when reading back
    assert set(read_snapshot(tmp_path / "snap_00001.h5").fields) == set(make_fields(dim))


def test_xdmf_subset_subdir_and_errors(tmp_path):
    run = tmp_path / "run"
    write_run(run / "snaps", 2, times=(0.0, 0.25))
    subset = [run / "snaps" / "snap_00001.h5"]
    xdmf = write_xdmf(run, subset)
    assert xdmf == run / "particles.xdmf"
    grids = check_xdmf(xdmf, [0.25])
    assert grids[0].find("Geometry/DataItem").text.strip() == "snaps/snap_00001.h5:/xyz"

    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="no snapshots"):
        write_xdmf(empty)
    write_snapshot(snapshot_path(empty, 0), {"rho": np.ones(2)}, time=0, step=0)
    with pytest.raises(ValueError, match="no positions"):
        write_xdmf(empty)
    with pytest.raises(FileNotFoundError, match="snap_00009.h5"):
        write_xdmf(empty, [snapshot_path(empty, 9)])
