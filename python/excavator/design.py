"""The linear joint model of the paper and the LQG design built on it.

:func:`design` takes the model (``{joint: (m, b, c)}``, Table 1 of the configuration by default)
and the weights of the configuration's ``[paper.design]`` section.

Each joint i is ``G_i(s) = 1/(m_i s^2 + b_i s + c_i)`` from desired to actual joint angle; the arm
model stacks them with states ``[th1, w1, th2, w2, th3, w3]`` (rad, rad/s), inputs the desired
joint angles (rad) and outputs the measured angles. The design itself is the simulator's
(``excavator_sim::design`` in Rust, reached through :mod:`excavator._core`): one procedure serves
the Python studies and the Rust controllers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from . import _core, paper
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
    discrete Kalman filter with W discretised by Van Loan's method and V per sample.

    The design is the simulator's own (``excavator_sim::design``, the one the Rust controllers are
    built from); this function only arranges it.
    """
    cfg = load(config)
    if "paper" not in cfg:
        raise ValueError("the configuration has no [paper] section with the design weights")
    source = "identified" if models is not None else "table1"
    if rate is not None and not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a positive number of Hz, got {rate}")
    tuples = None if models is None else [tuple(map(float, models[j])) for j in paper.JOINTS]
    d = _core.paper_lqg_design(cfg._rust, tuples, None if rate is None else 1.0 / rate)
    if models is None:
        p = cfg["paper"]["table1"]
        models = {j: (p[j]["m"], p[j]["b"], p[j]["c"]) for j in paper.JOINTS}
    discrete = {}
    if rate is not None:
        sampled = np.max(np.abs(np.linalg.eigvals(d["Ad"] - d["Bd"] @ d["K"])))
        discrete = {
            "rate_hz": rate,
            "Ad": d["Ad"],
            "Bd": d["Bd"],
            "K": d["Kd"],
            "M": d["M"],
            "regulator_poles": d["discrete_regulator_poles"],
            "estimator_poles": d["discrete_estimator_poles"],
            "regulator_spectral_radius": float(np.max(np.abs(d["discrete_regulator_poles"]))),
            "estimator_spectral_radius": float(np.max(np.abs(d["discrete_estimator_poles"]))),
            "continuous_K_sampled_spectral_radius": float(sampled),
        }
    return Design(
        source,
        dict(models),
        *(d[k] for k in ("A", "B", "C", "Q", "R", "W", "V", "K", "L")),
        d["regulator_poles"],
        d["estimator_poles"],
        discrete,
    )
