"""excavator.config: the shipped presets, Config.replace, and every configuration error.

Oracles: the preset TOML files parsed by Python's own ``tomllib`` (not the Rust parser), and the
project's reference machine ``docs/reference/boreks2201.toml``.
"""

from __future__ import annotations

import importlib.resources
import math
import re
import sys
from pathlib import Path

import excavator
import numpy as np
import pytest
from excavator import config

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = pytest.importorskip("tomli")

PRESETS = ("paper", "realistic")
REFERENCE = Path(__file__).resolve().parents[1] / "docs" / "reference" / "boreks2201.toml"


def preset_file(name: str):
    return importlib.resources.files("excavator") / "presets" / f"{name}.toml"


def assert_same_tree(a, b, path=""):
    """Recursive equality of two parsed TOML trees (ints and floats compare by value)."""
    if isinstance(b, dict):
        assert isinstance(a, dict), path
        assert set(a) == set(b), f"{path}: keys {sorted(set(a) ^ set(b))}"
        for key in b:
            assert_same_tree(a[key], b[key], f"{path}.{key}")
    elif isinstance(b, list | tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same_tree(x, y, f"{path}[{i}]")
    elif isinstance(b, float | int) and not isinstance(b, bool):
        assert a == pytest.approx(b, rel=1e-15, abs=0.0), path
    else:
        assert a == b, path


# --- presets -------------------------------------------------------------------------------------


def test_preset_names():
    assert set(config.presets()) == set(PRESETS)


@pytest.mark.parametrize("name", PRESETS)
def test_preset_loads_and_matches_its_toml_file(name):
    cfg = config.load(name)
    assert isinstance(cfg, config.Config)
    # Independent parser: every value of the shipped file, and nothing else, is in the config.
    expected = tomllib.loads(preset_file(name).read_text(encoding="utf-8"))
    assert_same_tree(cfg.to_dict(), expected)


def test_presets_differ_in_actuator_model():
    assert config.load("paper")["hydraulics"]["model"] == "servo"
    assert config.load("realistic")["hydraulics"]["model"] == "valve"
    assert "servo" in config.load("paper")["hydraulics"]
    assert "valve" in config.load("realistic")["hydraulics"]


@pytest.mark.parametrize("name", PRESETS)
def test_presets_carry_the_reference_machine_verbatim(name):
    ref = tomllib.loads(REFERENCE.read_text(encoding="utf-8"))
    cfg = config.load(name).to_dict()
    for section in ("machine", "links", "joint_limits_deg", "cylinders", "levelling", "paper"):
        assert_same_tree(cfg[section], ref[section], section)
    # hydraulics: the reference keys, the simulator adds its own
    for key, value in ref["hydraulics"].items():
        assert cfg["hydraulics"][key] == value
    assert_same_tree(cfg["soil"]["paper"], ref["soil"]["paper"], "soil.paper")


@pytest.mark.parametrize("name", PRESETS)
def test_preset_files_are_shipped_in_the_package(name):
    resource = preset_file(name)
    assert resource.is_file()
    text = resource.read_text(encoding="utf-8")
    assert "[links.boom]" in text
    # The file is a loadable configuration, identical to the preset by name.
    with importlib.resources.as_file(resource) as path:
        from_path = config.load(path)
    assert from_path.to_dict() == config.load(name).to_dict()


def test_load_accepts_str_path_and_config(tmp_path):
    text = preset_file("paper").read_text(encoding="utf-8")
    p = tmp_path / "machine.toml"
    p.write_text(text, encoding="utf-8")
    a = config.load(str(p))
    b = config.load(p)
    assert a.to_dict() == b.to_dict() == config.load("paper").to_dict()
    assert config.load(a) is a


def test_toml_round_trip():
    cfg = config.load("realistic")
    again = config.Config(cfg.toml)
    assert again.to_dict() == cfg.to_dict()


# --- Config is immutable; replace merges ----------------------------------------------------


def test_indexing_returns_copies():
    cfg = config.load("paper")
    links = cfg["links"]
    links["boom"]["mass"] = 1.0
    cfg.to_dict()["links"]["boom"]["mass"] = 2.0
    assert cfg["links"]["boom"]["mass"] == 480.0
    assert "links" in cfg and "nonsense" not in cfg


def test_replace_merges_nested_and_keeps_the_rest():
    cfg = config.load("paper")
    new = cfg.replace({"links": {"boom": {"mass": 500.0}}, "noise": {"enabled": False}})
    d0, d1 = cfg.to_dict(), new.to_dict()
    assert d1["links"]["boom"]["mass"] == 500.0
    assert d1["noise"]["enabled"] is False
    # siblings of the replaced keys survive the merge
    assert d1["links"]["boom"]["length"] == d0["links"]["boom"]["length"]
    assert d1["links"]["boom"]["com"] == d0["links"]["boom"]["com"]
    assert d1["links"]["stick"] == d0["links"]["stick"]
    assert d1["noise"]["measurement_variance"] == d0["noise"]["measurement_variance"]
    # nothing else changed
    for key in d0:
        if key not in ("links", "noise"):
            assert d1[key] == d0[key], key
    # the original is untouched
    assert cfg["links"]["boom"]["mass"] == 480.0
    assert cfg["noise"]["enabled"] is True


def test_replace_chains_and_accepts_whole_lists():
    cfg = config.load("paper").replace({"simulation": {"joint_damping": [1.0, 2.0, 3.0]}})
    cfg = cfg.replace({"simulation": {"dt": 2e-4}})
    sim = cfg["simulation"]
    assert sim["joint_damping"] == [1.0, 2.0, 3.0]
    assert sim["dt"] == 2e-4
    assert sim["gravity"] == 9.81


def test_replace_with_integer_for_float():
    cfg = config.load("paper").replace({"links": {"boom": {"mass": 481}}})
    assert cfg["links"]["boom"]["mass"] == 481.0


# --- configuration errors -------------------------------------------------------------------

# (overrides, text the message must contain: the key)
BAD = {
    "unknown top-level key": ({"bogus": 1}, "bogus"),
    "unknown nested key": ({"links": {"boom": {"colour": "red"}}}, "colour"),
    "unknown deeply nested key": ({"hydraulics": {"servo": {"omega": 1.0}}}, "omega"),
    "negative mass": ({"links": {"boom": {"mass": -1.0}}}, "links.boom.mass"),
    "zero mass": ({"links": {"stick": {"mass": 0.0}}}, "links.stick.mass"),
    "negative length": ({"links": {"bucket": {"length": -0.85}}}, "links.bucket.length"),
    "bore below rod": ({"cylinders": {"boom": {"bore": 0.05}}}, "cylinders.boom"),
    "bore equal to rod": ({"cylinders": {"stick": {"bore": 0.05}}}, "cylinders.stick"),
    "bucket bore below rod": (
        {"cylinders": {"bucket": {"rod_diameter": 0.1}}},
        "cylinders.bucket",
    ),
    "reversed joint limits": (
        {"joint_limits_deg": {"theta1": [45.0, -65.0]}},
        "joint_limits_deg.theta1",
    ),
    "negative step": ({"simulation": {"dt": -1e-4}}, "simulation.dt"),
    "negative variance": (
        {"noise": {"measurement_variance": [-1.0, 1e-6, 1e-6]}},
        "noise.measurement_variance",
    ),
    "tank above relief": ({"hydraulics": {"tank_pressure": 3e6, "relief_pressure": 2e6}}, "tank"),
    "unknown enum value": ({"soil": {"model": "quicksand"}}, "quicksand"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_replace_rejects_bad_values_naming_the_key(case):
    overrides, key = BAD[case]
    cfg = config.load("paper")
    with pytest.raises(excavator.ConfigError) as info:
        cfg.replace(overrides)
    assert key in str(info.value), str(info.value)


# The valve section exists in the realistic preset.
VALVE_BAD = {
    "negative velocity feedback": (
        {"velocity_feedback": [-1.0, 0.0, 0.0]},
        "hydraulics.valve.velocity_feedback[0]",
    ),
    "velocity feedback of two cylinders": ({"velocity_feedback": [1.0, 2.0]}, "velocity_feedback"),
    "area-matched edges not a boolean": ({"area_matched_edges": "yes"}, "area_matched_edges"),
    "negative spool time constant": (
        {"spool_time_constant": -0.005},
        "hydraulics.valve.spool_time_constant",
    ),
    "huge pressure feedback": (
        {"pressure_feedback": [1.0, 0.0, 0.0]},
        "hydraulics.valve.pressure_feedback[0]",
    ),
}


@pytest.mark.parametrize("case", list(VALVE_BAD), ids=list(VALVE_BAD))
def test_valve_values_rejected_naming_the_key(case):
    overrides, key = VALVE_BAD[case]
    with pytest.raises(excavator.ConfigError) as info:
        config.load("realistic").replace({"hydraulics": {"valve": overrides}})
    assert key in str(info.value), str(info.value)


def test_valve_defaults_for_the_new_keys():
    """A valve section written before velocity_feedback and area_matched_edges existed still
    loads: no velocity feedback, four equal metering edges."""
    text = config.load("realistic").toml
    kept = [
        line
        for line in text.splitlines()
        if not line.startswith(("velocity_feedback", "area_matched_edges"))
    ]
    valve = config.Config("\n".join(kept))["hydraulics"]["valve"]
    assert valve["velocity_feedback"] == [0.0, 0.0, 0.0]
    assert valve["area_matched_edges"] is False


def test_range_errors_state_the_allowed_range():
    with pytest.raises(excavator.ConfigError) as info:
        config.load("paper").replace({"links": {"boom": {"mass": -1.0}}})
    message = str(info.value)
    assert re.search(r"\[[^\]]+,[^\]]+\]", message), message  # "[lo, hi]"
    assert "-1" in message  # and the offending value


def test_config_error_is_a_value_error():
    assert issubclass(excavator.ConfigError, ValueError)
    assert issubclass(excavator.ConfigError, excavator.ExcavatorError)
    with pytest.raises(ValueError):
        config.load("paper").replace({"links": {"boom": {"mass": -1.0}}})


@pytest.mark.parametrize(
    "overrides",
    [
        {"hydraulics": {"relief_pressure": math.nan}},
        {"links": {"boom": {"length": math.inf}}},
        {"links": {"boom": {"mass": "heavy"}}},
        {"links": {"boom": {"mass": True}}},
        {"links": {"boom": {"com": 1.0}}},
        {"links": {"boom": {"com": [1.0, 2.0, 3.0]}}},
    ],
    ids=["nan", "inf", "string", "bool", "scalar-for-list", "list-too-long"],
)
def test_replace_rejects_non_finite_and_wrong_types(overrides):
    with pytest.raises(excavator.ConfigError):
        config.load("paper").replace(overrides)


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"hydraulics": {"relief_pressure": math.nan}}, "relief_pressure"),
        ({"links": {"boom": {"length": math.inf}}}, "length"),
    ],
    ids=["nan", "inf"],
)
def test_replace_non_finite_names_the_key(overrides, key):
    with pytest.raises(excavator.ConfigError) as info:
        config.load("paper").replace(overrides)
    assert key in str(info.value), str(info.value)


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"links": {"boom": {"mass": "heavy"}}}, "mass"),
        ({"links": {"boom": {"com": [1.0, 2.0, 3.0]}}}, "com"),
    ],
    ids=["string-for-float", "list-too-long"],
)
def test_replace_wrong_type_names_the_key(overrides, key):
    with pytest.raises(excavator.ConfigError) as info:
        config.load("paper").replace(overrides)
    assert key in str(info.value), str(info.value)


# --- errors from TOML files ----------------------------------------------------------------


def write_variant(tmp_path: Path, old: str, new: str) -> Path:
    text = preset_file("paper").read_text(encoding="utf-8")
    assert old in text
    p = tmp_path / "variant.toml"
    p.write_text(text.replace(old, new, 1), encoding="utf-8")
    return p


FILE_BAD = {
    "nan": ("relief_pressure = 20.0e6", "relief_pressure = nan", "hydraulics.relief_pressure"),
    "inf": ("mass = 480.0", "mass = inf", "links.boom.mass"),
    "negative": ("mass = 480.0", "mass = -480.0", "links.boom.mass"),
    "unknown key": ("mass = 480.0", "mass = 480.0\ncolour = 1", "colour"),
    "missing key": ("mass = 480.0", "", "mass"),
    "bore <= rod": ("bore = 0.110", "bore = 0.050", "cylinders.boom"),
}


@pytest.mark.parametrize("case", list(FILE_BAD), ids=list(FILE_BAD))
def test_bad_file_values_name_the_key(tmp_path, case):
    old, new, key = FILE_BAD[case]
    path = write_variant(tmp_path, old, new)
    with pytest.raises(excavator.ConfigError) as info:
        config.load(path)
    assert key in str(info.value), str(info.value)


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        pytest.param("mass = 480.0", 'mass = "heavy"', "mass", id="type"),
        pytest.param("com = [1.25, 0.10]", "com = [1.25]", "com", id="short"),
    ],
)
def test_bad_file_types_name_the_key(tmp_path, old, new, key):
    path = write_variant(tmp_path, old, new)
    with pytest.raises(excavator.ConfigError) as info:
        config.load(path)
    message = str(info.value)
    assert "line" in message  # where, at least
    assert key in message, message


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("com = [1.25, 0.10]", "com = [1.25, 0.10, 7.0]", "com"),
        ("theta1 = [-65.0, 45.0]", "theta1 = [-65.0, 45.0, 99.0]", "theta1"),
    ],
    ids=["com", "joint-limit"],
)
def test_file_array_too_long_is_rejected(tmp_path, old, new, key):
    path = write_variant(tmp_path, old, new)
    with pytest.raises(excavator.ConfigError) as info:
        config.load(path)
    assert key in str(info.value), str(info.value)


@pytest.mark.parametrize(
    ("old", "new"),
    [("[hydraulics]", "[hydraulics"), ('model = "servo"', "model = = servo"), ("]", "")],
    ids=["unclosed-table", "double-equals", "unclosed-array"],
)
def test_malformed_toml_file(tmp_path, old, new):
    path = write_variant(tmp_path, old, new)
    with pytest.raises(excavator.ConfigError) as info:
        config.load(path)
    message = str(info.value)
    assert "TOML" in message and "line" in message, message


def test_toml_string_with_garbage():
    with pytest.raises(excavator.ConfigError):
        config.Config("this is = = not toml")
    with pytest.raises(excavator.ConfigError):
        config.Config("")  # every section is missing


def test_missing_file(tmp_path):
    missing = tmp_path / "nope" / "machine.toml"
    with pytest.raises(excavator.ConfigError) as info:
        config.load(missing)
    assert str(missing) in str(info.value)


def test_unknown_preset_name_is_an_error():
    with pytest.raises(excavator.ConfigError) as info:
        config.load("paperr")
    assert "paperr" in str(info.value)


def test_directory_is_not_a_config(tmp_path):
    with pytest.raises(excavator.ConfigError):
        config.load(tmp_path)


def test_replace_keeps_every_float_bit_for_bit():
    """Overrides travel to Rust as JSON and back as TOML: each value comes back as the same double
    (serde_json's default float parser was off by one ulp for some, e.g. 1.8731423913063854e-08)."""
    base = config.load("realistic")
    rng = np.random.default_rng(0)
    values = [1.8731423913063854e-08, *rng.uniform(1e-9, 1e-6, 500)]
    for x in values:
        c = base.replace(
            {
                "hydraulics": {"valve": {"pressure_feedback": [4.85e-8, float(x), 1e-7]}},
                "links": {"boom": {"mass": float(x * 1e9)}},
            }
        )
        assert c["hydraulics"]["valve"]["pressure_feedback"][1] == x
        assert c["links"]["boom"]["mass"] == float(x * 1e9)
