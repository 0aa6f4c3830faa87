"""excavator.config as a user writes it: a base and only what differs, KEY=VALUE assignments,
replace with numpy values (and the values it refuses), and the documented listing.

Oracles: the presets by name (``config.load``) and Python's own ``tomllib`` for the listing.
"""

from __future__ import annotations

import pickle
import sys

import excavator
import numpy as np
import pytest
from excavator import _core, config, sim, trajectory

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = pytest.importorskip("tomli")


# --- base = "..." ------------------------------------------------------------------------------


def test_a_file_names_a_base_and_gives_only_what_differs(tmp_path):
    path = tmp_path / "heavy.toml"
    path.write_text('base = "realistic"\n\n[links.boom]\nmass = 600\n', encoding="utf-8")
    cfg = config.load(path)
    expected = config.load("realistic").replace({"links": {"boom": {"mass": 600.0}}})
    assert cfg.to_dict() == expected.to_dict()


def test_a_base_path_is_relative_to_the_file(tmp_path):
    (tmp_path / "machines").mkdir()
    (tmp_path / "machines" / "quiet.toml").write_text(
        'base = "paper"\n[noise]\nenabled = false\n', encoding="utf-8"
    )
    (tmp_path / "study.toml").write_text(
        'base = "machines/quiet.toml"\n[simulation]\ndt = 5e-4\n', encoding="utf-8"
    )
    cfg = config.load(tmp_path / "study.toml")
    assert cfg["noise"]["enabled"] is False
    assert cfg["simulation"]["dt"] == 5e-4
    assert cfg["links"] == config.load("paper")["links"]


def test_a_bad_base_names_the_key(tmp_path):
    path = tmp_path / "loop.toml"
    path.write_text('base = "loop.toml"\n', encoding="utf-8")
    with pytest.raises(excavator.ConfigError, match="`base`"):
        config.load(path)
    path.write_text('base = "paper"\n[links.boom]\nmass = -1\n', encoding="utf-8")
    with pytest.raises(excavator.ConfigError, match=r"links\.boom\.mass"):
        config.load(path)


# --- a table is a table ------------------------------------------------------------------------


def test_an_array_in_place_of_a_table_is_refused(tmp_path):
    path = tmp_path / "array.toml"
    path.write_text(
        'base = "paper"\n[soil]\npaper = [181.3e3, 0.75, 0.1, 0.1, 1, 2, 3, "junk", true]\n',
        encoding="utf-8",
    )
    with pytest.raises(excavator.ConfigError, match=r"soil\.paper.*must be a table"):
        config.load(path)
    with pytest.raises(excavator.ConfigError, match=r"soil\.paper.*must be a table"):
        config.load("realistic").replace({"soil": {"paper": [1.0] * 1_000_000}})


# --- KEY=VALUE ---------------------------------------------------------------------------------


def test_assignments_on_load_and_on_a_config():
    cfg = config.load("paper", sets=["links.boom.mass=600", "soil.model=fee"])
    assert cfg["links"]["boom"]["mass"] == 600.0
    assert cfg["soil"]["model"] == "fee"
    assert "links.boom.mass=600" in cfg.source
    again = config.load("paper").set("links.boom.mass=600", 'soil.model="fee"')
    assert again.to_dict() == cfg.to_dict()
    element = config.load("paper").set("noise.process_psd[1]=2e-3")
    assert element["noise"]["process_psd"][1] == 2e-3


@pytest.mark.parametrize(
    ("assignment", "key"),
    [
        ("links.boom.mass=heavy", "links.boom.mass"),
        ("links.boom=5", "links.boom"),
        ("noise.process_psd[7]=1", "noise.process_psd"),
        ("links.boom.mass", "links.boom.mass"),
    ],
)
def test_bad_assignments_name_the_key(assignment, key):
    with pytest.raises(excavator.ConfigError) as info:
        config.load("paper", sets=[assignment])
    assert f"`{key}" in str(info.value), str(info.value)


def test_assignments_must_be_strings_in_a_list():
    with pytest.raises(TypeError):
        config.load("paper", sets="links.boom.mass=600")
    with pytest.raises(TypeError):
        config.load("paper").set(600)


# --- replace: numpy in, everything else TOML cannot hold out ------------------------------------


def test_replace_accepts_numpy_numbers_and_arrays():
    cfg = config.load("paper").replace(
        {
            "links": {"boom": {"mass": np.float32(500), "com": np.array([1.2, 0.1])}},
            "noise": {"enabled": np.bool_(False), "measurement_variance": np.full(3, 2e-6)},
            "paper": {"design": {"K_printed": np.zeros((3, 6))}},
            "simulation": {"joint_damping": (np.int64(1), 2, 3.5)},
        }
    )
    assert cfg["links"]["boom"]["mass"] == 500.0
    assert cfg["links"]["boom"]["com"] == [1.2, 0.1]
    assert cfg["noise"]["enabled"] is False
    assert cfg["noise"]["measurement_variance"] == [2e-6] * 3
    assert cfg["paper"]["design"]["K_printed"] == [[0.0] * 6] * 3
    assert cfg["simulation"]["joint_damping"] == [1.0, 2.0, 3.5]


@pytest.mark.parametrize("overrides", [None, "links", [("links", 1)], {"links"}, 3.0], ids=repr)
def test_replace_needs_a_mapping(overrides):
    with pytest.raises(TypeError, match="mapping"):
        config.load("paper").replace(overrides)


@pytest.mark.parametrize(
    ("value", "key"),
    [
        (None, "links.boom.mass"),
        ({1.0, 2.0}, "links.boom.mass"),
        (object(), "links.boom.mass"),
        (1 + 2j, "links.boom.mass"),
        (np.complex128(1), "links.boom.mass"),
        ([1.0, None], "links.boom.mass[1]"),
    ],
    ids=["None", "set", "object", "complex", "numpy-complex", "None-in-list"],
)
def test_replace_refuses_what_toml_cannot_hold_naming_the_key(value, key):
    with pytest.raises(TypeError) as info:
        config.load("paper").replace({"links": {"boom": {"mass": value}}})
    assert f"`{key}`" in str(info.value), str(info.value)


def test_replace_refuses_keys_that_are_not_strings():
    with pytest.raises(TypeError, match="links"):
        config.load("paper").replace({"links": {1: {"mass": 500.0}}})


def test_replace_huge_integer_names_the_key():
    with pytest.raises(excavator.ConfigError, match=r"links\.boom\.mass"):
        config.load("paper").replace({"links": {"boom": {"mass": 2**70}}})


# --- the object ----------------------------------------------------------------------------------


def test_a_config_wraps_the_validated_core_object_that_the_bindings_take():
    cfg = config.load("paper")
    assert isinstance(cfg._rust, _core.Config)
    with pytest.raises(TypeError):
        _core.Simulator(cfg.toml)  # text is not a configuration any more
    assert sim.Simulator(cfg).config is cfg


def test_a_config_pickles():
    cfg = config.load("realistic").replace({"links": {"boom": {"mass": 500.0}}})
    again = pickle.loads(pickle.dumps(cfg))
    assert again.to_dict() == cfg.to_dict() and again.source == cfg.source


@pytest.mark.parametrize("name", config.presets())
def test_dict_keys_follow_the_preset_file(name):
    expected = tomllib.loads(_core.preset_text(name))
    got = config.load(name).to_dict()
    assert list(got) == list(expected)
    assert list(got["hydraulics"]) == list(expected["hydraulics"])


@pytest.mark.parametrize("name", config.presets())
def test_annotated_listing_is_the_configuration(name):
    cfg = config.load(name)
    text = cfg.annotated_toml()
    assert tomllib.loads(text) == cfg.to_dict()
    assert "# kg; positive, in [0.001, 1e5]\nmass = 480.0" in text


def test_levelling_out_of_reach_names_the_keys():
    far = config.load("paper", sets=["levelling.x_start=9.0"])
    with pytest.raises(ValueError, match=r"levelling\.x_start.*links\.boom\.length"):
        trajectory.levelling(far)
    with pytest.raises(ValueError, match=r"levelling\.x_start"):
        sim.Simulator(far)


# --- the command line --------------------------------------------------------------------------


def _subcommands(parser):
    """Every (name, parser) of the command line, nested ones included."""
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield name, sub
                yield from _subcommands(sub)


def test_every_command_with_a_preset_takes_set():
    from excavator import cli

    commands = dict(_subcommands(cli.build_parser()))
    with_preset = [n for n, p in commands.items() if "--preset" in p._option_string_actions]
    assert {"levelling", "identify", "rod-loops", "tune-rod-loop", "show"} <= set(with_preset)
    for name in with_preset:
        assert "--set" in commands[name]._option_string_actions, name


def test_config_show_prints_the_resolved_configuration_documented(capsys):
    from excavator import cli

    argv = ["config", "show", "--preset", "realistic", "--set", "links.boom.mass=600"]
    assert cli.main([*argv, "--set", "soil.model=fee"]) == 0
    text = capsys.readouterr().out
    expected = config.load("realistic", sets=["links.boom.mass=600", "soil.model=fee"])
    assert tomllib.loads(text) == expected.to_dict()
    assert "# Pa; positive, in [1e5, 1e8]\nrelief_pressure = 20000000.0" in text


def test_config_show_of_a_file_with_a_base(tmp_path, capsys):
    from excavator import cli

    path = tmp_path / "light.toml"
    path.write_text('base = "paper"\n[links.stick]\nmass = 250\n', encoding="utf-8")
    assert cli.main(["config", "show", "--config", str(path)]) == 0
    shown = tomllib.loads(capsys.readouterr().out)
    assert shown["links"]["stick"]["mass"] == 250.0
    assert shown["links"]["boom"] == config.load("paper")["links"]["boom"]


def test_config_presets_lists_them(capsys):
    from excavator import cli

    assert cli.main(["config", "presets"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == list(config.presets())
    assert "valve" in lines[1]


def test_a_bad_set_exits_2_with_one_line_naming_the_key(capsys):
    from excavator import cli

    assert cli.main(["config", "show", "--set", "links.boom.mass=-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "links.boom.mass" in err[0], err


def test_set_reaches_the_commands_configuration():
    from excavator import cli

    args = cli.build_parser().parse_args(
        ["identify", "--preset", "realistic", "--set", "noise.enabled=false"]
    )
    cfg = cli._config_of(args)
    assert cfg["noise"]["enabled"] is False
    assert cfg["hydraulics"]["model"] == "valve"
    plain = cli.build_parser().parse_args(["identify", "--preset", "realistic"])
    assert cli._config_of(plain) == "realistic"  # no assignment: the name, as the study reports it
