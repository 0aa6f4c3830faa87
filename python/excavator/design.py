"""The linear joint model of the paper and the LQG design built on it.

Each joint i is ``G_i(s) = 1/(m_i s^2 + b_i s + c_i)`` from desired to actual joint angle; the arm
model stacks them with states ``[th1, w1, th2, w2, th3, w3]`` (rad, rad/s), inputs the desired
joint angles (rad) and outputs the measured angles.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import lqg, paper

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
class LqgDesign:
    """A continuous LQG design: model, weights, gains and closed-loop poles."""

    A: Array
    B: Array
    C: Array
    Q: Array
    R: Array
    W: Array
    V: Array
    K: Array
    L: Array
    regulator_poles: NDArray[np.complex128]
    estimator_poles: NDArray[np.complex128]


def continuous_design(table=None, Q=None, R=None, W=None, V=None) -> LqgDesign:
    """K from the CARE (``lqr``) and L from the filter Riccati equation (``lqe`` with G = I).

    Every argument defaults to the paper's (Table 1, sections 4.2 and 4.3).
    """
    A, B, C = arm_model(paper.TABLE1 if table is None else table)
    Q = np.diag(paper.Q_DIAG) if Q is None else np.asarray(Q, dtype=float)
    R = np.diag(paper.R_DIAG) if R is None else np.asarray(R, dtype=float)
    W = np.diag(paper.W_DIAG) if W is None else np.asarray(W, dtype=float)
    V = np.diag(paper.V_DIAG) if V is None else np.asarray(V, dtype=float)
    K, _S, regulator_poles = lqg.lqr(A, B, Q, R)
    L, _P, estimator_poles = lqg.lqe(A, np.eye(A.shape[0]), C, W, V)
    return LqgDesign(A, B, C, Q, R, W, V, K, L, regulator_poles, estimator_poles)
