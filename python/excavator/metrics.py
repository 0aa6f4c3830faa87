"""The study's metrics, each defined once.

* :func:`fit_percent` — MATLAB ``compare``'s fit, ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)``.
* :func:`levelling_error` — tooth tip minus desired tip at the same time, with the maximum
  absolute value and the RMSE per coordinate (m).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike


def final_value(y: ArrayLike) -> float:
    """The final value of a settled step response: the mean of its last 10 % (at least one
    sample)."""
    y = np.asarray(y, dtype=float)
    return float(np.mean(y[-max(1, len(y) // 10) :]))


def settling_time(t: ArrayLike, y: ArrayLike, t_step: float, band: float) -> float:
    """Time after ``t_step`` (s) at which the response ``y(t)`` last leaves ``final +- band``,
    with the final value from the samples at or after ``t_step`` (:func:`final_value`); 0 if it
    never does."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    after = t >= t_step
    final = final_value(y[after])
    outside = np.nonzero(after & (np.abs(y - final) > band))[0]
    return float(t[outside[-1]] - t_step) if outside.size else 0.0


def fit_percent(y: ArrayLike, y_hat: ArrayLike) -> float:
    """Normalised-RMSE fit in percent, as MATLAB's ``compare`` defines it.

    ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)``: 100 is a perfect fit, 0 is no better than the
    mean, and it is negative for worse. ``y`` and ``y_hat`` have the same shape; for 2-D input
    the norms run over the first axis and one fit per column is returned as an array.
    """
    y = np.asarray(y, dtype=float)
    y_hat = np.asarray(y_hat, dtype=float)
    if y.shape != y_hat.shape:
        raise ValueError(f"y and y_hat must have the same shape, got {y.shape} and {y_hat.shape}")
    if y.shape[0] < 2:
        raise ValueError("fit_percent needs at least two samples")
    spread = np.linalg.norm(y - y.mean(axis=0), axis=0)
    if np.any(spread == 0):
        raise ValueError("fit_percent is undefined for a constant y")
    fit = 100.0 * (1.0 - np.linalg.norm(y - y_hat, axis=0) / spread)
    return float(fit) if np.ndim(fit) == 0 else fit


@dataclass(frozen=True)
class LevellingError:
    """Levelling error statistics (m)."""

    x_max_abs: float
    z_max_abs: float
    x_rmse: float
    z_rmse: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def levelling_error(tip: ArrayLike, tip_desired: ArrayLike) -> tuple[np.ndarray, LevellingError]:
    """``e(t) = tip(t) - tip_desired(t)`` for (N, 2) arrays of (x, z) in m.

    Returns the (N, 2) error and its statistics.
    """
    tip = np.asarray(tip, dtype=float)
    tip_desired = np.asarray(tip_desired, dtype=float)
    if tip.shape != tip_desired.shape or tip.ndim != 2 or tip.shape[1] != 2:
        raise ValueError(
            f"tip and tip_desired must both be (N, 2) arrays, got {tip.shape} and "
            f"{tip_desired.shape}"
        )
    e = tip - tip_desired
    stats = LevellingError(
        x_max_abs=float(np.max(np.abs(e[:, 0]))),
        z_max_abs=float(np.max(np.abs(e[:, 1]))),
        x_rmse=float(np.sqrt(np.mean(e[:, 0] ** 2))),
        z_rmse=float(np.sqrt(np.mean(e[:, 1] ** 2))),
    )
    return e, stats
