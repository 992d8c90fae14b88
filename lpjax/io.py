"""HDF5 particle snapshots and XDMF series for ParaView.

Layout of one snapshot file (``run_dir/snap_00042.h5``)::

    /                      file attributes: time, step, lpjax_version, git_sha,
                           config_yaml, created, plus any extra attrs
    /<field>               one dataset per field, shape (N,) or (N, d)
    /xyz                   (N, 3) positions, zero-padded from "x" when "x"
                           is (N,) or (N, 2)            [derived]
    /<name>_3d             (N, 3) zero-padded copy of every other (N, 2)
                           field                          [derived]

Derived datasets carry the attribute ``lpjax_derived`` (the name of their
source field); :func:`read_snapshot` leaves them out of ``Snapshot.fields``.
They exist only because XDMF cannot pad 2D data to the 3 components
ParaView expects.

Reading a snapshot without lpjax needs nothing but h5py::

    import h5py
    with h5py.File("snap_00042.h5") as f:
        rho = f["rho"][...]
        t = f.attrs["time"]

:func:`write_xdmf` writes ``run_dir/particles.xdmf``, an XDMF 3 temporal
collection of Polyvertex grids that references the snapshot datasets by
file-relative path; open it in ParaView (XDMF3 reader) to see the series.
"""

from __future__ import annotations

import datetime as _dt
import functools
import os
import re
import subprocess
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import h5py
import numpy as np
import yaml

from .config import dump_config

__all__ = [
    "Snapshot",
    "write_snapshot",
    "read_snapshot",
    "list_snapshots",
    "snapshot_path",
    "write_xdmf",
    "lpjax_version",
    "git_sha",
]

#: File attributes written by :func:`write_snapshot` itself.
RESERVED_ATTRS = ("time", "step", "lpjax_version", "git_sha", "config_yaml", "created")
#: Dataset attribute marking a dataset derived (padded) from a field.
DERIVED_ATTR = "lpjax_derived"
POSITIONS = "x"
POSITIONS_3D = "xyz"
XDMF_NAME = "particles.xdmf"
_SNAP_RE = re.compile(r"^snap_(\d+)\.h5$")


# --------------------------------------------------------------------------
# Provenance
# --------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def lpjax_version() -> str:
    """The installed lpjax version, or ``"unknown"``."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("lpjax")
    except PackageNotFoundError:
        return "unknown"


@functools.lru_cache(maxsize=1)
def git_sha() -> str:
    """``git rev-parse HEAD`` of the package source dir (cached), or ``"unknown"``."""
    try:
        res = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    sha = res.stdout.strip()
    return sha if res.returncode == 0 and sha else "unknown"


# --------------------------------------------------------------------------
# Paths
# --------------------------------------------------------------------------


def snapshot_path(run_dir: str | Path, index: int) -> Path:
    """``run_dir/snap_{index:05d}.h5`` (e.g. ``snap_00042.h5``)."""
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ValueError(f"snapshot index must be a non-negative int, got {index!r}")
    return Path(run_dir) / f"snap_{int(index):05d}.h5"


def list_snapshots(run_dir: str | Path) -> list[Path]:
    """The ``snap_*.h5`` files in ``run_dir``, sorted by index.

    Raises ``FileNotFoundError`` naming ``run_dir`` if it is not a directory.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"run directory not found: {run_dir}")

    def key(p: Path) -> tuple[int, str]:
        m = _SNAP_RE.match(p.name)
        return (int(m.group(1)) if m else -1, p.name)

    return sorted((p for p in run_dir.glob("snap_*.h5") if p.is_file()), key=key)


# --------------------------------------------------------------------------
# Writing and reading
# --------------------------------------------------------------------------


def _pad3(a: np.ndarray) -> np.ndarray:
    """Zero-pad (N,) or (N, 2) to (N, 3), keeping a floating dtype."""
    n = a.shape[0]
    cols = a.reshape(n, -1)
    dtype = cols.dtype if np.issubdtype(cols.dtype, np.floating) else np.float64
    out = np.zeros((n, 3), dtype=dtype)
    out[:, : cols.shape[1]] = cols
    return out


def _derived_datasets(fields: Mapping[str, np.ndarray]) -> dict[str, tuple[str, np.ndarray]]:
    """Padded datasets to add: {dataset name: (source field, data)}."""
    derived: dict[str, tuple[str, np.ndarray]] = {}
    x = fields.get(POSITIONS)
    if x is not None and (x.ndim == 1 or (x.ndim == 2 and x.shape[1] in (1, 2))):
        derived[POSITIONS_3D] = (POSITIONS, _pad3(x))
    for name, a in fields.items():
        if name != POSITIONS and a.ndim == 2 and a.shape[1] == 2:
            derived[f"{name}_3d"] = (name, _pad3(a))
    for name, (src, _) in derived.items():
        if name in fields:
            raise ValueError(
                f"field name {name!r} is reserved for the padded copy of field {src!r}"
            )
    return derived


def _check_attr_name(name: Any) -> None:
    if not isinstance(name, str) or not name:
        raise ValueError(f"attribute names must be non-empty strings, got {name!r}")
    if name in RESERVED_ATTRS:
        raise ValueError(f"attribute {name!r} is reserved (written by write_snapshot)")


def write_snapshot(
    path: str | Path,
    fields: Mapping[str, Any],
    *,
    time: float,
    step: int,
    config: Mapping | None = None,
    attrs: Mapping[str, Any] | None = None,
) -> Path:
    """Write one HDF5 snapshot and return its path.

    Parameters
    ----------
    path:
        Output file; parent directories are created.  The file is written to
        a temporary name and renamed, so a crash never leaves a half file.
    fields:
        ``{name: array}``; each is converted with ``numpy.asarray`` and
        stored with its dtype and shape (typically (N,) or (N, d)).  If a
        field ``"x"`` (positions) is (N,) or (N, 2) a padded ``"xyz"``
        dataset is added; every other (N, 2) field gets ``"<name>_3d"``.
    time, step:
        Simulation time and step number (file attributes).
    config:
        The resolved case config, stored as YAML text in ``config_yaml``.
    attrs:
        Extra file attributes (str, numbers, or numeric arrays).
    """
    path = Path(path)
    arrays: dict[str, np.ndarray] = {}
    for name, value in fields.items():
        if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
            raise ValueError(f"invalid field name {name!r} (non-empty, no '/', no leading '.')")
        arr = np.asarray(value)
        if arr.dtype == object:
            raise TypeError(f"field {name!r} has object dtype; give a numeric array")
        arrays[name] = arr
    derived = _derived_datasets(arrays)
    extra = dict(attrs or {})
    for name in extra:
        _check_attr_name(name)

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with h5py.File(tmp, "w", track_order=True) as f:
            f.attrs["time"] = float(time)
            f.attrs["step"] = int(step)
            f.attrs["lpjax_version"] = lpjax_version()
            f.attrs["git_sha"] = git_sha()
            f.attrs["config_yaml"] = dump_config(config) if config is not None else ""
            f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
            for name, value in extra.items():
                try:
                    f.attrs[name] = value
                except (TypeError, ValueError) as exc:
                    raise TypeError(
                        f"cannot store attribute {name!r} of type {type(value).__name__}: {exc}"
                    ) from exc
            for name, arr in arrays.items():
                f.create_dataset(name, data=arr)
            for name, (src, arr) in derived.items():
                f.create_dataset(name, data=arr).attrs[DERIVED_ATTR] = src
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


@dataclass
class Snapshot:
    """One snapshot as read back by :func:`read_snapshot`.

    ``attrs`` holds every file attribute other than ``time``, ``step`` and
    ``config_yaml`` (so it includes ``lpjax_version``, ``git_sha``,
    ``created`` and any extra attrs).
    """

    fields: dict[str, np.ndarray]
    time: float
    step: int
    config: dict = field(default_factory=dict)
    attrs: dict = field(default_factory=dict)


def _plain_attr(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _open(path: Path) -> h5py.File:
    if not path.exists():
        raise FileNotFoundError(f"snapshot file not found: {path}")
    if not path.is_file():
        raise FileNotFoundError(f"snapshot path is not a file: {path}")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise OSError(f"cannot open snapshot {path} as HDF5: {exc}") from exc


def read_snapshot(path: str | Path) -> Snapshot:
    """Read a file written by :func:`write_snapshot` (derived datasets skipped).

    Raises ``FileNotFoundError`` naming the path if it does not exist, and
    ``OSError`` naming it if it is not an HDF5 file.
    """
    path = Path(path)
    with _open(path) as f:
        fields = {
            name: ds[()]
            for name, ds in f.items()
            if isinstance(ds, h5py.Dataset) and DERIVED_ATTR not in ds.attrs
        }
        attrs = {k: _plain_attr(v) for k, v in f.attrs.items()}
    missing = [k for k in ("time", "step") if k not in attrs]
    if missing:
        raise ValueError(f"{path} is not an lpjax snapshot: missing attribute(s) {missing}")
    config_text = attrs.pop("config_yaml", "") or ""
    config = yaml.safe_load(config_text) if config_text else {}
    return Snapshot(
        fields=fields,
        time=float(attrs.pop("time")),
        step=int(attrs.pop("step")),
        config=config or {},
        attrs=attrs,
    )


# --------------------------------------------------------------------------
# XDMF
# --------------------------------------------------------------------------


def _number_type(dtype: np.dtype) -> tuple[str, int] | None:
    """XDMF (NumberType, Precision) for a dtype, or None if not expressible."""
    kind = {"f": "Float", "i": "Int", "u": "UInt"}.get(dtype.kind)
    if kind is None or dtype.itemsize not in (1, 2, 4, 8):
        return None
    if kind == "Int" and dtype.itemsize == 1:
        kind = "Char"
    elif kind == "UInt" and dtype.itemsize == 1:
        kind = "UChar"
    return kind, dtype.itemsize


def _data_item(parent: ET.Element, ref: str, ds: h5py.Dataset) -> None:
    number_type, precision = _number_type(ds.dtype)  # type: ignore[misc]
    item = ET.SubElement(
        parent,
        "DataItem",
        Dimensions=" ".join(str(d) for d in ds.shape),
        NumberType=number_type,
        Precision=str(precision),
        Format="HDF",
    )
    item.text = f"{ref}:/{ds.name.lstrip('/')}"


def _grid(collection: ET.Element, snap: Path, run_dir: Path) -> None:
    ref = Path(os.path.relpath(snap.resolve(), run_dir.resolve())).as_posix()
    with _open(snap) as f:
        if "time" not in f.attrs:
            raise ValueError(f"{snap} is not an lpjax snapshot: no 'time' attribute")
        if POSITIONS in f and f[POSITIONS].ndim == 2 and f[POSITIONS].shape[1] == 3:
            pos = f[POSITIONS]
        elif POSITIONS_3D in f:
            pos = f[POSITIONS_3D]
        else:
            raise ValueError(f"snapshot {snap} has no positions dataset {POSITIONS!r}")
        n = pos.shape[0]
        grid = ET.SubElement(collection, "Grid", Name=snap.stem, GridType="Uniform")
        ET.SubElement(grid, "Time", Value=repr(float(f.attrs["time"])))
        ET.SubElement(
            grid, "Topology", TopologyType="Polyvertex", NumberOfElements=str(n),
            NodesPerElement="1",
        )
        _data_item(ET.SubElement(grid, "Geometry", GeometryType="XYZ"), ref, pos)
        for name, ds in f.items():
            if (
                name == POSITIONS
                or not isinstance(ds, h5py.Dataset)
                or DERIVED_ATTR in ds.attrs
                or ds.ndim not in (1, 2)
                or ds.shape[0] != n
                or _number_type(ds.dtype) is None
            ):
                continue
            width = 1 if ds.ndim == 1 else ds.shape[1]
            if width == 1:
                kind, data = "Scalar", ds
            elif width == 2 and f"{name}_3d" in f:
                kind, data = "Vector", f[f"{name}_3d"]
            elif width == 3:
                kind, data = "Vector", ds
            else:
                continue  # no XDMF attribute type for this shape; still in the .h5
            attr = ET.SubElement(grid, "Attribute", Name=name, AttributeType=kind, Center="Node")
            _data_item(attr, ref, data)


def write_xdmf(run_dir: str | Path, snapshots: list[Path] | None = None) -> Path:
    """Write ``run_dir/particles.xdmf`` for the given (default: all) snapshots.

    Each snapshot becomes a Polyvertex grid at its ``time``; positions come
    from ``"x"`` if it is (N, 3), else from the padded ``"xyz"``.  (N,) and
    (N, 1) fields become Scalar attributes, (N, 3) fields and (N, 2) fields
    (through their ``_3d`` copy) Vector attributes; other fields are left
    out of the XDMF.  Dataset paths are relative to ``run_dir``.
    """
    run_dir = Path(run_dir)
    snaps = list_snapshots(run_dir) if snapshots is None else [Path(s) for s in snapshots]
    if not snaps:
        raise ValueError(f"no snapshots to write an XDMF file for in {run_dir}")
    root = ET.Element("Xdmf", Version="3.0")
    root.set("xmlns:xi", "http://www.w3.org/2001/XInclude")
    domain = ET.SubElement(root, "Domain")
    collection = ET.SubElement(
        domain, "Grid", Name="particles", GridType="Collection", CollectionType="Temporal"
    )
    for snap in snaps:
        _grid(collection, snap, run_dir)
    ET.indent(root)
    out = run_dir / XDMF_NAME
    out.parent.mkdir(parents=True, exist_ok=True)
    text = '<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n'
    out.write_text(text + ET.tostring(root, encoding="unicode") + "\n")
    return out
