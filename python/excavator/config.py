"""Machine configurations: the shipped presets and user TOML files, validated by the Rust core.

>>> from excavator import config
>>> cfg = config.load("paper")                  # a preset name, or a path to a TOML file
>>> cfg["links"]["boom"]["mass"]
480.0
>>> quiet = cfg.replace({"noise": {"enabled": False}})

Every value is checked (positive masses and lengths, bore larger than rod, finite numbers, ranges
that make sense) and unknown keys are rejected at any level; errors raise
:class:`excavator.ConfigError` naming the key and the allowed range. SI units; angles in radians
except keys ending ``_deg``. The presets are TOML files in ``excavator/presets/``.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from . import _core
from .errors import ConfigError

__all__ = ["Config", "load", "presets"]


def presets() -> tuple[str, ...]:
    """The names of the shipped presets."""
    return tuple(_core.preset_names())


def _check_finite(value: Any, key: str) -> None:
    """JSON, which carries overrides to the core, has no NaN or infinity: refuse them here."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"configuration error at `{key}`: must be a finite number, got {value}")
    if isinstance(value, Mapping):
        for k, v in value.items():
            _check_finite(v, f"{key}.{k}" if key else str(k))
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            _check_finite(v, f"{key}[{i}]")


def _merge(base: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    merged = dict(base)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


class Config:
    """A validated, immutable configuration.

    Index it like a nested dict (``cfg["hydraulics"]["relief_pressure"]``; you get copies), turn
    it into TOML with :attr:`toml`, and derive variants with :meth:`replace`.
    """

    __slots__ = ("_data", "_toml", "source")

    def __init__(self, toml_text: str, source: str = "<string>"):
        self._toml: str = _core.validate_config(toml_text)
        self._data: dict[str, Any] = json.loads(_core.config_to_json(self._toml))
        self.source = source

    @property
    def toml(self) -> str:
        """The canonical TOML text (what the simulator is built from)."""
        return self._toml

    def to_dict(self) -> dict[str, Any]:
        """A deep copy of the configuration as a dict."""
        return copy.deepcopy(self._data)

    def __getitem__(self, key: str) -> Any:
        return copy.deepcopy(self._data[key])

    def __contains__(self, key: str) -> bool:
        return key in self._data

    def replace(self, overrides: Mapping[str, Any]) -> Config:
        """A new configuration with ``overrides`` merged in (nested mappings merge key by key).

        Raises :class:`excavator.ConfigError` if the result is invalid.
        """
        _check_finite(overrides, "")
        merged = _merge(self._data, overrides)
        text = _core.config_from_json(json.dumps(merged))
        return Config(text, source=f"{self.source} (modified)")

    def __repr__(self) -> str:
        return f"Config(source={self.source!r})"


def load(name_or_path: str | Path | Config) -> Config:
    """A preset by name (see :func:`presets`) or a TOML file by path, validated."""
    if isinstance(name_or_path, Config):
        return name_or_path
    name = str(name_or_path)
    if name in presets():
        return Config(_core.preset_text(name), source=name)
    return Config(_core.load_config(name), source=name)
