"""Tests for lpjax.config: extends, overrides, validation, dumping."""

import textwrap

import pytest
import yaml

from lpjax.config import (
    Choice,
    ConfigError,
    Required,
    deep_merge,
    dump_config,
    get_by_dotted,
    load_config,
    parse_override,
    set_by_dotted,
    validate,
)

SCHEMA = {
    "numerics": {"cfl": 0.5, "order": 2, "limiter": True},
    "scene": {"name": Required(str, doc="case name"), "left": [1.0, 0.0, 1.0]},
    "output": {"format": Choice("hdf5", "npz"), "every": 10},
    "notes": None,
}


def write(path, text):
    path.write_text(textwrap.dedent(text))
    return path


# -------------------------------------------------------------- extends ---


def test_extends_chain_deep_merge_and_override_precedence(tmp_path):
    write(
        tmp_path / "base.yaml",
        """
        numerics: {cfl: 0.5, order: 2, limiter: true}
        scene: {name: base, left: [1, 0, 1]}
        """,
    )
    (tmp_path / "sub").mkdir()
    write(
        tmp_path / "sub" / "mid.yaml",
        """
        extends: ../base.yaml
        numerics: {order: 3}
        scene: {left: [2, 2]}
        """,
    )
    case = write(
        tmp_path / "sub" / "case.yaml",
        """
        extends: mid.yaml
        numerics: {cfl: 0.3}
        scene: {name: case}
        """,
    )
    cfg = load_config(case)
    assert "extends" not in cfg
    # mappings merge recursively through the chain; current file wins
    assert cfg["numerics"] == {"cfl": 0.3, "order": 3, "limiter": True}
    # lists replace rather than merge
    assert cfg["scene"] == {"name": "case", "left": [2, 2]}

    # overrides beat every file in the chain, applied in order
    cfg = load_config(case, overrides=["numerics.cfl=0.4", "numerics.order=1", "numerics.cfl=0.45"])
    assert cfg["numerics"] == {"cfl": 0.45, "order": 1, "limiter": True}


def test_extends_cycle_detected(tmp_path):
    write(tmp_path / "a.yaml", "extends: b.yaml\nx: 1\n")
    write(tmp_path / "b.yaml", "extends: c.yaml\n")
    write(tmp_path / "c.yaml", "extends: a.yaml\n")
    with pytest.raises(ConfigError, match=r"cycle.*a\.yaml.*b\.yaml.*c\.yaml.*a\.yaml"):
        load_config(tmp_path / "a.yaml")


def test_extends_self_cycle(tmp_path):
    write(tmp_path / "a.yaml", "extends: ./a.yaml\n")
    with pytest.raises(ConfigError, match="cycle"):
        load_config(tmp_path / "a.yaml")


def test_missing_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        load_config(tmp_path / "nope.yaml")
    write(tmp_path / "a.yaml", "extends: gone.yaml\n")
    with pytest.raises(FileNotFoundError, match=r"gone\.yaml.*a\.yaml"):
        load_config(tmp_path / "a.yaml")


def test_bad_yaml_and_non_mapping(tmp_path):
    write(tmp_path / "bad.yaml", "a: [1, 2\n")
    with pytest.raises(ConfigError, match="bad.yaml"):
        load_config(tmp_path / "bad.yaml")
    write(tmp_path / "list.yaml", "- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_config(tmp_path / "list.yaml")
    write(tmp_path / "empty.yaml", "")
    assert load_config(tmp_path / "empty.yaml") == {}


def test_deep_merge_does_not_mutate():
    base = {"a": {"b": 1, "c": [1]}, "d": 1}
    over = {"a": {"b": 2}, "e": 3}
    out = deep_merge(base, over)
    assert out == {"a": {"b": 2, "c": [1]}, "d": 1, "e": 3}
    assert base == {"a": {"b": 1, "c": [1]}, "d": 1}
    out["a"]["c"].append(2)
    assert base["a"]["c"] == [1]


# ------------------------------------------------------------ overrides ---


def test_override_value_types():
    assert parse_override("a.b=0.4") == ("a.b", 0.4)
    assert isinstance(parse_override("a.b=0.4")[1], float)
    assert parse_override("x=[1,2]") == ("x", [1, 2])
    assert parse_override("flag=false") == ("flag", False)
    assert parse_override("n=3") == ("n", 3)
    assert parse_override("name=sod") == ("name", "sod")
    assert parse_override("eq=a=b") == ("eq", "a=b")
    # YAML 1.1 would give the string "1e-3"; we read it as a float
    assert parse_override("tol=1e-3") == ("tol", 1e-3)
    assert parse_override("tol=-2E+5") == ("tol", -2e5)
    assert parse_override("s={a: 1}") == ("s", {"a": 1})


def test_malformed_override(tmp_path):
    with pytest.raises(ConfigError, match="malformed override 'numerics.cfl'"):
        parse_override("numerics.cfl")
    with pytest.raises(ConfigError, match="malformed override"):
        parse_override("=3")
    with pytest.raises(ConfigError, match="malformed override"):
        parse_override("a..b=3")
    case = write(tmp_path / "c.yaml", "a: 1\n")
    with pytest.raises(ConfigError, match="malformed override"):
        load_config(case, overrides=["a"])


def test_override_through_load_config(tmp_path):
    case = write(tmp_path / "c.yaml", "scene: {name: s}\n")
    cfg = load_config(
        case,
        overrides=["numerics.cfl=0.4", "scene.left=[1,0,1]", "numerics.limiter=false"],
        schema=SCHEMA,
    )
    assert cfg["numerics"] == {"cfl": 0.4, "order": 2, "limiter": False}
    assert cfg["scene"]["left"] == [1, 0, 1]


def test_set_and_get_by_dotted():
    cfg = {"a": {"b": 1}, "s": 3}
    set_by_dotted(cfg, "a.c.d", 5)
    assert cfg == {"a": {"b": 1, "c": {"d": 5}}, "s": 3}
    assert get_by_dotted(cfg, "a.c.d") == 5
    assert get_by_dotted(cfg, "a.zz", None) is None
    with pytest.raises(KeyError):
        get_by_dotted(cfg, "a.zz")
    with pytest.raises(ConfigError, match="'s' is a int"):
        set_by_dotted(cfg, "s.t", 1)


# ----------------------------------------------------------- validation ---


def test_validate_fills_defaults():
    cfg = {"scene": {"name": "sod"}}
    out = validate(cfg, SCHEMA)
    assert out == {
        "numerics": {"cfl": 0.5, "order": 2, "limiter": True},
        "scene": {"name": "sod", "left": [1.0, 0.0, 1.0]},
        "output": {"format": "hdf5", "every": 10},
        "notes": None,
    }
    assert cfg == {"scene": {"name": "sod"}}  # input untouched
    out["scene"]["left"].append(9)
    assert SCHEMA["scene"]["left"] == [1.0, 0.0, 1.0]  # defaults are copied


def test_unknown_key_names_key_and_valid_keys():
    cfg = {"scene": {"name": "s"}, "numerics": {"cfll": 0.3}}
    with pytest.raises(
        ConfigError,
        match=r"unknown config key 'numerics\.cfll'; valid keys under 'numerics': cfl, limiter, order$",
    ):
        validate(cfg, SCHEMA)
    with pytest.raises(ConfigError, match=r"unknown config key 'nmerics'; valid keys at top level: notes, numerics, output, scene"):
        validate({"nmerics": {}}, SCHEMA)


def test_unknown_key_nested_path():
    schema = {"a": {"b": {"c": 1, "d": 2}}}
    with pytest.raises(ConfigError, match=r"'a\.b\.e'; valid keys under 'a\.b': c, d"):
        validate({"a": {"b": {"e": 1}}}, schema)


def test_wrong_type():
    with pytest.raises(ConfigError, match=r"'numerics\.order': expected int, got str"):
        validate({"scene": {"name": "s"}, "numerics": {"order": "two"}}, SCHEMA)
    with pytest.raises(ConfigError, match=r"'numerics\.limiter': expected bool, got int"):
        validate({"scene": {"name": "s"}, "numerics": {"limiter": 1}}, SCHEMA)
    with pytest.raises(ConfigError, match=r"'numerics\.cfl': expected float, got bool"):
        validate({"scene": {"name": "s"}, "numerics": {"cfl": True}}, SCHEMA)
    with pytest.raises(ConfigError, match=r"'scene\.left': expected list, got float"):
        validate({"scene": {"name": "s", "left": 1.0}}, SCHEMA)
    with pytest.raises(ConfigError, match=r"'scene\.name': expected str, got int"):
        validate({"scene": {"name": 3}}, SCHEMA)
    with pytest.raises(ConfigError, match=r"'numerics': expected a section"):
        validate({"scene": {"name": "s"}, "numerics": 3}, SCHEMA)


def test_int_accepted_as_float():
    out = validate({"scene": {"name": "s"}, "numerics": {"cfl": 1}}, SCHEMA)
    assert out["numerics"]["cfl"] == 1.0 and isinstance(out["numerics"]["cfl"], float)


def test_none_default_accepts_anything():
    out = validate({"scene": {"name": "s"}, "notes": {"free": [1, "x"]}}, SCHEMA)
    assert out["notes"] == {"free": [1, "x"]}


def test_required_missing():
    with pytest.raises(ConfigError, match=r"missing required config key 'scene\.name' \(case name\)"):
        validate({}, SCHEMA)
    with pytest.raises(ConfigError, match=r"missing required config key 'scene\.name'"):
        validate({"scene": {"left": [0]}}, SCHEMA)


def test_required_tuple_of_types():
    schema = {"v": Required((int, str))}
    assert validate({"v": 1}, schema) == {"v": 1}
    assert validate({"v": "a"}, schema) == {"v": "a"}
    with pytest.raises(ConfigError, match="expected int or str, got list"):
        validate({"v": [1]}, schema)


def test_choice():
    base = {"scene": {"name": "s"}}
    assert validate({**base, "output": {"format": "npz"}}, SCHEMA)["output"]["format"] == "npz"
    with pytest.raises(
        ConfigError, match=r"'output\.format': invalid value 'vtk'; valid choices: hdf5, npz"
    ):
        validate({**base, "output": {"format": "vtk"}}, SCHEMA)
    schema = {"k": Choice(1, 2, 3, default=2)}
    assert validate({}, schema) == {"k": 2}
    with pytest.raises(ConfigError, match="valid choices: 1, 2, 3"):
        validate({"k": True}, schema)  # True == 1 but is not a valid choice
    with pytest.raises(ValueError):
        Choice("a", "b", default="c")


def test_empty_section_is_free_form():
    schema = {"extra": {}}
    assert validate({}, schema) == {"extra": {}}
    assert validate({"extra": {"anything": 1}}, schema) == {"extra": {"anything": 1}}


# -------------------------------------------------------------- dumping ---


def test_dump_config_roundtrip_and_stable(tmp_path):
    import numpy as np

    cfg = {"z": 1, "a": {"y": [1, 2], "b": np.float64(0.25), "c": (1, 2)}, "m": np.arange(3)}
    text = dump_config(cfg)
    assert text.index("a:") < text.index("m:") < text.index("z:")
    assert yaml.safe_load(text) == {"a": {"b": 0.25, "c": [1, 2], "y": [1, 2]}, "m": [0, 1, 2], "z": 1}
    assert dump_config(yaml.safe_load(text)) == text
    # a dumped config loads back identically through load_config
    p = tmp_path / "d.yaml"
    p.write_text(text)
    assert load_config(p) == yaml.safe_load(text)
