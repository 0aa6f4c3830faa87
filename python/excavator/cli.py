"""The ``excavator`` command line.

* ``excavator levelling`` — the paper's study (identification, LQG, levelling pass with soil and
  noise, PID baselines); prints a table, writes ``metrics.json``, the figures and the time series.
* ``excavator identify`` — the identification alone.
* ``excavator rod-loops`` — the inner rod-position loops (bandwidth, damping) at poses of the
  levelling pass, by rod-length steps on the nonlinear plant (:mod:`excavator.rod_loops`).
* ``excavator tune-rod-loop`` — search one cylinder's valve gains for its rod-position loop on the
  nonlinear plant (:func:`excavator.rod_loops.tune`); prints the gains as TOML.
* ``excavator design`` — the paper's linear model, the gains K and L and the closed-loop poles,
  beside the numbers the paper prints.
* ``excavator config show`` / ``excavator config presets`` — a resolved configuration with every
  key documented, and the presets (:mod:`excavator.cli_config`). Every command that takes
  ``--preset`` / ``--config`` also takes ``--set KEY=VALUE`` (repeatable).

Bad arguments or a bad configuration give one line on stderr and exit status 2; a simulation
that diverges gives one line and exit status 1.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

import numpy as np

from . import paper
from .cli_config import add_config_command, add_set_argument, with_sets
from .config import Config, load
from .design import design
from .errors import ConfigError, ExcavatorError, SimulationError

#: Cylinder names in index order: each joint is driven by the cylinder of its name.
CYLINDERS = paper.JOINTS


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage dump
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _poles(values) -> list[list[float]]:
    return [[float(v.real), float(v.imag)] for v in sorted(values, key=lambda v: (v.real, v.imag))]


def _design(args: argparse.Namespace) -> int:
    d = design("paper")
    weights = load("paper")["paper"]["design"]
    if args.json:
        out = {
            "model": {j: dict(zip("mbc", d.models[j], strict=True)) for j in paper.JOINTS},
            "A": d.A.tolist(),
            "B": d.B.tolist(),
            "C": d.C.tolist(),
            **{key: weights[key] for key in ("Q_diag", "R_diag", "W_diag", "V_diag")},
            "K": d.K.tolist(),
            "L": d.L.tolist(),
            "regulator_poles": _poles(d.regulator_poles),
            "estimator_poles": _poles(d.estimator_poles),
            "paper": {"K": paper.K_PRINTED, "L": paper.L_PRINTED},
        }
        print(json.dumps(out, indent=2))
        return 0
    np.set_printoptions(precision=5, suppress=False, linewidth=120)
    print("Linear joint models 1/(m s^2 + b s + c) (Table 1):")
    for j in paper.JOINTS:
        m, b, c = d.models[j]
        wn = np.sqrt(c / m)
        print(
            f"  {j:<7} m = {m:.4e}  b = {b:.6f}  c = {c:.3f}   "
            f"wn = {wn:6.2f} rad/s  zeta = {b / (2 * np.sqrt(m * c)):.3f}"
        )
    print("\nRegulator gain K = lqr(A, B, Q, R)        (paper's print in brackets)")
    for i, j in enumerate(paper.JOINTS):
        kp, kd = d.K[i, 2 * i], d.K[i, 2 * i + 1]
        pp, pd = paper.K_PRINTED[j]
        off = np.abs(np.delete(d.K[i], [2 * i, 2 * i + 1])).max()
        print(f"  {j:<7} [{kp:9.4f} {kd:8.4f}]   [{pp:.2f} {pd:.2f}]   max |off-block| = {off:.1e}")
    print("\nEstimator gain L = lqe(A, I, C, W, V)     (paper's print in brackets)")
    for i, j in enumerate(paper.JOINTS):
        lp, lv = d.L[2 * i, i], d.L[2 * i + 1, i]
        pp, pv = paper.L_PRINTED[j]
        note = "  (printed value differs from the exact solution)" if j == "boom" else ""
        print(f"  {j:<7} [{lp:8.4f} {lv:8.4f}]   [{pp:.4f} {pv:.4f}]{note}")
    print("\nClosed-loop poles of A - B K (rad/s):")
    print(
        "  "
        + ", ".join(
            f"{p.real:.5g}{p.imag:+.5g}j" for p in sorted(d.regulator_poles, key=lambda v: v.real)
        )
    )
    print("Estimator poles of A - L C (rad/s):")
    print(
        "  "
        + ", ".join(
            f"{p.real:.5g}{p.imag:+.5g}j" for p in sorted(d.estimator_poles, key=lambda v: v.real)
        )
    )
    return 0


def _add_config_arguments(parser: argparse.ArgumentParser, default: str = "paper") -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--preset", default=None, help=f"shipped preset: paper or realistic (default {default})"
    )
    parser.set_defaults(default_preset=default)
    group.add_argument("--config", default=None, metavar="FILE", help="a configuration TOML file")
    add_set_argument(parser)


def _config_of(args: argparse.Namespace) -> str | Config:
    from .config import presets

    if args.config is not None:
        return with_sets(args.config, args)
    name = args.preset or args.default_preset
    if name not in presets():
        raise ConfigError(f"unknown preset {name!r}; allowed: {', '.join(presets())}")
    return with_sets(name, args)


def _cm(value: float) -> str:
    return f"{100 * value:6.2f} cm"


def _levelling(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .study import Progress, levelling_study, write_outputs

    if args.seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {args.seed}")
    started = time.perf_counter()
    # 3 joints identified, the design, 3 runs, the figures.
    progress = Progress(total=8, enabled=None if not args.json else False)
    result = levelling_study(
        _config_of(args),
        seed=args.seed,
        controller=args.controller,
        rate=args.rate,
        use_table1=args.model == "table1",
        progress=progress,
    )
    out = Path(args.out)
    write_outputs(result, out, gif=args.gif, progress=progress)
    m = result.metrics
    if args.json:
        print(json.dumps(m, indent=2))
        return 0
    e = m["levelling_error_m"]
    pe = m["paper"]["levelling_error_m"]
    print(
        f"Levelling study: {m['config']}, controller {m['controller']}, seed {m['seed']}, "
        f"model {m['model']}"
    )
    print(f"{'':28}{'this run':>12}{'paper':>12}")
    for joint in paper.JOINTS:
        print(f"  fit {joint:<22}{m['fit_percent'][joint]:>10.2f} %{'~99 %':>12}")
    print(f"  levelling error x, max|.|{_cm(e['x_max_abs']):>15}{_cm(pe['x_max_abs']):>12}")
    print(f"  levelling error z, max|.|{_cm(e['z_max_abs']):>15}{_cm(pe['z_max_abs']):>12}")
    print(f"  levelling error x, RMSE  {_cm(e['x_rmse']):>15}")
    print(f"  levelling error z, RMSE  {_cm(e['z_rmse']):>15}")
    for name, label, ref in (
        ("pid_ideal", "PID, ideal conditions", m["paper"]["pid_ideal_levelling_error_m"]),
        ("pid", "PID, same disturbances", None),
    ):
        b = m["baselines"][name]["levelling_error_m"]
        ref_x = _cm(ref["x_max_abs"]) if ref else ""
        ref_z = _cm(ref["z_max_abs"]) if ref else ""
        print(
            f"  {label}: x {_cm(b['x_max_abs'])} {ref_x:>10} | z {_cm(b['z_max_abs'])} {ref_z:>10}"
        )
    elapsed = time.perf_counter() - started
    print(f"Wrote {out}/ (metrics.json, figures, timeseries.npz) in {elapsed:.1f} s")
    return 0


def _identify(args: argparse.Namespace) -> int:
    from pathlib import Path

    from . import plotting
    from .study import identify

    cfg = load(_config_of(args))
    fits = identify(cfg)
    table1 = cfg["paper"]["table1"] if "paper" in cfg else None
    out = {j: {**f.summary(), **({"table1": table1[j]} if table1 else {})} for j, f in fits.items()}
    if args.out is not None:
        directory = Path(args.out)
        directory.mkdir(parents=True, exist_ok=True)
        (directory / "identification.json").write_text(json.dumps(out, indent=2) + "\n")
        plotting.save(plotting.identification_figure(fits), directory / "fig2_identification.png")
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{'joint':<8}{'m':>12}{'b':>11}{'c':>8}{'fit %':>8}   Table 1 (m, b, c)")
    for j, f in fits.items():
        ref = (
            f"({table1[j]['m']:.4e}, {table1[j]['b']:.6f}, {table1[j]['c']:.3f})" if table1 else ""
        )
        print(f"{j:<8}{f.m:>12.4e}{f.b:>11.6f}{f.c:>8.4f}{f.fit_percent:>8.2f}   {ref}")
    return 0


def _rod_loops(args: argparse.Namespace) -> int:
    from . import rod_loops

    cfg = load(_config_of(args))
    fractions = (0.0, 0.5, 1.0)
    rows = []
    for fraction, q in zip(fractions, rod_loops.pass_poses(cfg, fractions), strict=True):
        for cylinder in (0, 1, 2):
            for step in (1e-3, -1e-3, 5e-3, -5e-3):
                r = rod_loops.measure(cfg, cylinder, step, q)
                rows.append({"pass_fraction": fraction, **dataclasses.asdict(r)})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(
        "pass  cylinder  step mm  bandwidth  1/t63  overshoot  peak |H|  final  omega_n  zeta"
        "  fit %"
    )
    for r in rows:
        print(
            f"{r['pass_fraction']:<6.1f}{CYLINDERS[r['cylinder']]:<10}{r['step'] * 1e3:>+7.0f}"
            f"{r['bandwidth']:>11.1f}{r['omega_t63']:>7.1f}{r['overshoot'] * 100:>10.1f}%"
            f"{r['peak']:>9.2f}{r['final']:>7.3f}{r['omega_n']:>9.1f}{r['zeta']:>6.2f}"
            f"{r['fit_percent']:>7.1f}"
        )
    return 0


def _tune_rod_loop(args: argparse.Namespace) -> int:
    from . import rod_loops

    cfg = load(_config_of(args))
    cylinder = CYLINDERS.index(args.cylinder)
    tuning = rod_loops.tune(
        cfg, cylinder, max_bandwidth=args.max_bandwidth, max_evaluations=args.evaluations
    )
    valve = tuning.overrides(cfg)["hydraulics"]["valve"]
    if args.json:
        out = {
            "cylinder": args.cylinder,
            **{k: getattr(tuning, k) for k in rod_loops.GAINS},
            "evaluations": tuning.evaluations,
            "poses": tuning.poses.tolist(),
            "loops": [dataclasses.asdict(r) for r in tuning.loops],
        }
        print(json.dumps(out, indent=2))
        return 0
    print(
        f"{args.cylinder}: {tuning.evaluations} evaluations, smallest bandwidth "
        f"{tuning.bandwidth:.1f} rad/s"
    )
    per_pose = len(tuning.loops) // len(tuning.poses)
    for i, r in enumerate(tuning.loops):
        print(
            f"  pose {i // per_pose}, step {r.step * 1e3:+.0f} mm: bandwidth {r.bandwidth:.1f} "
            f"rad/s, overshoot {r.overshoot * 100:.1f} %, peak {r.peak:.2f}, final {r.final:.3f}, "
            f"omega_n {r.omega_n:.1f}, zeta {r.zeta:.2f}"
        )
    print("[hydraulics.valve]")
    for key, values in valve.items():
        print(f"{key} = [{', '.join(f'{v:.4g}' for v in values)}]")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="excavator", description="LQG control of a hydraulic excavator")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    design = sub.add_parser("design", help="print the paper's model, K, L and closed-loop poles")
    design.add_argument("--json", action="store_true", help="print JSON instead of a table")
    design.set_defaults(run=_design)

    lev = sub.add_parser("levelling", help="run the paper's levelling study")
    _add_config_arguments(lev)
    lev.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    lev.add_argument(
        "--controller",
        choices=("lqg", "lqg-discrete", "pid"),
        default="lqg",
        help="lqg: the paper's continuous design; lqg-discrete: DARE design at --rate; pid",
    )
    lev.add_argument(
        "--rate",
        type=float,
        default=1000.0,
        help="controller rate in Hz for lqg-discrete and pid (default 1000)",
    )
    lev.add_argument(
        "--model",
        choices=("identified", "table1"),
        default="identified",
        help="linear model for the LQG design (default: identified)",
    )
    lev.add_argument("--out", default="out/levelling", help="output directory")
    lev.add_argument("--json", action="store_true", help="print the metrics as JSON")
    lev.add_argument("--gif", action="store_true", help="also write an animation of the pass")
    lev.set_defaults(run=_levelling)

    ident = sub.add_parser("identify", help="identify the joint models on the nonlinear arm")
    _add_config_arguments(ident)
    ident.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ident.add_argument("--out", default=None, help="also write identification.json and Fig. 2")
    ident.set_defaults(run=_identify)

    loops = sub.add_parser(
        "rod-loops", help="measure the inner rod-position loops at three poses of the pass"
    )
    _add_config_arguments(loops, default="realistic")
    loops.add_argument("--json", action="store_true", help="print JSON instead of a table")
    loops.set_defaults(run=_rod_loops)

    tune = sub.add_parser(
        "tune-rod-loop", help="search one cylinder's valve gains for its rod-position loop"
    )
    _add_config_arguments(tune, default="realistic")
    tune.add_argument("--cylinder", choices=CYLINDERS, required=True)
    tune.add_argument(
        "--max-bandwidth", type=float, default=30.0, help="target bandwidth in rad/s (default 30)"
    )
    tune.add_argument(
        "--evaluations", type=int, default=80, help="most plant evaluations (default 80)"
    )
    tune.add_argument("--json", action="store_true", help="print JSON instead of a table")
    tune.set_defaults(run=_tune_rod_loop)

    add_config_command(sub, _Parser, _add_config_arguments, _config_of)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except SimulationError as error:
        sys.stderr.write(f"excavator: simulation failed: {error}\n")
        return 1
    except (ExcavatorError, ValueError, OSError) as error:
        sys.stderr.write(f"excavator: error: {error}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
