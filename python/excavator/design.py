"""The linear joint model of the paper and the LQG design built on it.

:func:`design` takes the model (``{joint: (m, b, c)}``, Table 1 of the configuration by default)
and the weights of the configuration's ``[paper.design]`` section.

Each joint i is ``G_i(s) = 1/(m_i s^2 + b_i s + c_i)`` from desired to actual joint angle; the arm
model stacks them with states ``[th1, w1, th2, w2, th3, w3]`` (rad, rad/s), inputs the desired
joint angles (rad) and outputs the measured angles.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from . import lqg, paper
from .config import Config, load

Array = NDArray[np.float64]


def joint_model(m: float, b: float, c: float) -> tuple[Array, Array, Array]:
    """State space of ``1/(m s^2 + b s + c)``: ``A = [[0, 1], [-c/m, -b/m]]``, ``B = [0, 1/m]'``,
    ``C = [1, 0]`` (equation 5 of the paper)."""
    for name, value in (("m", m), ("b", b), ("c", c)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite positive number, got {value}")
    A = np.array([[0.0, 1.0], [-c / m, -b / m]])
    B = np.array([[0.0], [1.0 / m]])
    C = np.array([[1.0, 0.0]])
    return A, B, C


def arm_model(table: Mapping[str, tuple[float, float, float]]) -> tuple[Array, Array, Array]:
    """The block-diagonal arm model of section 4.2 from ``{joint: (m, b, c)}`` in the order
    boom, stick, bucket."""
    n = len(paper.JOINTS)
    A = np.zeros((2 * n, 2 * n))
    B = np.zeros((2 * n, n))
    C = np.zeros((n, 2 * n))
    for i, joint in enumerate(paper.JOINTS):
        a, b, c = joint_model(*table[joint])
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = a
        B[2 * i : 2 * i + 2, i : i + 1] = b
        C[i : i + 1, 2 * i : 2 * i + 2] = c
    return A, B, C


@dataclass(frozen=True)
class Design:
    """The LQG design used by a study: model, weights, continuous gains and (if asked) the
    discrete design."""

    source: str
    models: dict[str, tuple[float, float, float]]
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    W: np.ndarray
    V: np.ndarray
    K: np.ndarray
    L: np.ndarray
    regulator_poles: np.ndarray
    estimator_poles: np.ndarray
    discrete: dict = field(default_factory=dict)


def design(
    config: Config | str,
    models: dict[str, tuple[float, float, float]] | None = None,
    *,
    rate: float | None = None,
) -> Design:
    """The paper's LQG from ``models`` (``{joint: (m, b, c)}``; Table 1 of the configuration if
    omitted) and the configuration's ``[paper.design]`` weights. With ``rate`` (Hz), also the
    discrete design: ZOH model, K from the DARE (Q, R per sample), the filter gain M from the
    discrete Kalman filter with W discretised by Van Loan's method and V per sample."""
    cfg = load(config)
    if "paper" not in cfg:
        raise ValueError("the configuration has no [paper] section with the design weights")
    p = cfg["paper"]
    source = "identified" if models is not None else "table1"
    if models is None:
        models = {
            j: (p["table1"][j]["m"], p["table1"][j]["b"], p["table1"][j]["c"]) for j in paper.JOINTS
        }
    A, B, C = arm_model(models)
    d = p["design"]
    Q, R = np.diag(d["Q_diag"]), np.diag(d["R_diag"])
    W, V = np.diag(d["W_diag"]), np.diag(d["V_diag"])
    K, _, reg_poles = lqg.lqr(A, B, Q, R)
    L, _, est_poles = lqg.lqe(A, np.eye(6), C, W, V)
    discrete = {}
    if rate is not None:
        if not (np.isfinite(rate) and rate > 0):
            raise ValueError(f"rate must be a positive number of Hz, got {rate}")
        dt = 1.0 / rate
        Ad, Bd = lqg.c2d(A, B, dt)
        Kd, _, d_reg = lqg.dlqr(Ad, Bd, Q, R)
        Wd = lqg.c2d_noise(A, W, dt)
        M, _, d_est = lqg.dlqe(Ad, np.eye(6), C, Wd, V)
        sampled = np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K)))
        discrete = {
            "rate_hz": rate,
            "Ad": Ad,
            "Bd": Bd,
            "K": Kd,
            "M": M,
            "regulator_poles": d_reg,
            "estimator_poles": d_est,
            "regulator_spectral_radius": float(np.max(np.abs(d_reg))),
            "estimator_spectral_radius": float(np.max(np.abs(d_est))),
            "continuous_K_sampled_spectral_radius": float(sampled),
        }
    return Design(source, dict(models), A, B, C, Q, R, W, V, K, L, reg_poles, est_poles, discrete)
