"""YAML case files: loading, inheritance, command-line overrides and validation.

A case file is a YAML mapping.  It may name a parent case with a top-level
``extends:`` key (a path relative to the file that names it, or a list of
such paths, later ones winning).  The parent is loaded first (recursively, so
chains work) and the current file is deep-merged over it: mappings merge key
by key, every other value (scalars, lists) is replaced outright.

Command-line overrides are strings ``dotted.key=value``; the value is parsed
as YAML, so ``numerics.cfl=0.4`` gives a float, ``scene.left=[1,0,1]`` a list
and ``numerics.limiter=false`` a bool.  Unlike stock PyYAML, ``1e-3`` (no
decimal point) is read as a float, both in files and in overrides.

Validation is against a *schema*, a nested dict whose leaves are either

* a default value -- its type is the expected type (an int is accepted, and
  converted, where a float is expected; a list default accepts any list; a
  ``None`` default accepts any value),
* :class:`Required` -- the key must be present and of the given type(s), or
* :class:`Choice` -- the value must be one of a fixed set (default: the first).

A dict value in the schema is a section (validated recursively; absent
sections get their defaults).  An *empty* dict is a free-form mapping whose
contents are not checked.

Example::

    SCHEMA = {
        "numerics": {"cfl": 0.5, "order": 2, "limiter": True},
        "scene": {"name": Required(str), "left": [1.0, 0.0, 1.0]},
        "output": {"format": Choice("hdf5", "npz")},
    }
    cfg = load_config("case.yaml", overrides=["numerics.cfl=0.4"], schema=SCHEMA)
"""

from __future__ import annotations

import copy
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "ConfigError",
    "Required",
    "Choice",
    "load_config",
    "validate",
    "dump_config",
    "deep_merge",
    "parse_override",
    "apply_overrides",
    "set_by_dotted",
    "get_by_dotted",
]


class ConfigError(ValueError):
    """Raised for any problem with a case file, override or schema check."""


class Required:
    """Schema leaf for a key that must be given.

    ``type_`` is a type or a tuple of types; ``float`` also accepts ints.
    """

    def __init__(self, type_: type | tuple[type, ...], doc: str = ""):
        self.types = tuple(type_) if isinstance(type_, tuple) else (type_,)
        self.doc = doc

    def __repr__(self) -> str:
        return f"Required({_type_names(self.types)})"


class Choice:
    """Schema leaf whose value must be one of ``choices``.

    The default is ``default`` if given, else the first choice.
    """

    def __init__(self, *choices: Any, default: Any = None, doc: str = ""):
        if not choices:
            raise ValueError("Choice needs at least one choice")
        if default is not None and default not in choices:
            raise ValueError(f"Choice default {default!r} is not one of {choices!r}")
        self.choices = tuple(choices)
        self.default = choices[0] if default is None else default
        self.doc = doc

    def __repr__(self) -> str:
        return f"Choice({', '.join(map(repr, self.choices))}, default={self.default!r})"


# --------------------------------------------------------------------------
# YAML loading (with a float resolver that understands 1e-3)
# --------------------------------------------------------------------------


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e-3``/``2E5`` as floats (YAML 1.2 style)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
            |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
            |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
            |[-+]?\.(?:inf|Inf|INF)
            |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _load_yaml_text(text: str, where: str) -> Any:
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError(f"cannot parse YAML in {where}: {exc}") from exc


def _read_yaml_file(path: Path) -> dict:
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {path}")
    data = _load_yaml_text(path.read_text(), str(path))
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"config file {path} must contain a mapping at top level, got {type(data).__name__}"
        )
    return data


def deep_merge(base: Mapping, over: Mapping) -> dict:
    """Return a new dict: ``over`` merged onto ``base``.

    Mappings present in both are merged recursively; any other value in
    ``over`` replaces the one in ``base``.  Inputs are not modified.
    """
    out = copy.deepcopy(dict(base))
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _load_with_extends(path: Path, chain: tuple[Path, ...]) -> dict:
    path = path.resolve()
    if path in chain:
        cycle = " -> ".join(str(p) for p in (*chain, path))
        raise ConfigError(f"cycle in config 'extends': {cycle}")
    data = _read_yaml_file(path)
    parents = data.pop("extends", None)
    if parents is None:
        return data
    if isinstance(parents, str):
        parents = [parents]
    if not isinstance(parents, list) or not all(isinstance(p, str) for p in parents):
        raise ConfigError(f"'extends' in {path} must be a path or a list of paths, got {parents!r}")
    base: dict = {}
    for parent in parents:
        parent_path = (path.parent / parent).expanduser()
        if not parent_path.is_file():
            raise FileNotFoundError(
                f"config file not found: {parent_path} (named by 'extends' in {path})"
            )
        base = deep_merge(base, _load_with_extends(parent_path, (*chain, path)))
    return deep_merge(base, data)


def load_config(
    path: str | Path,
    overrides: Iterable[str] = (),
    schema: Mapping | None = None,
) -> dict:
    """Load a YAML case file, resolving ``extends``, overrides and defaults.

    Parameters
    ----------
    path:
        The case file.  Its ``extends`` chain is followed (cycles raise
        :class:`ConfigError`); the ``extends`` key is not kept in the result.
    overrides:
        Strings ``dotted.key=value`` applied in order after merging; values
        are parsed as YAML.
    schema:
        If given, the merged config is checked with :func:`validate` and the
        returned dict has defaults filled in.

    Raises
    ------
    FileNotFoundError
        If the file, or a file it extends, does not exist.
    ConfigError
        For YAML errors, cycles, malformed overrides and schema violations.
    """
    cfg = _load_with_extends(Path(path).expanduser(), ())
    cfg = apply_overrides(cfg, overrides)
    if schema is not None:
        cfg = validate(cfg, schema)
    return cfg


# --------------------------------------------------------------------------
# Overrides and dotted access
# --------------------------------------------------------------------------


def _split_key(key: str) -> list[str]:
    parts = key.split(".")
    if not key or any(not p for p in parts):
        raise ConfigError(f"invalid config key {key!r}")
    return parts


def set_by_dotted(cfg: dict, key: str, value: Any) -> dict:
    """Set ``cfg[a][b][c] = value`` for ``key == "a.b.c"``, in place.

    Missing intermediate sections are created.  Raises :class:`ConfigError`
    if an intermediate value exists but is not a mapping.  Returns ``cfg``.
    """
    parts = _split_key(key)
    node = cfg
    for i, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            where = ".".join(parts[: i + 1])
            raise ConfigError(
                f"cannot set {key!r}: {where!r} is a {type(child).__name__}, not a section"
            )
        node = child
    node[parts[-1]] = value
    return cfg


_MISSING = object()


def get_by_dotted(cfg: Mapping, key: str, default: Any = _MISSING) -> Any:
    """Return ``cfg[a][b][c]`` for ``key == "a.b.c"``.

    Raises ``KeyError`` naming the key when absent, unless ``default`` is given.
    """
    node: Any = cfg
    for part in _split_key(key):
        if not isinstance(node, Mapping) or part not in node:
            if default is _MISSING:
                raise KeyError(key)
            return default
        node = node[part]
    return node


def parse_override(text: str) -> tuple[str, Any]:
    """Parse ``"dotted.key=value"`` into ``(key, value)``; value read as YAML."""
    if not isinstance(text, str) or "=" not in text:
        raise ConfigError(f"malformed override {text!r}: expected 'dotted.key=value'")
    key, raw = text.split("=", 1)
    key = key.strip()
    try:
        _split_key(key)
    except ConfigError:
        raise ConfigError(f"malformed override {text!r}: invalid key {key!r}") from None
    try:
        value = yaml.load(raw, Loader=_Loader)  # noqa: S506 - SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError(f"malformed override {text!r}: cannot parse value: {exc}") from exc
    return key, value


def apply_overrides(cfg: Mapping, overrides: Iterable[str]) -> dict:
    """Return a deep copy of ``cfg`` with each override applied in order."""
    if isinstance(overrides, str):
        overrides = [overrides]
    out = copy.deepcopy(dict(cfg))
    for text in overrides:
        key, value = parse_override(text)
        set_by_dotted(out, key, value)
    return out


# --------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------


def _type_names(types: tuple[type, ...]) -> str:
    return " or ".join(t.__name__ for t in types)


def _isinstance(value: Any, types: tuple[type, ...]) -> bool:
    """isinstance with config semantics: bool is not an int, int is a float."""
    for t in types:
        if t is bool:
            if isinstance(value, bool):
                return True
        elif t is int:
            if isinstance(value, int) and not isinstance(value, bool):
                return True
        elif t is float:
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                return True
        elif isinstance(value, t):
            return True
    return False


def _coerce(value: Any, types: tuple[type, ...]) -> Any:
    """Convert an int to float when float (but not int) is expected."""
    if (
        float in types
        and int not in types
        and isinstance(value, int)
        and not isinstance(value, bool)
    ):
        return float(value)
    return value


def _check_type(key: str, value: Any, types: tuple[type, ...]) -> Any:
    if not _isinstance(value, types):
        raise ConfigError(
            f"config key {key!r}: expected {_type_names(types)}, "
            f"got {type(value).__name__} ({value!r})"
        )
    return _coerce(value, types)


def _join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def validate(cfg: Mapping, schema: Mapping, path: str = "") -> dict:
    """Check ``cfg`` against ``schema`` and return a new dict with defaults.

    ``path`` is the dotted prefix used in error messages (for recursion).
    Raises :class:`ConfigError` on unknown keys (listing the valid ones),
    missing :class:`Required` keys, wrong types and invalid :class:`Choice`
    values.
    """
    if not isinstance(cfg, Mapping):
        raise ConfigError(
            f"config key {path!r}: expected a section (mapping), got {type(cfg).__name__}"
        )
    unknown = [k for k in cfg if k not in schema]
    if unknown:
        key = _join(path, sorted(map(str, unknown))[0])
        where = f"under {path!r}" if path else "at top level"
        valid = ", ".join(sorted(map(str, schema))) or "(none)"
        raise ConfigError(f"unknown config key {key!r}; valid keys {where}: {valid}")

    out: dict = {}
    for key, spec in schema.items():
        full = _join(path, key)
        present = key in cfg
        value = cfg.get(key)
        if isinstance(spec, Mapping):
            if not spec:  # free-form mapping
                if present and not isinstance(value, Mapping):
                    raise ConfigError(
                        f"config key {full!r}: expected a section (mapping), "
                        f"got {type(value).__name__}"
                    )
                out[key] = copy.deepcopy(dict(value)) if present else {}
            else:
                out[key] = validate(value if present else {}, spec, full)
        elif isinstance(spec, Required):
            if not present:
                doc = f" ({spec.doc})" if spec.doc else ""
                raise ConfigError(f"missing required config key {full!r}{doc}")
            out[key] = copy.deepcopy(_check_type(full, value, spec.types))
        elif isinstance(spec, Choice):
            if not present:
                out[key] = spec.default
            elif not any(
                c == value and isinstance(c, bool) == isinstance(value, bool)
                for c in spec.choices
            ):
                valid = ", ".join(map(str, spec.choices))
                raise ConfigError(
                    f"config key {full!r}: invalid value {value!r}; valid choices: {valid}"
                )
            else:
                out[key] = value
        elif spec is None:
            out[key] = copy.deepcopy(value) if present else None
        elif not present:
            out[key] = copy.deepcopy(spec)
        elif isinstance(spec, (list, tuple)):
            if not isinstance(value, (list, tuple)):
                raise ConfigError(
                    f"config key {full!r}: expected list, got {type(value).__name__} ({value!r})"
                )
            out[key] = copy.deepcopy(list(value))
        else:
            out[key] = copy.deepcopy(_check_type(full, value, (type(spec),)))
    return out


# --------------------------------------------------------------------------
# Dumping
# --------------------------------------------------------------------------


def _plain(obj: Any) -> Any:
    """Convert numpy/JAX scalars and arrays, tuples and paths to plain YAML types."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "tolist"):  # numpy / jax scalars and arrays (np.float64 is a float)
        return _plain(obj.tolist())
    if isinstance(obj, bool) or obj is None:
        return obj
    for plain in (str, int, float):  # also turns subclasses (enums) into plain values
        if isinstance(obj, plain):
            return obj if type(obj) is plain else plain(obj)
    raise ConfigError(f"cannot write value of type {type(obj).__name__} to YAML: {obj!r}")


def dump_config(cfg: Mapping) -> str:
    """Return ``cfg`` as YAML text with sorted keys (stable, diffable output).

    Numpy/JAX values are converted to plain Python; tuples become lists.
    """
    return yaml.safe_dump(_plain(cfg), sort_keys=True, default_flow_style=False)
