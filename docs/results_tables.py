"""The measured tables of ``docs/results.md``, made from fresh runs.

``python docs/results_tables.py`` reruns every study the document reports and rewrites each
region between ``<!-- table: NAME -->`` and ``<!-- end: NAME -->`` in place;
``tests/test_results_doc.py`` reruns them and fails if the document differs, so its numbers cannot
go stale. About a minute on two cores.
"""

from __future__ import annotations

import functools
import re
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
from excavator import config, loops, paper, rod_loops, sim, studies, study, trajectory, tune_lqg
from excavator.design import design
from excavator.identification import identify, sim_at_period
from excavator.metrics import levelling_error

DOCUMENT = Path(__file__).with_name("results.md")
JOINTS = paper.JOINTS


def _cm(value: float) -> str:
    return f"{100 * value:.3f} cm" if abs(value) < 1e-3 else f"{100 * value:.2f} cm"


def _fits(summary: dict) -> str:
    return " / ".join(f"{summary['fit_percent'][j]:.2f}" for j in JOINTS) + " %"


def _row(label: str, summary: dict) -> str:
    e = summary["levelling_error_m"]
    return (
        f"| {label} | {_fits(summary)} | {_cm(e['x_max_abs'])} | {_cm(e['z_max_abs'])} | "
        f"{_cm(e['x_rmse'])} / {_cm(e['z_rmse'])} |"
    )


def identification_table(lqg: study.StudyResult) -> str:
    rows = [
        "| joint | m (ours) | m (Table 1) | b (ours) | b (Table 1) | c (ours) "
        "| identification fit |",
        "|---|---|---|---|---|---|---|",
    ]
    for j in JOINTS:
        ident = lqg.metrics["identification"][j]
        ref, dev = ident["table1"], ident["relative_deviation"]
        rows.append(
            f"| {j} | {ident['m']:.4e} ({dev['m']:+.3%}) | {ref['m']:.4e} | "
            f"{ident['b']:.6f} ({dev['b']:+.3%}) | {ref['b']:.6f} | {ident['c']:.5f} | "
            f"{ident['fit_percent']:.2f} % |"
        )
    return "\n".join(rows)


def levelling_table(lqg: study.StudyResult, discrete: study.StudyResult) -> str:
    p = paper.RESULTS
    ideal = p["pid_ideal_levelling_error_m"]
    b = lqg.metrics["baselines"]
    rate = b["pid"]["controller_rate_hz"]
    return "\n".join(
        [
            "| run | tracking fit boom / stick / bucket | max abs e_x | max abs e_z "
            "| RMSE e_x / e_z |",
            "|---|---|---|---|---|",
            f"| paper: LQG, noise and soil | near 99 % | {_cm(p['levelling_error_m']['x_max_abs'])}"
            f" | {_cm(p['levelling_error_m']['z_max_abs'])} (1.4 cm in its conclusion) | — |",
            f"| paper: PID of its ref. [21], ideal conditions | — | {_cm(ideal['x_max_abs'])} | "
            f"{_cm(ideal['z_max_abs'])} | — |",
            _row("**ours: LQG (continuous, paper's design), noise and soil**", lqg.metrics),
            _row(
                f"ours: LQG discrete at {discrete.metrics['controller_rate_hz']:g} Hz, "
                "noise and soil",
                discrete.metrics,
            ),
            _row(f"ours: PID (kp 1, ki 20 /s, {rate:g} Hz), ideal conditions", b["pid_ideal"]),
            _row("ours: PID, same noise and soil", b["pid"]),
        ]
    )


def realistic_table(result: study.StudyResult) -> str:
    m = result.metrics
    b = m["baselines"]
    return "\n".join(
        [
            "| run (preset `realistic`, seed 0) | tracking fit boom / stick / bucket | "
            "max abs e_x | max abs e_z | RMSE e_x / e_z |",
            "|---|---|---|---|---|",
            _row(f"paper's design, discrete at {m['controller_rate_hz']:g} Hz", m),
            _row("PID, same noise and soil", b["pid"]),
            _row("PID, ideal conditions", b["pid_ideal"]),
        ]
    )


#: Runs of the realistic machine's Monte Carlo in the document (p99 of 100 runs is its
#: second-largest value: read it as a rough figure).
MC_RUNS = 100


#: The controllers of the Monte Carlo table: the paper's design and the studies' default.
MC_CONTROLLERS = (
    ("paper's design, lqg-discrete", "lqg-discrete"),
    ("lqi-discrete", "lqi-discrete"),
)


def montecarlo_table(runs: dict[str, studies.MonteCarloResult]) -> str:
    """The percentiles of each controller's Monte Carlo (by label), over the runs that did the
    pass; the runs that stalled or failed are counted on the controller's line."""
    first = next(iter(runs.values())).summary()
    rows = [
        f"| {first['runs']} runs each (preset `realistic`, seed {first['seed']}, at "
        f"{first['controller_rate_hz']:g} Hz), over the runs that did the pass "
        "| p50 | p95 | p99 | max |",
        "|---|---|---|---|---|",
    ]
    for label, mc in runs.items():
        s = mc.summary()
        done = s["runs"] - s["stalled"] - s["failures"]
        rows.append(
            f"| **{label}**: {done} did the pass, {s['stalled']} stalled, "
            f"{s['failures']} failed | | | | |"
        )
        e = s["levelling_error_m"]
        for key, name in (
            ("x_max_abs", "max abs e_x"),
            ("z_max_abs", "max abs e_z"),
            ("x_rmse", "RMSE e_x"),
            ("z_rmse", "RMSE e_z"),
        ):
            rows.append(
                f"| {name} | "
                + " | ".join(_cm(e[key][p]) for p in ("p50", "p95", "p99", "max"))
                + " |"
            )
    return "\n".join(rows)


def realistic_montecarlo_table() -> str:
    return montecarlo_table(
        {
            label: studies.monte_carlo("realistic", MC_RUNS, controller=ctl)
            for label, ctl in MC_CONTROLLERS
        }
    )


def _delays(scale: float) -> dict:
    return {"timing": {"sensor_delay": 0.010 * scale, "actuator_delay": 0.020 * scale}}


def realistic_loop_table() -> str:
    """The paper's discrete LQG beside lqi-discrete on the realistic preset and its timing, with
    and without delay compensation, and as the delays grow (identification and design redone at
    each delay), seed 0."""
    base = config.load("realistic")
    cases = [
        ("paper's lqg-discrete", base, "lqg-discrete"),
        ("lqi-discrete", base, "lqi-discrete"),
        (
            "lqi-discrete, delays not compensated",
            base.replace({"lqi": {"compensate_delay": False}}),
            "lqi-discrete",
        ),
        ("lqi-discrete, no delay", base.replace(_delays(0.0)), "lqi-discrete"),
        ("lqi-discrete, twice the delays", base.replace(_delays(2.0)), "lqi-discrete"),
    ]
    rows = [
        "| controller (preset `realistic`, 100 Hz, seed 0) | sensor / actuator delay | "
        "max abs e_x | max abs e_z | RMSE e_z | smallest delay margin |",
        "|---|---|---|---|---|---|",
    ]
    for label, cfg, controller in cases:
        m = study.levelling_study(cfg, controller=controller).metrics
        e, t = m["levelling_error_m"], m["timing"]
        dm = _margin_text([v["delay_margin_s"] for v in m["margins"].values()])
        rows.append(
            f"| {label} | {1000 * t['sensor_delay']:.0f} / {1000 * t['actuator_delay']:.0f} ms | "
            f"{_cm(e['x_max_abs'])} | {_cm(e['z_max_abs'])} | {_cm(e['z_rmse'])} | "
            f"{dm} |"
        )
    return "\n".join(rows)


#: The seeds of the realistic loop's targets.
SEEDS = list(tune_lqg.SEEDS)
#: lqi-discrete's weights before the coordinate searches (a Nelder-Mead over three common factors
#: on seed 0 alone), the per-joint design, kept for comparison.
PREVIOUS_LQI = {
    "coordination": "joint",
    "max_angle_error": [0.002] * 3,
    "max_rate_error": [0.05] * 3,
    "max_integral": [0.000335] * 3,
    "max_effort": [0.02141] * 3,
    "disturbance_psd": [0.03015] * 3,
    "input_disturbance_psd": [0.0] * 3,
}
#: The ways ``[lqi] coordination`` shares the tip's error among the joints.
COORDINATIONS = ("joint", "redistribute", "task")
#: Passes of the learned open-loop command (the oracle bound), its learning gain, and the
#: bandwidth of its update filter as a fraction of Nyquist.
ORACLE_PASSES = 40
ORACLE_GAIN = 0.5
ORACLE_FILTER = 0.1


@functools.cache
def _realistic_fits() -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the bucket's m is weakly excited
        return identify(config.load("realistic"))


def _period(cfg) -> float:
    return 1.0 / cfg["timing"]["controller_rate_hz"]


def _runs(cfg, spec, seeds=SEEDS, reference=None):
    period = spec["period"]
    ref = reference if reference is not None else trajectory.levelling(cfg, dt=period)
    return sim.run(sim_at_period(cfg, period), ref, spec, seeds=seeds)


def _worst(runs, desired_tip=None) -> dict:
    """Worst over the runs: levelling errors (m) and each joint's largest angle error (rad)."""
    out: dict = {}
    for r in runs:
        tip = r.tip_desired if desired_tip is None else desired_tip
        e = levelling_error(r.tip, tip)[1].as_dict()
        for k, v in e.items():
            out[k] = max(out.get(k, 0.0), v)
        joint = np.abs(r.q - r.q_desired).max(axis=0)
        out["joint"] = np.maximum(out.get("joint", 0.0), joint)
    return out


def _lqi_spec(cfg, sensor_delay=None) -> dict:
    fits = _realistic_fits()
    return sim.lqi(
        [(fits[j].m, fits[j].b, fits[j].c) for j in JOINTS],
        [fits[j].tau for j in JOINTS],
        _period(cfg),
        sensor_delay=sensor_delay,
    )


def _doubled(cfg):
    t = cfg["timing"]
    return cfg.replace(
        {
            "timing": {
                "sensor_delay": 2 * t["sensor_delay"],
                "actuator_delay": 2 * t["actuator_delay"],
            }
        }
    )


def _margin_text(margins) -> str:
    """The smallest of the joints' delay margins (s) as the tables print it."""
    if None in margins:
        return "none: abs L > 1 to Nyquist"
    if np.isinf(min(margins)):
        return "unbounded: abs L < 1 at every frequency"
    return f"{1000 * min(margins):.0f} ms"


def _smallest_margin(loop_set) -> str:
    return _margin_text([v["delay_margin_s"] for v in loops.public(loop_set).values()])


def realistic_targets_table() -> str:
    """Worst over seeds 0-9 of the paper's lqg-discrete and of lqi-discrete with the preset's
    weights in each coordination, its previous weights (per joint, task space, redistributed) and
    a disturbance estimate, on the nominal and on twice the delays (the design unchanged),
    against the targets."""
    base = config.load("realistic")
    fits = _realistic_fits()
    models = {j: (f.m, f.b, f.c) for j, f in fits.items()}
    tau = {j: f.tau for j, f in fits.items()}
    period = _period(base)
    sensor = base["timing"]["sensor_delay"]
    des = design(base, models, rate=1.0 / period)
    paper_spec = study.controller_spec(des, "lqg-discrete", period)
    sampled = sim_at_period(base, period)
    t = tune_lqg.TARGETS
    rows = [
        "| controller (preset `realistic`, 100 Hz, worst of seeds 0-9) | max abs e_x | "
        "max abs e_z | RMSE e_z | max abs e_z, twice the delays | smallest delay margin |",
        "|---|---|---|---|---|---|",
        f"| target | {_cm(t['x_max_abs'])} | {_cm(t['z_max_abs'])} | {_cm(t['z_rmse'])} | "
        f"{_cm(t['z_max_abs_doubled'])} | 60 ms |",
    ]
    mode = base["lqi"]["coordination"]
    lqi_cases = [
        (f"lqi-discrete (the preset's weights, coordination {mode})", base),
        *[
            (
                f"lqi-discrete, the preset's weights, coordination {other}",
                base.replace({"lqi": {"coordination": other}}),
            )
            for other in COORDINATIONS
            if other != mode
        ],
        ("lqi-discrete, previous weights (joint)", base.replace({"lqi": PREVIOUS_LQI})),
        (
            "lqi-discrete, previous weights, coordination task",
            base.replace({"lqi": {**PREVIOUS_LQI, "coordination": "task"}}),
        ),
        (
            "lqi-discrete, previous weights, coordination redistribute",
            base.replace({"lqi": {**PREVIOUS_LQI, "coordination": "redistribute"}}),
        ),
        (
            "lqi-discrete with a disturbance estimate (1e-4 rad^2/s, joint)",
            base.replace({"lqi": {"input_disturbance_psd": [1e-4] * 3, "coordination": "joint"}}),
        ),
    ]
    cases = [
        (
            "paper's lqg-discrete",
            base,
            paper_spec,
            paper_spec,
            loops.lqg_loops(sampled, des, models, tau, period),
        )
    ]
    for label, cfg in lqi_cases:
        loop_set = loops.lqi_loops(sim_at_period(cfg, period), models, tau, period)
        cases.append((label, cfg, _lqi_spec(cfg), _lqi_spec(cfg, sensor), loop_set))
    for label, cfg, spec, spec_doubled, loop_set in cases:
        e = _worst(_runs(cfg, spec))
        d = _worst(_runs(_doubled(cfg), spec_doubled))
        rows.append(
            f"| {label} | {_cm(e['x_max_abs'])} | {_cm(e['z_max_abs'])} | {_cm(e['z_rmse'])} | "
            f"{_cm(d['z_max_abs'])} | {_smallest_margin(loop_set)} |"
        )
    return "\n".join(rows)


def oracle_command(cfg, passes: int = ORACLE_PASSES):
    """The open-loop command learned over repeated noise-free passes (iterative learning: each
    pass subtracts ``ORACLE_GAIN`` times its joint errors, advanced by the joint's identified
    dead time and low-passed, from the command): what perfect knowledge of the repeating load
    would buy. Returns the best pass's command and the reference."""
    from scipy.signal import butter, filtfilt

    quiet = cfg.replace({"noise": {"enabled": False}})
    period = _period(cfg)
    ref = trajectory.levelling(quiet, dt=period)
    shift = [round(_realistic_fits()[j].tau / period) for j in JOINTS]
    b, a = butter(2, ORACLE_FILTER)
    u = ref.q.copy()
    best = (np.inf, u.copy())
    for _ in range(passes):
        zeros = np.zeros_like(u)
        plan = trajectory.Trajectory(ref.t, u, zeros, zeros, ref.tip)
        run = _runs(quiet, sim.feedforward(period=period), [0], plan)[0]
        e = levelling_error(run.tip, ref.tip)[1]
        if e.z_max_abs + e.x_max_abs < best[0]:
            best = (e.z_max_abs + e.x_max_abs, u.copy())
        err = run.q - ref.q
        for i, k in enumerate(shift):
            ahead = np.concatenate([err[k:, i], np.repeat(err[-1, i], k)])
            u[:, i] -= ORACLE_GAIN * filtfilt(b, a, ahead)
        u[0] = ref.q[0]
    return best[1], ref


def realistic_limits_table() -> str:
    """Where lqi-discrete's error comes from: the preset's design without noise and without soil,
    and the open-loop command learned over repeated passes (no feedback), without and with noise."""
    base = config.load("realistic")
    period = _period(base)
    u, ref = oracle_command(base)
    zeros = np.zeros_like(u)
    plan = trajectory.Trajectory(ref.t, u, zeros, zeros, ref.tip)
    open_loop = sim.feedforward(period=period)

    def oracle(cfg, seeds):
        runs = _runs(cfg, open_loop, seeds, plan)
        # the plan's own tip is the command's, not the task's: measure against the task
        w = _worst(runs, ref.tip)
        w["joint"] = np.max([np.abs(r.q - ref.q).max(axis=0) for r in runs], axis=0)
        return w

    cases = [
        ("lqi-discrete", _worst(_runs(base, _lqi_spec(base)))),
        (
            "lqi-discrete, no noise",
            _worst(_runs(base.replace({"noise": {"enabled": False}}), _lqi_spec(base), [0])),
        ),
        (
            "lqi-discrete, no soil",
            _worst(_runs(base.replace({"soil": {"model": "none"}}), _lqi_spec(base))),
        ),
        (
            "learned open-loop command, no noise",
            oracle(base.replace({"noise": {"enabled": False}}), [0]),
        ),
        ("learned open-loop command, with noise", oracle(base, SEEDS)),
    ]
    rows = [
        "| run (preset `realistic`, worst of seeds 0-9) | max abs e_x | max abs e_z | RMSE e_z | "
        "largest joint error boom / stick / bucket |",
        "|---|---|---|---|---|",
    ]
    for label, e in cases:
        joint = " / ".join(f"{1000 * v:.1f}" for v in e["joint"]) + " mrad"
        rows.append(
            f"| {label} | {_cm(e['x_max_abs'])} | {_cm(e['z_max_abs'])} | {_cm(e['z_rmse'])} | "
            f"{joint} |"
        )
    return "\n".join(rows)


def _span(values, fmt: str) -> str:
    lo, hi = min(values), max(values)
    return f"{lo:{fmt}}-{hi:{fmt}}"


def rod_loops_table() -> str:
    cfg = config.load("realistic")
    poses = rod_loops.pass_poses(cfg, (0.0, 0.5, 1.0))
    rows = [
        "| cylinder | -3 dB bandwidth, rad/s (1 mm / 5 mm) | 1/t63, rad/s | "
        "2nd-order fit omega_n, zeta (fit %) | overshoot |",
        "|---|---|---|---|---|",
    ]
    for cylinder, name in enumerate(JOINTS):
        loops = [
            rod_loops.measure(cfg, cylinder, step, q)
            for q in poses
            for step in (1e-3, -1e-3, 5e-3, -5e-3)
        ]
        small = [r.bandwidth for r in loops if abs(r.step) == 1e-3]
        large = [r.bandwidth for r in loops if abs(r.step) == 5e-3]
        rows.append(
            f"| {name} | {_span(small, '.1f')} / {_span(large, '.1f')} | "
            f"{_span([r.omega_t63 for r in loops], '.1f')} | "
            f"{_span([r.omega_n for r in loops], '.1f')}, {_span([r.zeta for r in loops], '.2f')} "
            f"({_span([r.fit_percent for r in loops], '.0f')}) | "
            f"<= {np.ceil(100 * max(r.overshoot for r in loops)):.0f} % |"
        )
    return "\n".join(rows)


def measure() -> dict[str, str]:
    """Every generated table of the document, by name, from fresh runs."""
    lqg = study.levelling_study("paper", controller="lqg")
    discrete = study.levelling_study("paper", controller="lqg-discrete")
    realistic = study.levelling_study("realistic", controller="lqg-discrete")
    makers: dict[str, Callable[[], str]] = {
        "identification": lambda: identification_table(lqg),
        "levelling": lambda: levelling_table(lqg, discrete),
        "realistic-levelling": lambda: realistic_table(realistic),
        "rod-loops": rod_loops_table,
        "realistic-montecarlo": realistic_montecarlo_table,
        "realistic-loop": realistic_loop_table,
        "realistic-targets": realistic_targets_table,
        "realistic-limits": realistic_limits_table,
    }
    return {name: make() for name, make in makers.items()}


def _pattern(name: str) -> re.Pattern:
    return re.compile(
        rf"(<!-- table: {re.escape(name)} -->\n)(.*?)(\n<!-- end: {re.escape(name)} -->)", re.S
    )


def regions(text: str) -> dict[str, str]:
    """The generated regions of ``text``, by name."""
    names = re.findall(r"<!-- table: ([\w-]+) -->", text)
    return {n: m.group(2) for n in names if (m := _pattern(n).search(text))}


def render(text: str, tables: dict[str, str]) -> str:
    """``text`` with each named region replaced by its table; a missing region is an error."""
    for name, table in tables.items():
        pattern = _pattern(name)
        if not pattern.search(text):
            raise ValueError(f"docs/results.md has no region <!-- table: {name} -->")
        text = pattern.sub(lambda m, t=table: m.group(1) + t + m.group(3), text)
    return text


def main() -> int:
    DOCUMENT.write_text(render(DOCUMENT.read_text(), measure()))
    print(f"rewrote {DOCUMENT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
