"""The measured tables of ``docs/results.md``, made from fresh runs.

``python docs/results_tables.py`` reruns every study the document reports and rewrites each
region between ``<!-- table: NAME -->`` and ``<!-- end: NAME -->`` in place;
``tests/test_results_doc.py`` reruns them and fails if the document differs, so its numbers cannot
go stale. About a minute on two cores.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from excavator import config, paper, rod_loops, studies, study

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
        margins = [v["delay_margin_s"] for v in m["margins"].values()]
        if None in margins:
            dm = "none: abs L > 1 to Nyquist"
        elif np.isinf(min(margins)):
            dm = "unbounded: abs L < 1 at every frequency"
        else:
            dm = f"{1000 * min(margins):.0f} ms"
        rows.append(
            f"| {label} | {1000 * t['sensor_delay']:.0f} / {1000 * t['actuator_delay']:.0f} ms | "
            f"{_cm(e['x_max_abs'])} | {_cm(e['z_max_abs'])} | {_cm(e['z_rmse'])} | "
            f"{dm} |"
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
