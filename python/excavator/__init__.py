"""excavator: LQG control of hydraulic excavators.

Modules: :mod:`excavator.lqg` (Riccati solvers, LQR / LQI / Kalman gains, discretisation,
Kalman filters), :mod:`excavator.config` (presets and validated TOML configurations),
:mod:`excavator.sim` (the nonlinear backhoe, controllers, closed-loop runs),
:mod:`excavator.trajectory` (the levelling pass), :mod:`excavator.identification`,
:mod:`excavator.metrics`, :mod:`excavator.plotting`, :mod:`excavator.study` (the paper's study),
:mod:`excavator.rod_loops` (the valve hydraulics' inner loops, measured) and the ``excavator``
command line. The numerics live in the compiled Rust core
:mod:`excavator._core`.
"""

from importlib import metadata as _metadata

from .errors import ConfigError, ExcavatorError, RiccatiError, SimulationError

try:
    __version__ = _metadata.version("excavator")
except _metadata.PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = ["ConfigError", "ExcavatorError", "RiccatiError", "SimulationError", "__version__"]
