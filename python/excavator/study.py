"""The paper's study end to end: identification, LQG design, the levelling pass on the nonlinear
arm with soil and noise, the PID baselines, metrics and figures.

Everything numerical runs in Rust (plant, controllers, Riccati solvers); this module orchestrates.

Pipeline (:func:`levelling_study`):

1. :func:`identify` — step tests of each joint on the nonlinear plant (one joint's desired angle
   stepped, the others held; noise and soil off, as for a model identification on the
   simulator), fitted to ``1/(m s^2 + b s + c)``.
2. :func:`design` — the paper's LQG on that model (or on Table 1): K from the CARE with the
   weights Q, R of the configuration's ``[paper.design]``, L from the filter Riccati equation with
   its W, V. ``lqg`` is the continuous design, simulated with the controller running at the
   physics step ``continuous_dt`` (1e-5 s by default: the regulator's poles reach -7e4 rad/s);
   ``lqg-discrete`` is the DARE design on the zero-order-hold model at ``rate`` Hz.
3. The levelling pass under the chosen controller with the configuration's soil and noise, a
   per-joint PID under ideal conditions (no noise, no soil) and the same PID under the same
   disturbances.
4. Metrics (:mod:`excavator.metrics`) and figures (:mod:`excavator.plotting`).
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import animation, paper, plotting, sim, trajectory
from .config import Config, load, presets
from .design import Design, design
from .identification import JointFit, fit_second_order
from .metrics import fit_percent, levelling_error, settling_time

CONTROLLERS = ("lqg", "lqg-discrete", "pid")
#: Controllers whose law is continuous: they run at the physics step ``continuous_dt`` and ignore
#: the controller rate.
CONTINUOUS_CONTROLLERS = ("lqg",)
#: Controller rate (Hz) of the discrete controllers and of the PID baselines when none is given.
DEFAULT_RATE_HZ = 1000.0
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


def _quiet(cfg: Config) -> Config:
    """The configuration without noise and without soil (ideal conditions)."""
    return cfg.replace({"noise": {"enabled": False}, "soil": {"model": "none"}})


#: Identification window when ``identify(duration=None)``: at least ``IDENTIFY_MIN_WINDOW`` s, then
#: extended in ``IDENTIFY_CHUNK`` s pieces until the response has stayed within
#: ``IDENTIFY_SETTLE_BAND`` of the step around its final value for as long as it took to get there,
#: at most ``IDENTIFY_MAX_WINDOW`` s. The band is an identification tolerance, not a control
#: spec's 2 %: the LQG's feedforward inverts the fitted static gain, so the window must hold the
#: final value to about 0.1 %. On the valve plant a 2 % band stopped the boom at 0.9 s with a
#: static gain of 0.962 (levelling errors 3.0 / 2.4 cm); 0.1 % takes 3.5 s and 0.981
#: (docs/results.md).
IDENTIFY_MIN_WINDOW = 0.3
IDENTIFY_CHUNK = 0.1
IDENTIFY_MAX_WINDOW = 5.0
IDENTIFY_SETTLE_BAND = 0.001


def _settled(t: np.ndarray, y: np.ndarray, t_step: float, band: float) -> bool:
    """Within the band for at least as long as it took to get into it."""
    return t[-1] - t_step >= 2.0 * settling_time(t, y, t_step, band)


def identify(
    config: Config | str = "paper",
    *,
    step_deg: float = 1.0,
    duration: float | None = None,
    settle: float = 0.01,
    on_joint: Callable[[str], None] | None = None,
) -> dict[str, JointFit]:
    """Step-test identification of ``1/(m s^2 + b s + c)`` per joint on the nonlinear plant.

    From the start pose of the levelling pass, at rest and held, the desired angle of one joint
    steps by ``step_deg`` after ``settle`` s while the others are held; the actual angle is
    sampled at the physics step for ``duration`` s. Noise and soil are switched off.

    ``duration=None`` (default) lets each joint's response choose its window: at least 0.3 s,
    then longer until the angle has stayed within 0.1 % of the step around its final value for
    as long as it took to get there (at most 5 s; a joint that has not settled by then warns).
    The idealised servo (Table 1's 94-100 rad/s joints settle in about 0.05 s) keeps 0.3 s; on
    the valve hydraulics the boom takes 3.5 s, the stick 0.9 s and the bucket 1.6 s (slow modes
    of the pressure feedback's high-pass and the leakage): in 0.3 s the boom is still rising and
    the fit returned a static gain of 0.65 for it, with 3.5 s 0.981. ``JointFit.t`` holds the
    window used.
    """
    if not (math.isfinite(step_deg) and step_deg != 0.0):
        raise ValueError(f"step_deg must be a finite non-zero angle in degrees, got {step_deg!r}")
    if not (math.isfinite(settle) and settle >= 0.0):
        raise ValueError(f"settle must be a finite time >= 0 in s, got {settle!r}")
    if duration is not None and not (math.isfinite(duration) and duration > settle):
        raise ValueError(f"duration must be a finite time (s) above settle, got {duration!r}")
    cfg = _quiet(load(config))
    q0 = trajectory.levelling(cfg, dt=cfg["levelling"]["duration"] / 10).q[0]
    step = np.radians(step_deg)
    fits: dict[str, JointFit] = {}
    for i, joint in enumerate(paper.JOINTS):
        plant = sim.Simulator(cfg, seed=0)
        plant.reset(q0)
        plant.set_joint_command(q0)
        dt = plant.dt
        fixed = duration is not None
        n = int(round((duration if fixed else IDENTIFY_MIN_WINDOW) / dt))
        chunk = max(1, int(round(IDENTIFY_CHUNK / dt)))
        limit = int(round(IDENTIFY_MAX_WINDOW / dt))
        band = IDENTIFY_SETTLE_BAND * abs(step)
        y: list[float] = []
        command = q0.copy()
        while True:
            for k in range(len(y), n):
                y.append(plant.q[i] - q0[i])
                if k * dt >= settle and command[i] == q0[i]:
                    command[i] = q0[i] + step
                    plant.set_joint_command(command)
                plant.step()
            t = np.arange(n) * dt
            if fixed or _settled(t, np.asarray(y), settle, band):
                break
            if n >= limit:
                warnings.warn(
                    f"identify: {joint} has not settled within {IDENTIFY_MAX_WINDOW} s "
                    f"(band {IDENTIFY_SETTLE_BAND:.1%} of the step); fitted on {n * dt:.2f} s",
                    RuntimeWarning,
                    stacklevel=2,
                )
                break
            n = min(n + chunk, limit)
        u = np.where(t >= settle, step, 0.0)
        # y[k] is the angle at t[k]; u[k] is held over [t[k], t[k+1]]: the ZOH model's alignment.
        fits[joint] = fit_second_order(t, u, np.asarray(y))
        if on_joint is not None:
            on_joint(joint)
    return fits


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


def at_controller_period(cfg: Config, period: float) -> Config:
    """``cfg`` with ``simulation.dt`` refined, if needed, to ``period / k`` (the smallest integer
    ``k`` that does not lengthen the step), so a controller of that period holds its output for a
    whole number of physics steps (``sim.run`` refuses any other period)."""
    dt = cfg["simulation"]["dt"]
    k = max(1, math.ceil(period / dt - 1e-9))
    refined = period / k
    if abs(refined - dt) <= 1e-12 * dt:
        return cfg
    return cfg.replace({"simulation": {"dt": refined}})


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

    ``rate`` (Hz, default :data:`DEFAULT_RATE_HZ`) is the rate of the discrete controllers
    (``lqg-discrete``, ``pid``) and of the PID baselines. The continuous ``lqg`` runs at the
    physics step ``continuous_dt`` and ignores it (a ``rate`` given with it warns); its baselines
    then run at the default rate. ``progress`` is called with each label of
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
    if rate is None or continuous:
        rate = DEFAULT_RATE_HZ
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a positive number of Hz, got {rate!r}")
    started = time.perf_counter()
    cfg = load(config)
    steps = iter(STUDY_STEPS)

    def tick() -> None:
        label = next(steps)
        if progress is not None:
            progress(label)

    fits = identify(cfg, on_joint=lambda j: tick())
    models = None if use_table1 else {j: (f.m, f.b, f.c) for j, f in fits.items()}
    des = design(cfg, models, rate=rate)
    tick()

    period = 1.0 / rate
    sampled = at_controller_period(cfg, period)
    quiet = _quiet(sampled)
    reference = trajectory.levelling(cfg, dt=period)
    runs: dict[str, sim.RunResult] = {}
    if continuous:
        fine = cfg.replace({"simulation": {"dt": continuous_dt}})
        spec = sim.continuous_lqg(des.A, des.B, des.C, des.K, des.L, period=continuous_dt)
        fine_reference = trajectory.levelling(cfg, dt=continuous_dt * 10)
        fine_run = sim.run(fine, fine_reference, spec, seeds=[seed])[0]
        # Metrics from every controller sample (1e5 per second); only what is stored is thinned.
        main = _summary(fine_run)
        runs["main"] = _thinned(fine_run, max(1, round(1.0 / (STORED_RATE_HZ * continuous_dt))))
        main_rate, main_dt = round(1.0 / continuous_dt, 6), continuous_dt
    else:
        if controller == "lqg-discrete":
            d = des.discrete
            spec = sim.discrete_lqg(d["Ad"], d["Bd"], des.C, d["K"], d["M"], period=period)
        else:
            spec = sim.pid(period=period)
        runs["main"] = sim.run(sampled, reference, spec, seeds=[seed])[0]
        main = _summary(runs["main"])
        main_rate, main_dt = rate, sampled["simulation"]["dt"]
    tick()
    runs["pid_ideal"] = sim.run(quiet, reference, sim.pid(period=period), seeds=[seed])[0]
    tick()
    runs["pid"] = sim.run(sampled, reference, sim.pid(period=period), seeds=[seed])[0]
    tick()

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
        # the main run's physics step (s): the continuous LQG's own, or the preset's refined to a
        # whole number of steps per controller period (at_controller_period)
        "physics_dt_s": main_dt,
        "wall_time_s": 0.0,
    }
    metrics["wall_time_s"] = time.perf_counter() - started
    return StudyResult(metrics, fits, des, reference, runs, cfg)


def _pose_segments(cfg: Config, q) -> dict:
    p = trajectory.arm_pose(cfg, q)
    (g, h) = p["cylinder_pins"][2]
    return {
        "links": [p["o"], p["a"], p["l"], p["tip"]],
        "cylinders": list(p["cylinder_pins"]),
        "linkage": [(p["j"], h), (h, p["k"])],
    }


def output_steps(gif: bool = False) -> tuple[str, ...]:
    """The steps of :func:`write_outputs`, in order, as reported to its ``progress`` callback."""
    return ("figures", "time series", *(("animation",) if gif else ()))


def write_outputs(
    result: StudyResult,
    out: Path,
    *,
    gif: bool = False,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """metrics.json, the four figures, the time series (NPZ) and, on request, an animation.

    Returns the paths written. ``progress`` is called with each label of :func:`output_steps`.
    """

    def tick(label: str) -> None:
        if progress is not None:
            progress(label)

    out.mkdir(parents=True, exist_ok=True)
    cfg = result.config
    written = [out / "metrics.json"]
    (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
    subtitle = plotting.study_provenance(result.metrics)
    written.append(
        plotting.save(
            plotting.identification_figure(
                result.fits, subtitle=subtitle, note=plotting.identification_note(cfg)
            ),
            out / "fig2_identification.png",
        )
    )
    lv = cfg["levelling"]
    poses = [
        _pose_segments(cfg, result.reference.q[0]),
        _pose_segments(cfg, result.reference.q[-1]),
    ]
    written.append(
        plotting.save(
            plotting.path_figure(
                result.reference.tip, poses, lv["ground_z"], lv["grade_z"], subtitle=subtitle
            ),
            out / "fig4_path.png",
        )
    )
    main = result.runs["main"]
    written.append(
        plotting.save(
            plotting.joints_figure(
                main.t, main.q_desired, main.q, main.q_measured, subtitle=subtitle
            ),
            out / "fig5_joints.png",
        )
    )
    bounds = result.metrics["paper"]["levelling_error_m"]
    written.append(
        plotting.save(
            plotting.levelling_error_figure(
                main.t,
                main.tip,
                main.tip_desired,
                (bounds["x_max_abs"], bounds["z_max_abs"]),
                subtitle=subtitle,
            ),
            out / "fig6_levelling_error.png",
        )
    )
    tick("figures")
    series = {}
    for name, run in result.runs.items():
        for key in run.__dataclass_fields__:
            series[f"{name}/{key}"] = getattr(run, key)
    np.savez_compressed(out / "timeseries.npz", **series)
    written.append(out / "timeseries.npz")
    tick("time series")
    if gif:
        frames = animation.frame_indices(main.t)
        poses = [_pose_segments(cfg, main.q[k]) for k in frames]
        written.append(
            animation.save_animation(
                poses,
                result.reference.tip,
                main.tip[frames],
                main.t[frames],
                lv["ground_z"],
                lv["grade_z"],
                out / "levelling.gif",
                subtitle=subtitle,
            )
        )
        tick("animation")
    return written
