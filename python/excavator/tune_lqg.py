"""Weights of ``lqi-discrete`` for the plant it runs on.

Procedure (:func:`tune`):

1. Identify each joint through the loop's timing (:func:`excavator.identification.identify`:
   ``e^{-s tau} / (m s^2 + b s + c)``).
2. Start from Bryson's rule: the configuration's ``[lqi]`` states the largest tolerable angle,
   rate and integral errors and command beyond the feedforward (weights their inverse squares),
   the filter's noise intensities and the input-equivalent disturbance it estimates.
3. Search the nonlinear plant by coordinates: every joint's :data:`KNOBS` in turn (for the task
   design each tip coordinate's :data:`TASK_KNOBS` first), each tried at
   :data:`STEPS` times its value within the configuration's bounds (a knob at 0, the disturbance
   estimate switched off, is tried switched on at :data:`SWITCH_ON` and its steps, and switched
   off again once on), the best strict improvement kept; sweeps
   repeat until one improves nothing or ``evaluations`` levelling evaluations are spent. A
   coordinate search rather than Nelder-Mead: with three joints the knobs are eighteen, the
   joints' effects on the tip differ, and every accepted step is a measured improvement.
4. The cost of a set of weights (:func:`evaluate`) is the worst ratio of a levelling result to
   its target (:data:`TARGETS`) over the seeds, on the configuration's timing and on twice its
   delays (the design unchanged: the robustness target), plus :data:`MARGIN_PENALTY` per
   second of delay margin below twice the loop's nominal delay, :data:`FAILED` for a run that
   diverges or a design that fails. A cost below 1 meets every target.

The result is an overlay (``base = ...`` and an ``[lqi]`` table) that a configuration file or
the preset carries. Rerunning the search from its own result returns it (no step improves).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from . import loops, paper, sim, trajectory
from .config import Config, load
from .errors import ConfigError, SimulationError
from .identification import identify, sim_at_period
from .metrics import levelling_error

#: The ``[lqi]`` keys searched, per joint.
KNOBS = (
    "max_angle_error",
    "max_rate_error",
    "max_integral",
    "max_effort",
    "disturbance_psd",
    "input_disturbance_psd",
)
#: The task design's knobs, per tip coordinate (x, z), searched before the joints' when
#: ``coordination = "task"``.
TASK_KNOBS = ("max_tip_error", "max_tip_integral")
#: The tip coordinates of :data:`TASK_KNOBS`.
TIP = ("x", "z")
#: The factors each knob is tried at.
STEPS = (0.25, 0.5, 2.0, 4.0)
#: The knobs whose 0 means "off" (tried off again once on).
SWITCHABLE = ("input_disturbance_psd",)
#: Where a knob at 0 (no disturbance estimate) is first tried (rad^2/s): a load wandering by
#: 0.1 mrad of command in a second, slower than anything the integrator does.
SWITCH_ON = 1e-8
#: The levelling targets over the seeds (m): max |e_z|, max |e_x|, RMSE of e_z on the nominal
#: timing, max |e_z| on twice the delays.
TARGETS = {"z_max_abs": 0.010, "x_max_abs": 0.020, "z_rmse": 0.004, "z_max_abs_doubled": 0.020}
#: Cost of a run that diverges or whose design fails.
FAILED = 100.0
#: Penalty per second of delay margin missing below twice the nominal loop delay.
MARGIN_PENALTY = 100.0
#: Seeds of the evaluation: the targets' seeds.
SEEDS = tuple(range(10))


@dataclass
class Tuning:
    weights: dict
    cost: float
    evaluations: int
    levelling_error_m: dict
    margins: dict
    steps: list[str]


def _worst(cfg: Config, spec: dict, seeds: Sequence[int]) -> dict:
    period = spec["period"]
    runs = sim.run(
        sim_at_period(cfg, period), trajectory.levelling(cfg, dt=period), spec, seeds=list(seeds)
    )
    stats = [levelling_error(r.tip, r.tip_desired)[1].as_dict() for r in runs]
    return {k: max(s[k] for s in stats) for k in stats[0]}


def evaluate(
    cfg: Config, fits: dict, weights: dict, seeds: Sequence[int] = SEEDS
) -> tuple[float, dict, dict]:
    """Cost (see the module documentation), worst levelling errors over ``seeds`` (nominal,
    and ``z_max_abs_doubled`` on twice the delays) and margins of ``weights`` on ``cfg``."""
    c = cfg.replace({"lqi": weights})
    timing = c["timing"]
    period = 1.0 / timing["controller_rate_hz"]
    joint_models = {j: (f.m, f.b, f.c) for j, f in fits.items()}
    joint_tau = {j: float(getattr(f, "tau", 0.0)) for j, f in fits.items()}
    models = [joint_models[j] for j in paper.JOINTS]
    tau = [joint_tau[j] for j in paper.JOINTS]
    doubled = c.replace(
        {
            "timing": {
                "sensor_delay": 2 * timing["sensor_delay"],
                "actuator_delay": 2 * timing["actuator_delay"],
            }
        }
    )
    try:
        loop_set = loops.lqi_loops(sim_at_period(c, period), joint_models, joint_tau, period)
        margins = loops.public(loop_set)
        e = _worst(c, sim.lqi(models, tau, period), seeds)
        # the same design (it assumes the nominal sensor delay) on the slower loop
        spec = sim.lqi(models, tau, period, sensor_delay=timing["sensor_delay"])
        e["z_max_abs_doubled"] = _worst(doubled, spec, seeds)["z_max_abs"]
    except (SimulationError, ValueError, ArithmeticError):
        return FAILED, {}, {}
    cost = max(e[k] / target for k, target in TARGETS.items())
    needed = 2.0 * (timing["sensor_delay"] + timing["actuator_delay"])
    dms = [m["delay_margin_s"] for m in margins.values()]
    worst = 0.0 if None in dms else min(dms)
    cost += MARGIN_PENALTY * max(0.0, needed - worst)
    return float(cost), e, margins


def _candidates(knob: str, value: float) -> list[float]:
    if value == 0.0:
        return [SWITCH_ON * f for f in (1.0, *STEPS)]
    off = [0.0] if knob in SWITCHABLE else []
    return off + [value * f for f in STEPS]


def coordinates(weights: dict) -> list[tuple[str, str, int]]:
    """The searched coordinates of ``weights`` in the order of a sweep: (label, key, index)."""
    out = []
    if weights.get("coordination") == "task":
        out += [(axis, knob, i) for knob in TASK_KNOBS for i, axis in enumerate(TIP)]
    return out + [(joint, knob, i) for i, joint in enumerate(paper.JOINTS) for knob in KNOBS]


def _allowed(cfg: Config, weights: dict) -> bool:
    """Whether ``weights`` are within the configuration's bounds (a step past a bound, such as an
    allowed error above a radian, is not tried)."""
    try:
        cfg.replace({"lqi": weights})
    except ConfigError:
        return False
    return True


def tune(
    config: Config | str = "realistic",
    *,
    evaluations: int = 400,
    seeds: Sequence[int] = SEEDS,
    progress: Callable[[int, float], None] | None = None,
) -> Tuning:
    """Tune ``[lqi]`` on the nonlinear plant; see the module documentation."""
    if evaluations < 1:
        raise ValueError(f"evaluations must be at least 1, got {evaluations}")
    if len(seeds) < 1:
        raise ValueError("seeds must name at least one seed")
    cfg = load(config)
    fits = identify(cfg)
    # A configuration without [lqi] designs from Bryson's starting point (the core's defaults).
    base = (cfg if "lqi" in cfg else cfg.replace({"lqi": {}}))["lqi"]
    weights = {k: list(v) if isinstance(v, list) else v for k, v in base.items()}
    count = 1
    cost, e, margins = evaluate(cfg, fits, weights, seeds)
    if progress is not None:
        progress(count, cost)
    steps: list[str] = []
    improved = True
    while improved and count < evaluations:
        improved = False
        for label, knob, i in coordinates(weights):
            best = None
            for v in _candidates(knob, weights[knob][i]):
                if count >= evaluations:
                    break
                trial = {k: list(w) if isinstance(w, list) else w for k, w in weights.items()}
                trial[knob][i] = v
                if not _allowed(cfg, trial):
                    continue
                count += 1
                result = evaluate(cfg, fits, trial, seeds)
                if progress is not None:
                    progress(count, result[0])
                if result[0] < (cost if best is None else best[0][0]):
                    best = (result, trial, v)
            if best is not None:
                (cost, e, margins), weights, v = best
                steps.append(f"{label} {knob} {v:.4g}")
                improved = True
    return Tuning(
        weights=weights,
        cost=cost,
        evaluations=count,
        levelling_error_m=e,
        margins=margins,
        steps=steps,
    )


def overlay(tuning: Tuning, base: str, command: str) -> str:
    """The tuned weights as a configuration overlay on ``base``."""

    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list):
            return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
        return f"{v:.4g}"

    lines = [
        f"# Tuned by `{command}`: Bryson's rule, then a coordinate search on the nonlinear plant",
        f"# ({tuning.evaluations} evaluations, worst ratio to the targets {tuning.cost:.4g}).",
        f'base = "{base}"',
        "",
        "[lqi]",
    ]
    lines += [f"{k} = {value(v)}" for k, v in tuning.weights.items()]
    return "\n".join(lines) + "\n"
