"""The paper's study end to end: identification, LQG design, the levelling pass on the nonlinear
arm with soil and noise, the PID baselines, metrics and figures.

Everything numerical runs in Rust (plant, controllers, Riccati solvers); this module orchestrates.

Pipeline (:func:`levelling_study`):

1. :func:`excavator.identification.identify` — step tests of each joint on the nonlinear plant
   (one joint's desired angle stepped, the others held; noise and soil off, as for a model
   identification on the simulator), fitted to ``1/(m s^2 + b s + c)``.
2. :func:`design` — the paper's LQG on that model (or on Table 1): K from the CARE with the
   weights Q, R of the configuration's ``[paper.design]``, L from the filter Riccati equation with
   its W, V. ``lqg`` is the continuous design, simulated with the controller running at the
   physics step ``continuous_dt`` (1e-5 s by default: the regulator's poles reach -7e4 rad/s);
   ``lqg-discrete`` is the DARE design on the zero-order-hold model at ``rate`` Hz.
3. The levelling pass under the chosen controller with the configuration's soil and noise, a
   per-joint PID under ideal conditions (no noise, no soil) and the same PID under the same
   disturbances.
4. Metrics (:mod:`excavator.metrics`); :func:`excavator.outputs.write_outputs` writes them with
   the figures and the time series.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import loops, paper, sim, trajectory
from .config import Config, load, presets
from .design import Design, design
from .identification import JointFit, ideal_conditions, identify, sim_at_period
from .metrics import fit_percent, levelling_error

CONTROLLERS = ("lqg", "lqg-discrete", "lqi-discrete", "pid")
#: Discrete designs whose loops (and margins) are reported.
DISCRETE_DESIGNS = ("lqg-discrete", "lqi-discrete")
#: Controllers whose law is continuous: they run at the physics step ``continuous_dt`` and ignore
#: the controller rate.
CONTINUOUS_CONTROLLERS = ("lqg",)
#: Sample rate (Hz) at which a continuous controller's run is stored (its metrics come from the
#: full-rate recording; only what is written out is thinned).
STORED_RATE_HZ = 1000.0
#: The steps of :func:`levelling_study`, in order, as reported to its ``progress`` callback.
STUDY_STEPS = (
    "identified boom",
    "identified stick",
    "identified bucket",
    "designed LQG",
    "levelling pass",
    "PID, ideal conditions",
    "PID, with disturbances",
)


def _joint_fits(run: sim.RunResult) -> dict[str, float]:
    return {
        j: float(fit_percent(run.q_desired[:, i], run.q[:, i])) for i, j in enumerate(paper.JOINTS)
    }


def _summary(run: sim.RunResult) -> dict:
    _, stats = levelling_error(run.tip, run.tip_desired)
    return {"fit_percent": _joint_fits(run), "levelling_error_m": stats.as_dict()}


@dataclass
class StudyResult:
    metrics: dict
    fits: dict[str, JointFit]
    design: Design
    reference: trajectory.Trajectory
    runs: dict[str, sim.RunResult]
    config: Config
    loops: dict = field(default_factory=dict)


def at_controller_period(cfg: Config, period: float) -> Config:
    """``cfg`` with ``simulation.dt`` refined, if needed, to ``period / k`` (the smallest integer
    ``k`` that does not lengthen the step), so a controller of that period holds its output for a
    whole number of physics steps (``sim.run`` refuses any other period)."""
    return sim_at_period(cfg, period)


def controller_spec(
    des: Design | None, controller: str, period: float, tau: dict[str, float] | None = None
) -> dict:
    """The ``sim.run`` specification of ``controller`` (one of :data:`CONTROLLERS`) from the
    design ``des``, sampled every ``period`` s: ``lqg`` the continuous LQG (``period`` its
    physics step), ``lqg-discrete`` the DARE design (``des`` made with ``rate = 1 / period``),
    ``lqi-discrete`` the delay-aware LQI on ``des.models`` with the identified dead times ``tau``
    (s per joint; none: no dead time), ``pid`` the per-joint PID baseline (``des`` unused)."""
    if controller == "lqg":
        return sim.continuous_lqg(des.A, des.B, des.C, des.K, des.L, period=period)
    if controller == "lqg-discrete":
        d = des.discrete
        return sim.discrete_lqg(d["Ad"], d["Bd"], des.C, d["K"], d["M"], period=period)
    if controller == "lqi-discrete":
        tau = tau or {}
        return sim.lqi(
            [des.models[j] for j in paper.JOINTS],
            [float(tau.get(j, 0.0)) for j in paper.JOINTS],
            period,
        )
    if controller == "pid":
        return sim.pid(period=period)
    raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")


def _thinned(run: sim.RunResult, keep: int) -> sim.RunResult:
    """Every ``keep``-th sample of ``run``, always including the last one (the end of the pass)."""
    index = np.arange(0, len(run.t), keep)
    if index[-1] != len(run.t) - 1:
        index = np.append(index, len(run.t) - 1)
    return sim.RunResult(
        **{
            k: (v[index] if isinstance(v, np.ndarray) else v)
            for k, v in ((k, getattr(run, k)) for k in run.__dataclass_fields__)
        }
    )


def levelling_study(
    config: Config | str = "paper",
    *,
    seed: int = 0,
    controller: str = "lqg",
    rate: float | None = None,
    continuous_dt: float = 1e-5,
    use_table1: bool = False,
    progress: Callable[[str], None] | None = None,
) -> StudyResult:
    """Run the whole study; see the module documentation. Returns metrics (the content of
    ``metrics.json``), the identification, the design, the reference and the runs.

    ``rate`` (Hz, default the configuration's ``timing.controller_rate_hz``) is the rate of the
    discrete controllers (``lqg-discrete``, ``lqi-discrete``, ``pid``) and of the PID
    baselines. The continuous ``lqg`` runs at the physics step ``continuous_dt`` and ignores it
    (a ``rate`` given with it warns; ``metrics["timing"]["note"]`` says so); its baselines then
    run at the configuration's rate. ``progress`` is called with each label of
    :data:`STUDY_STEPS` as that step ends.
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    continuous = controller in CONTINUOUS_CONTROLLERS
    if rate is not None and continuous:
        warnings.warn(
            f"the continuous {controller} runs at its physics step ({continuous_dt:g} s) and "
            f"ignores the controller rate {rate:g} Hz",
            UserWarning,
            stacklevel=2,
        )
    started = time.perf_counter()
    cfg = load(config)
    if rate is None or continuous:
        rate = float(cfg["timing"]["controller_rate_hz"])
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a positive number of Hz, got {rate!r}")
    steps = iter(STUDY_STEPS)

    def tick() -> None:
        label = next(steps)
        if progress is not None:
            progress(label)

    fits = identify(cfg, on_joint=lambda j: tick())
    models = None if use_table1 else {j: (f.m, f.b, f.c) for j, f in fits.items()}
    tau = {j: float(getattr(f, "tau", 0.0)) for j, f in fits.items()}
    des = design(cfg, models, rate=rate)
    tick()

    period = 1.0 / rate
    sampled = at_controller_period(cfg, period)
    quiet = ideal_conditions(sampled)
    reference = trajectory.levelling(cfg, dt=period)
    runs: dict[str, sim.RunResult] = {}
    if continuous:
        fine = cfg.replace({"simulation": {"dt": continuous_dt}})
        spec = controller_spec(des, controller, continuous_dt)
        fine_reference = trajectory.levelling(cfg, dt=continuous_dt * 10)
        fine_run = sim.run(fine, fine_reference, spec, seeds=[seed])[0]
        # Metrics from every controller sample (1e5 per second); only what is stored is thinned.
        main = _summary(fine_run)
        runs["main"] = _thinned(fine_run, max(1, round(1.0 / (STORED_RATE_HZ * continuous_dt))))
        main_rate, main_dt = round(1.0 / continuous_dt, 6), continuous_dt
    else:
        spec = controller_spec(des, controller, period, tau)
        runs["main"] = sim.run(sampled, reference, spec, seeds=[seed])[0]
        main = _summary(runs["main"])
        main_rate, main_dt = rate, sampled["simulation"]["dt"]
    tick()
    runs["pid_ideal"] = sim.run(quiet, reference, sim.pid(period=period), seeds=[seed])[0]
    tick()
    runs["pid"] = sim.run(sampled, reference, sim.pid(period=period), seeds=[seed])[0]
    tick()

    loop_models = dict(des.models)
    if controller == "lqi-discrete":
        loop_set = loops.lqi_loops(sampled, loop_models, tau, period)
    elif controller == "lqg-discrete":
        loop_set = loops.lqg_loops(sampled, des, loop_models, tau, period)
    else:
        loop_set = {}
    timing = {k: cfg["timing"][k] for k in ("sensor_delay", "actuator_delay", "encoder_resolution")}
    timing["controller_rate_hz"] = main_rate
    if continuous:
        timing["note"] = (
            f"the continuous {controller} runs at its physics step ({continuous_dt:g} s) and "
            "ignores timing.controller_rate_hz"
        )

    table1 = cfg["paper"]["table1"]
    identification = {}
    for j, f in fits.items():
        ref = table1[j]
        identification[j] = {
            **f.summary(),
            "table1": ref,
            "relative_deviation": {k: (getattr(f, k) - ref[k]) / ref[k] for k in "mbc"},
        }
    preset = config if isinstance(config, str) and config in presets() else None
    metrics = {
        "preset": preset,
        "config": cfg.source,
        "seed": seed,
        "controller": controller,
        "model": des.source,
        "fit_percent": main["fit_percent"],
        "levelling_error_m": main["levelling_error_m"],
        "baselines": {
            name: {**_summary(runs[name]), "controller_rate_hz": rate}
            for name in ("pid_ideal", "pid")
        },
        "paper": paper.RESULTS,
        "identification": identification,
        "design": {
            "K": des.K.tolist(),
            "L": des.L.tolist(),
            "regulator_poles": [[float(p.real), float(p.imag)] for p in des.regulator_poles],
            "estimator_poles": [[float(p.real), float(p.imag)] for p in des.estimator_poles],
            "discrete": {
                k: (v.tolist() if isinstance(v, np.ndarray) else v)
                for k, v in des.discrete.items()
                if k in ("rate_hz", "K", "M") or k.endswith("radius")
            },
        },
        "controller_rate_hz": main_rate,
        "timing": timing,
        "margins": loops.public(loop_set),
        # the main run's physics step (s): the continuous LQG's own, or the preset's refined to a
        # whole number of steps per controller period (at_controller_period)
        "physics_dt_s": main_dt,
        "wall_time_s": 0.0,
    }
    metrics["wall_time_s"] = time.perf_counter() - started
    return StudyResult(metrics, fits, des, reference, runs, cfg, loop_set)
