"""Machine configurations: the shipped presets and user TOML files, validated by the Rust core.

>>> from excavator import config
>>> cfg = config.load("paper")                  # a preset name, or a path to a TOML file
>>> cfg["links"]["boom"]["mass"]
480.0
>>> quiet = cfg.replace({"noise": {"enabled": False}})
>>> heavy = config.load("paper", sets=["links.boom.mass=600"])

A file may start with ``base = "realistic"`` (a preset name, or a path relative to the file) and
then give only the keys that differ; tables merge key by key. Every value is checked (positive
masses and lengths, bore larger than rod, finite numbers, ranges that make sense), unknown keys
are rejected at any level, and a table must be a table; errors raise
:class:`excavator.ConfigError` naming the key and the allowed range. SI units; angles in radians
except keys ending ``_deg``. Every key, its unit and its range: ``docs/configuration.md``, or
:meth:`Config.annotated_toml`. The presets are TOML files in ``excavator/presets/``.

A :class:`Config` wraps the validated Rust structure; the simulator, the runner and the
kinematics take it as it is, without reading TOML again.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from . import _core

__all__ = ["Config", "load", "presets"]


def presets() -> tuple[str, ...]:
    """The names of the shipped presets."""
    return tuple(_core.preset_names())


def _plain(value: Any) -> Any:
    """``value`` with numpy numbers and arrays as Python numbers and lists, and mappings as dicts.
    Anything else passes unchanged: the core refuses what TOML cannot hold, naming its key."""
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _assignments(sets: Iterable[str]) -> list[str]:
    if isinstance(sets, str):
        raise TypeError(f"sets must be a list of KEY=VALUE strings, got the string {sets!r}")
    sets = list(sets)
    for s in sets:
        if not isinstance(s, str):
            raise TypeError(f"an assignment must be a KEY=VALUE string, got {s!r}")
    return sets


class Config:
    """A validated, immutable configuration.

    Index it like a nested dict (``cfg["hydraulics"]["relief_pressure"]``; you get copies), turn
    it into TOML with :attr:`toml` (or :meth:`annotated_toml`, documented), and derive variants
    with :meth:`replace` and :meth:`set`.
    """

    __slots__ = ("_data", "_rust", "source")

    def __init__(self, toml_text: str, source: str = "<string>"):
        self._rust = _core.Config.from_toml(toml_text)
        self._data: dict[str, Any] | None = None
        self.source = source

    @classmethod
    def _wrap(cls, rust: _core.Config, source: str) -> Config:
        cfg = cls.__new__(cls)
        cfg._rust = rust
        cfg._data = None
        cfg.source = source
        return cfg

    @property
    def toml(self) -> str:
        """The canonical TOML text."""
        return self._rust.to_toml()

    def annotated_toml(self) -> str:
        """TOML with every key's documentation, unit and allowed values as comments."""
        return self._rust.annotated_toml()

    def _dict(self) -> dict[str, Any]:
        if self._data is None:
            self._data = self._rust.to_dict()
        return self._data

    def to_dict(self) -> dict[str, Any]:
        """A deep copy of the configuration as a dict."""
        return copy.deepcopy(self._dict())

    def __getitem__(self, key: str) -> Any:
        return copy.deepcopy(self._dict()[key])

    def __contains__(self, key: str) -> bool:
        return key in self._dict()

    def replace(self, overrides: Mapping[str, Any]) -> Config:
        """A new configuration with ``overrides`` merged in (nested mappings merge key by key; a
        table stays a table). Values are numbers (numpy's too), strings, booleans, sequences
        (numpy arrays too) and mappings; anything else raises ``TypeError`` naming the key.

        Raises :class:`excavator.ConfigError` if the result is invalid.
        """
        if not isinstance(overrides, Mapping):
            raise TypeError(
                "overrides must be a mapping of configuration keys, such as "
                f"{{'links': {{'boom': {{'mass': 500.0}}}}}}, got {type(overrides).__name__}"
            )
        return Config._wrap(self._rust.replace(_plain(overrides)), f"{self.source} (modified)")

    def set(self, *assignments: str) -> Config:
        """A new configuration with ``KEY=VALUE`` assignments applied (``"links.boom.mass=600"``,
        ``"noise.process_psd[1]=2e-3"``, ``"soil.model=fee"``): dotted keys, TOML values; a value
        that is not TOML is a string."""
        sets = _assignments(assignments)
        if not sets:
            return self
        return Config._wrap(self._rust.with_sets(sets), f"{self.source} with {', '.join(sets)}")

    def __reduce__(self):
        return (Config, (self.toml, self.source))

    def __repr__(self) -> str:
        return f"Config(source={self.source!r})"


def load(name_or_path: str | os.PathLike | Config, *, sets: Iterable[str] = ()) -> Config:
    """A preset by name (see :func:`presets`) or a TOML file by path, validated, with the
    ``KEY=VALUE`` assignments ``sets`` applied (see :meth:`Config.set`)."""
    sets = _assignments(sets)
    if isinstance(name_or_path, Config):
        return name_or_path.set(*sets)
    name = os.fspath(name_or_path) if isinstance(name_or_path, os.PathLike) else str(name_or_path)
    source = f"{name} with {', '.join(sets)}" if sets else name
    return Config._wrap(_core.Config.load(name, sets), source)
