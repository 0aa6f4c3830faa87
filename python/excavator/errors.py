"""The exceptions of the package, in one hierarchy.

``ExcavatorError`` is the base of everything the package raises on purpose. Malformed input
raises the built-in ``ValueError`` (or ``TypeError`` for complex data), as numpy and scipy do.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ConfigError", "ExcavatorError", "RiccatiError", "SimulationError"]


class ExcavatorError(Exception):
    """Base class of the package's own exceptions."""


class RiccatiError(ExcavatorError, np.linalg.LinAlgError):
    """A Riccati equation has no stabilising solution; the message says why (not
    stabilisable, not detectable, eigenvalues on the imaginary axis or the unit circle)."""


class ConfigError(ExcavatorError, ValueError):
    """A configuration value is missing, unknown or out of range; the message names the key."""


class SimulationError(ExcavatorError, RuntimeError):
    """A simulation diverged; the message says when and in which state."""
