"""The configuration on the command line: the ``--set KEY=VALUE`` option shared by every command
that takes ``--preset`` / ``--config``, and the ``excavator config`` command.

* ``excavator config show [--preset NAME | --config FILE] [--set KEY=VALUE ...]`` prints the
  resolved configuration as TOML, each key preceded by its documentation, unit and allowed values
  (the output is itself a valid configuration file).
* ``excavator config presets`` lists the shipped presets.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from . import _core
from .config import Config, load, presets

SET_HELP = (
    "assign one configuration key (repeatable), validated like a file: a dotted key and a TOML "
    "value, e.g. --set links.boom.mass=600 --set noise.process_psd[1]=2e-3 --set soil.model=fee. "
    "A value that is not TOML is taken as a string, so quotes are needed only for a string that "
    "reads as a number or boolean, and then for the shell too: --set 'machine.name=\"600\"'"
)


def add_set_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", dest="set", help=SET_HELP
    )


def with_sets(name_or_path: str, args: argparse.Namespace) -> str | Config:
    """The preset name or path itself, or, with ``--set``, the configuration they give."""
    sets = getattr(args, "set", None) or []
    return load(name_or_path, sets=sets) if sets else name_or_path


def _summary(name: str) -> str:
    """The first comment line of a preset file, without the ``# Preset `name`:`` prefix."""
    first = _core.preset_text(name).splitlines()[0].lstrip("# ")
    return first.split(": ", 1)[-1] if first.startswith("Preset") else first


def add_config_command(
    sub,
    parser_class: type[argparse.ArgumentParser],
    add_config_arguments: Callable[[argparse.ArgumentParser], None],
    config_of: Callable[[argparse.Namespace], str | Config],
) -> None:
    """Register ``excavator config show`` and ``excavator config presets`` under ``sub``."""
    command = sub.add_parser("config", help="show a resolved configuration or list the presets")
    actions = command.add_subparsers(
        dest="config_command", required=True, parser_class=parser_class
    )
    show = actions.add_parser(
        "show", help="print the resolved configuration, every key documented (valid TOML)"
    )
    add_config_arguments(show)

    def _show(args: argparse.Namespace) -> int:
        cfg = load(config_of(args))
        print(f"# excavator config show: {cfg.source}")
        print(cfg.annotated_toml(), end="")
        return 0

    show.set_defaults(run=_show)
    listing = actions.add_parser("presets", help="list the shipped presets")

    def _presets(args: argparse.Namespace) -> int:
        for name in presets():
            print(f"{name:<12}{_summary(name)}")
        return 0

    listing.set_defaults(run=_presets)
