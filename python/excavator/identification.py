"""Identification of the paper's joint model ``1/(m s^2 + b s + c)`` from step responses.

The response of the model to the measured input is computed exactly at the sampling instants
(zero-order hold of the sampled input), and ``m, b, c`` are fitted by SciPy's nonlinear least
squares in logarithmic coordinates (they are positive and span four decades). Standard errors
come from the Gauss–Newton covariance ``s^2 (J'J)^-1`` at the optimum, ``s^2 = RSS / (N - 3)``.
The fit is MATLAB ``compare``'s (:func:`excavator.metrics.fit_percent`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize, signal

from . import lqg
from .design import joint_model
from .metrics import fit_percent

Array = NDArray[np.float64]


@dataclass(frozen=True)
class JointFit:
    """A fitted joint model ``1/(m s^2 + b s + c)`` with its statistics."""

    m: float
    b: float
    c: float
    m_se: float
    b_se: float
    c_se: float
    fit_percent: float
    t: Array = field(repr=False)
    u: Array = field(repr=False)
    y: Array = field(repr=False)
    y_model: Array = field(repr=False)

    @property
    def natural_frequency(self) -> float:
        """omega_n = sqrt(c / m) in rad/s."""
        return float(np.sqrt(self.c / self.m))

    @property
    def damping_ratio(self) -> float:
        """zeta = b / (2 sqrt(m c))."""
        return float(self.b / (2.0 * np.sqrt(self.m * self.c)))

    def summary(self) -> dict[str, float]:
        return {
            "m": self.m,
            "b": self.b,
            "c": self.c,
            "m_se": self.m_se,
            "b_se": self.b_se,
            "c_se": self.c_se,
            "fit_percent": self.fit_percent,
            "natural_frequency_rad_s": self.natural_frequency,
            "damping_ratio": self.damping_ratio,
        }


def simulate_joint_model(m: float, b: float, c: float, t: ArrayLike, u: ArrayLike) -> Array:
    """Response of ``1/(m s^2 + b s + c)`` from rest to the input ``u`` held between samples
    (uniform sample times ``t``)."""
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    dt = _uniform_step(t)
    A, B, C = joint_model(m, b, c)
    Ad, Bd = lqg.c2d(A, B, dt)
    num, den = signal.ss2tf(Ad, Bd, C, np.zeros((1, 1)))
    return signal.lfilter(num[0], den, u)


def _uniform_step(t: Array) -> float:
    if t.ndim != 1 or t.size < 3:
        raise ValueError("t must be a 1-D array of at least 3 sample times")
    steps = np.diff(t)
    dt = float(steps.mean())
    if not (dt > 0 and np.allclose(steps, dt, rtol=1e-6, atol=0)):
        raise ValueError("t must be uniformly spaced and increasing")
    return dt


def _initial_guess(t: Array, u: Array, y: Array) -> tuple[float, float, float]:
    """c from the static gain, omega_n from the 63 % time of a critically damped response."""
    du = u[-1] - u[0] if u[-1] != u[0] else np.max(np.abs(u))
    dy = y[-1] - y[0] if y[-1] != y[0] else np.max(np.abs(y))
    c = abs(du / dy) if dy != 0 else 1.0
    start = np.argmax(np.abs(u - u[0]) > 0.5 * abs(du)) if du != 0 else 0
    reached = np.nonzero(np.abs(y - y[0]) >= 0.63 * abs(dy))[0]
    t63 = t[reached[0]] - t[start] if reached.size else (t[-1] - t[0]) / 3
    omega = 2.15 / max(t63, t[1] - t[0])
    m = c / omega**2
    return m, 2.0 * np.sqrt(m * c), c


def fit_second_order(t: ArrayLike, u: ArrayLike, y: ArrayLike) -> JointFit:
    """Fit ``1/(m s^2 + b s + c)`` to the response ``y`` of the input ``u``.

    Parameters
    ----------
    t : (N,) array_like
        Uniform sample times (s).
    u, y : (N,) array_like
        Input (desired joint angle) and output (actual joint angle), both as deviations from the
        initial equilibrium (rad); the system starts at rest.

    Returns
    -------
    JointFit
    """
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if not (t.shape == u.shape == y.shape):
        raise ValueError(f"t, u and y must have one shape, got {t.shape}, {u.shape}, {y.shape}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ValueError("u and y must be finite")
    _uniform_step(t)

    def residual(log_p: Array) -> Array:
        m, b, c = np.exp(log_p)
        return simulate_joint_model(m, b, c, t, u) - y

    x0 = np.log(_initial_guess(t, u, y))
    result = optimize.least_squares(residual, x0, method="lm", xtol=1e-12, ftol=1e-12)
    m, b, c = np.exp(result.x)
    y_model = y + result.fun
    dof = max(y.size - 3, 1)
    s2 = float(result.fun @ result.fun) / dof
    jtj = result.jac.T @ result.jac
    try:
        cov_log = s2 * np.linalg.inv(jtj)
        se = np.exp(result.x) * np.sqrt(np.maximum(np.diag(cov_log), 0.0))
    except np.linalg.LinAlgError:
        se = np.full(3, np.inf)
    return JointFit(
        m=float(m),
        b=float(b),
        c=float(c),
        m_se=float(se[0]),
        b_se=float(se[1]),
        c_se=float(se[2]),
        fit_percent=fit_percent(y, y_model),
        t=t,
        u=u,
        y=y,
        y_model=y_model,
    )
