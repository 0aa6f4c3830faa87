"""excavator: LQG control of hydraulic excavators.

Subpackages: :mod:`excavator.lqg` (Riccati solvers, LQR/LQI/Kalman gains, discretisation,
Kalman filters). The numerics live in the compiled Rust core :mod:`excavator._core`.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from .errors import ConfigError, ExcavatorError, RiccatiError, SimulationError

try:
    __version__ = version("excavator")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = ["ConfigError", "ExcavatorError", "RiccatiError", "SimulationError", "__version__"]
