"""Weights of ``lqi-discrete`` for the plant it runs on.

Procedure (:func:`tune`):

1. Identify each joint through the loop's timing (:func:`excavator.identification.identify`:
   ``e^{-s tau} / (m s^2 + b s + c)``).
2. Start from Bryson's rule: the configuration's ``[lqi]`` states the largest tolerable angle,
   rate and integral errors and command beyond the feedforward (weights their inverse squares).
3. Search three scalar knobs on the nonlinear plant with Nelder-Mead (as
   :func:`excavator.rod_loops.tune` does for the valve loops): factors on every joint's
   ``max_effort`` (how hard the regulator may push), ``max_integral`` (how strongly it
   integrates) and ``disturbance_psd`` (how fast the filter follows the measurement). The cost
   is the levelling pass's ``max |e_z| + 0.5 max |e_x| + RMSE_z`` for seed 0, plus a penalty
   when any joint's delay margin falls below twice the loop's nominal delay, and a large one for
   a run that diverges.

The result is an overlay (``base = ...`` and an ``[lqi]`` table) that a configuration file or
the preset carries.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from . import loops, paper, sim, trajectory
from .config import Config, load
from .errors import SimulationError
from .identification import identify, sim_at_period
from .metrics import levelling_error

#: The knobs, each a factor (searched in log) on these ``[lqi]`` keys of every joint.
KNOBS = ("max_effort", "max_integral", "disturbance_psd")
#: Cost of a run that diverges or whose design fails (m).
FAILED = 1.0
#: Penalty per second of delay margin missing below twice the nominal loop delay (m / s).
MARGIN_PENALTY = 1.0


@dataclass
class Tuning:
    weights: dict
    factors: dict[str, float]
    cost: float
    evaluations: int
    levelling_error_m: dict
    margins: dict


def _weights(base: dict, x: np.ndarray) -> dict:
    w = {k: list(v) if isinstance(v, list) else v for k, v in base.items()}
    for knob, lf in zip(KNOBS, x, strict=True):
        w[knob] = [float(v * math.exp(lf)) for v in base[knob]]
    return w


def evaluate(cfg: Config, fits: dict, weights: dict, seed: int = 0) -> tuple[float, dict, dict]:
    """Cost, levelling error statistics and margins of ``weights`` on the plant of ``cfg``."""
    c = cfg.replace({"lqi": weights})
    period = 1.0 / c["timing"]["controller_rate_hz"]
    sampled = sim_at_period(c, period)
    models = {j: (f.m, f.b, f.c) for j, f in fits.items()}
    tau = {j: float(getattr(f, "tau", 0.0)) for j, f in fits.items()}
    try:
        margins = loops.public(loops.lqi_loops(sampled, models, tau, period))
        reference = trajectory.levelling(c, dt=period)
        spec = sim.lqi([models[j] for j in paper.JOINTS], [tau[j] for j in paper.JOINTS], period)
        run = sim.run(sampled, reference, spec, seeds=[seed])[0]
    except (SimulationError, ValueError, ArithmeticError):
        return FAILED, {}, {}
    _, stats = levelling_error(run.tip, run.tip_desired)
    e = stats.as_dict()
    cost = e["z_max_abs"] + 0.5 * e["x_max_abs"] + e["z_rmse"]
    needed = 2.0 * (c["timing"]["sensor_delay"] + c["timing"]["actuator_delay"])
    dms = [m["delay_margin_s"] for m in margins.values()]
    worst = 0.0 if None in dms else min(dms)
    cost += MARGIN_PENALTY * max(0.0, needed - worst)
    return float(cost), e, margins


def tune(
    config: Config | str = "realistic",
    *,
    evaluations: int = 30,
    progress: Callable[[int, float], None] | None = None,
) -> Tuning:
    """Tune ``[lqi]`` on the nonlinear plant; see the module documentation."""
    if evaluations < 1:
        raise ValueError(f"evaluations must be at least 1, got {evaluations}")
    cfg = load(config)
    fits = identify(cfg)
    # A configuration without [lqi] designs from Bryson's starting point (the core's defaults).
    base = dict((cfg if "lqi" in cfg else cfg.replace({"lqi": {}}))["lqi"])
    count = 0
    best: dict = {"cost": math.inf}

    def cost(x: np.ndarray) -> float:
        nonlocal count
        count += 1
        w = _weights(base, x)
        value, e, margins = evaluate(cfg, fits, w)
        if value < best["cost"]:
            best.update(cost=value, x=np.array(x), e=e, margins=margins, weights=w)
        if progress is not None:
            progress(count, value)
        return value

    x0 = np.zeros(len(KNOBS))
    optimize.minimize(
        cost,
        x0,
        method="Nelder-Mead",
        options={
            "maxfev": evaluations,
            "initial_simplex": np.vstack([x0, np.eye(len(KNOBS))]),
            "xatol": 0.05,
            "fatol": 1e-5,
        },
    )
    return Tuning(
        weights=best["weights"],
        factors={k: float(math.exp(v)) for k, v in zip(KNOBS, best["x"], strict=True)},
        cost=best["cost"],
        evaluations=count,
        levelling_error_m=best["e"],
        margins=best["margins"],
    )


def overlay(tuning: Tuning, base: str, command: str) -> str:
    """The tuned weights as a configuration overlay on ``base``."""

    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, list):
            return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
        return f"{v:.4g}"

    lines = [
        f"# Tuned by `{command}`: Bryson's rule, then Nelder-Mead over the factors",
        "# "
        + ", ".join(f"{k} x{f:.3g}" for k, f in tuning.factors.items())
        + f" on the nonlinear plant ({tuning.evaluations} evaluations, cost {tuning.cost:.4g} m).",
        f'base = "{base}"',
        "",
        "[lqi]",
    ]
    lines += [f"{k} = {value(v)}" for k, v in tuning.weights.items()]
    return "\n".join(lines) + "\n"
