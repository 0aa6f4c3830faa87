"""The ``excavator`` command line.

* ``excavator levelling`` — the paper's study (identification, LQG, levelling pass with soil and
  noise, PID baselines); prints a table, writes ``metrics.json``, the figures and the time series.
* ``excavator identify`` — the identification alone; with ``--data LOG``, from a machine's log
  (:mod:`excavator.cli_logs`).
* ``excavator excite`` — a plan of desired angles for an identification test on the machine.
* ``excavator design`` — the linear joint models of a configuration, the continuous design (K, L
  and poles; beside the paper's print on the ``paper`` preset's Table 1) and the discrete design
  at ``--rate``.
* ``excavator rod-loops`` — the inner rod-position loops (bandwidth, damping) at poses of the
  levelling pass, by rod-length steps on the nonlinear plant (:mod:`excavator.rod_loops`).
* ``excavator tune-rod-loop`` — search one cylinder's valve gains for its rod-position loop on the
  nonlinear plant (:func:`excavator.rod_loops.tune`); prints the gains as TOML.
* ``excavator montecarlo`` / ``excavator sweep`` — design studies over the ``[uncertainty]``
  spreads and over grids of keys, controllers and rates (:mod:`excavator.cli_studies`).
* ``excavator config show`` / ``excavator config presets`` — a resolved configuration with every
  key documented, and the presets (:mod:`excavator.cli_config`). Every command that takes
  ``--preset`` / ``--config`` also takes ``--set KEY=VALUE`` (repeatable).

Bad arguments or a bad configuration give one line on stderr and exit status 2; a simulation
that diverges gives one line and exit status 1. Anything that takes more than a couple of seconds
shows a progress bar on stderr when stderr is a terminal (and never with ``--json``).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from . import __version__, paper
from ._json import json_text, print_json
from .cli_config import add_config_command, add_set_argument, with_sets
from .cli_design import run_design
from .cli_logs import add_excite_parser, add_identify_arguments, run_identify_log
from .cli_studies import add_study_commands
from .cli_tune import add_tune_lqg_parser
from .config import Config, load
from .errors import ConfigError, ExcavatorError, SimulationError

#: Cylinder names in index order: each joint is driven by the cylinder of its name.
CYLINDERS = paper.JOINTS

#: The rod-length steps (m) of ``excavator rod-loops``: 1 and 5 mm, extend and retract.
ROD_STEPS = (1e-3, -1e-3, 5e-3, -5e-3)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage dump
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


@contextmanager
def _progress(total: int, enabled: bool, unit: str = "step") -> Iterator[Callable[[str], None]]:
    """A tqdm bar on stderr, drawn only when ``enabled`` and stderr is a terminal. Yields a
    callback that advances it by one with a label."""
    import shutil

    from tqdm import tqdm

    bar = tqdm(
        total=total,
        disable=not (enabled and sys.stderr.isatty()),
        file=sys.stderr,
        unit=unit,
        leave=False,
        # A terminal that reports no size (a bare pty) gets no bar at all from tqdm's own probe
        # (zero rows hide every bar); shutil falls back to 80 x 24.
        ncols=min(shutil.get_terminal_size().columns, 100),
        nrows=max(shutil.get_terminal_size().lines, 2),
    )

    def advance(label: str = "") -> None:
        if label:
            bar.set_description_str(label)
        bar.update()

    try:
        yield advance
    finally:
        bar.close()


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


def _writable_directory(path: str, flag: str = "--out") -> Path:
    """Create ``path`` and check that a file can be written there, before any work starts."""
    directory = Path(path)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / ".excavator-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as error:
        reason = error.strerror or str(error)
        raise ValueError(f"{flag} {path}: cannot write there ({reason})") from None
    return directory


def _positive(flag: str, value: float, kind: str = "number") -> None:
    if not (value > 0 and value != float("inf")):
        raise ValueError(f"{flag} must be a positive {kind}, got {value}")


def _cm(value: float) -> str:
    """Centimetres, with a third decimal for errors under a millimetre."""
    return f"{100 * value:.3f} cm" if abs(value) < 1e-3 else f"{100 * value:.2f} cm"


def _levelling(args: argparse.Namespace) -> int:
    from .outputs import output_steps, write_outputs
    from .study import STUDY_STEPS, levelling_study

    if args.seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {args.seed}")
    if args.rate is not None:
        _positive("--rate", args.rate, "controller rate in Hz")
    out = _writable_directory(args.out)
    started = time.perf_counter()
    total = len(STUDY_STEPS) + len(output_steps(args.gif))
    with (
        _progress(total, enabled=not args.json) as advance,
        warnings.catch_warnings(record=True) as caught,
    ):
        warnings.simplefilter("always", UserWarning)
        result = levelling_study(
            _config_of(args),
            seed=args.seed,
            controller=args.controller,
            rate=args.rate,
            use_table1=args.model == "table1",
            progress=advance,
        )
        written = write_outputs(result, out, gif=args.gif, progress=advance)
    for w in caught:
        sys.stderr.write(f"excavator: note: {w.message}\n")
    m = result.metrics
    if args.json:
        return print_json(m)
    e = m["levelling_error_m"]
    pe = m["paper"]["levelling_error_m"]
    print(
        f"Levelling study: {m['config']}, controller {m['controller']} "
        f"({m['controller_rate_hz']:g} Hz), seed {m['seed']}, model {m['model']}"
    )
    rows: list[tuple[str, str, str]] = [
        (f"tracking fit, {joint}", f"{m['fit_percent'][joint]:.2f} %", "~99 %")
        for joint in paper.JOINTS
    ]
    for axis in "xz":
        rows.append(
            (
                f"levelling error {axis}, max |.|",
                _cm(e[f"{axis}_max_abs"]),
                _cm(pe[f"{axis}_max_abs"]),
            )
        )
    for axis in "xz":
        rows.append((f"levelling error {axis}, RMSE", _cm(e[f"{axis}_rmse"]), ""))
    for name, label, ref in (
        ("pid_ideal", "PID, ideal conditions", m["paper"]["pid_ideal_levelling_error_m"]),
        ("pid", "PID, same disturbances", None),
    ):
        b = m["baselines"][name]["levelling_error_m"]
        for axis in "xz":
            rows.append(
                (
                    f"{label}, max |e_{axis}|",
                    _cm(b[f"{axis}_max_abs"]),
                    _cm(ref[f"{axis}_max_abs"]) if ref else "",
                )
            )
    for joint, g in m.get("margins", {}).items():
        if g["delay_margin_s"] is None:
            rows.append((f"margins {joint}", "no gain crossover", ""))
            continue
        rows.append(
            (
                f"margins {joint} (gain, phase, delay)",
                f"{g['gain_margin_db']:.1f} dB {g['phase_margin_deg']:.0f} deg "
                f"{1000 * g['delay_margin_s']:.0f} ms",
                "",
            )
        )
    t = m.get("timing", {})
    if t:
        print(
            f"  timing: {t['controller_rate_hz']:g} Hz, "
            f"sensor delay {1000 * t['sensor_delay']:g} ms, "
            f"actuator delay {1000 * t['actuator_delay']:g} ms"
            + (f" ({t['note']})" if "note" in t else "")
        )
    print(f"  {'':36}{'this run':>20}{'paper':>12}")
    for label, ours, theirs in rows:
        print(f"  {label:<36}{ours.strip():>20}{theirs.strip():>12}")
    print(
        "  tracking fit: MATLAB compare's fit of the actual to the desired joint angle over the\n"
        "  pass (the identification fit of each joint model is excavator identify's)"
    )
    elapsed = time.perf_counter() - started
    names = ", ".join(p.name for p in written)
    print(f"Wrote {out}/ ({names}) in {elapsed:.1f} s")
    return 0


def _identify(args: argparse.Namespace) -> int:
    from . import plotting
    from .identification import identify

    if args.data is not None:
        return run_identify_log(args)
    if args.coupled:
        raise ValueError("--coupled fits a log: give --data LOG")
    directory = _writable_directory(args.out) if args.out is not None else None
    cfg = load(_config_of(args))
    with _progress(3, enabled=not args.json) as advance:
        fits = identify(cfg, on_joint=lambda joint: advance(f"identified {joint}"))
    table1 = cfg["paper"]["table1"] if "paper" in cfg else None
    out = {j: {**f.summary(), **({"table1": table1[j]} if table1 else {})} for j, f in fits.items()}
    if directory is not None:
        (directory / "identification.json").write_text(json_text(out))
        figure = plotting.identification_figure(
            fits,
            subtitle=plotting.provenance(_config_of(args)),
            note=plotting.identification_note(cfg),
        )
        plotting.save(figure, directory / "fig2_identification.png")
    if args.json:
        return print_json(out)
    print(f"{'joint':<8}{'m':>12}{'b':>11}{'c':>8}{'ident. fit %':>14}   Table 1 (m, b, c)")
    for j, f in fits.items():
        ref = (
            f"({table1[j]['m']:.4e}, {table1[j]['b']:.6f}, {table1[j]['c']:.3f})" if table1 else ""
        )
        print(f"{j:<8}{f.m:>12.4e}{f.b:>11.6f}{f.c:>8.4f}{f.fit_percent:>14.2f}   {ref}")
    return 0


def _rod_loops(args: argparse.Namespace) -> int:
    from . import rod_loops

    cfg = load(_config_of(args))
    fractions = (0.0, 0.5, 1.0)
    rows = []
    poses = rod_loops.pass_poses(cfg, fractions)
    total = len(fractions) * len(CYLINDERS) * len(ROD_STEPS)
    with _progress(total, enabled=not args.json, unit="step") as advance:
        for fraction, q in zip(fractions, poses, strict=True):
            for cylinder, name in enumerate(CYLINDERS):
                for step in ROD_STEPS:
                    r = rod_loops.measure(cfg, cylinder, step, q)
                    rows.append({"pass_fraction": fraction, **dataclasses.asdict(r)})
                    rows[-1]["cylinder"] = name
                    advance(f"{name} {step * 1e3:+.0f} mm")
    if args.json:
        # SI units: steps in m, frequencies in rad/s, the rest fractions of the step.
        return print_json(rows)
    print(
        "pass  cylinder  step mm  bandwidth  1/t63  overshoot  peak |H|  final  omega_n  zeta"
        "  fit %"
    )
    for r in rows:
        print(
            f"{r['pass_fraction']:<6.1f}{r['cylinder']:<10}{r['step'] * 1e3:>+7.0f}"
            f"{r['bandwidth']:>11.1f}{r['omega_t63']:>7.1f}{r['overshoot'] * 100:>10.1f}%"
            f"{r['peak']:>9.2f}{r['final']:>7.3f}{r['omega_n']:>9.1f}{r['zeta']:>6.2f}"
            f"{r['fit_percent']:>7.1f}"
        )
    return 0


def _tune_rod_loop(args: argparse.Namespace) -> int:
    from . import rod_loops

    _positive("--max-bandwidth", args.max_bandwidth, "bandwidth in rad/s")
    if args.evaluations < 1:
        raise ValueError(f"--evaluations must be a positive integer, got {args.evaluations}")
    cfg = load(_config_of(args))
    cylinder = CYLINDERS.index(args.cylinder)
    with _progress(args.evaluations, enabled=not args.json, unit="eval") as advance:
        tuning = rod_loops.tune(
            cfg,
            cylinder,
            max_bandwidth=args.max_bandwidth,
            max_evaluations=args.evaluations,
            progress=lambda n: advance(f"{args.cylinder}: evaluation {n}"),
        )
    valve = tuning.overrides(cfg)["hydraulics"]["valve"]
    if args.json:
        out = {
            "cylinder": args.cylinder,
            **{k: getattr(tuning, k) for k in rod_loops.GAINS},
            "evaluations": tuning.evaluations,
            "poses": tuning.poses.tolist(),
            "loops": [{**dataclasses.asdict(r), "cylinder": args.cylinder} for r in tuning.loops],
        }
        return print_json(out)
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
    print(
        "\nTo use these gains, save the lines below as a file, e.g. tuned.toml (the arrays keep "
        "the other cylinders'\nentries of the configuration), and pass it with "
        "--config tuned.toml; or pass each array with --set hydraulics.valve.KEY=[...]:\n"
    )
    base = (
        str(Path(args.config).resolve())
        if args.config is not None
        else (args.preset or args.default_preset)
    )
    print(f'base = "{base}"\n')
    print("[hydraulics.valve]")
    for key, values in valve.items():
        print(f"{key} = [{', '.join(f'{v:.4g}' for v in values)}]")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="excavator", description="LQG control of a hydraulic excavator")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    design = sub.add_parser(
        "design", help="print a configuration's joint models, continuous and discrete LQG designs"
    )
    _add_config_arguments(design)
    design.add_argument(
        "--rate",
        type=float,
        default=1000.0,
        help="rate of the discrete design in Hz (default 1000)",
    )
    design.add_argument(
        "--model",
        default="table1",
        metavar="table1|identified|FIT.json",
        help="joint models: [paper.table1] of the configuration (default), identified on the "
        "simulator, or a fit (excavator identify --json, with or without --data)",
    )
    design.add_argument("--json", action="store_true", help="print JSON instead of a table")
    design.add_argument(
        "--out",
        default=None,
        metavar="controller.json",
        help="also write the controller file (discrete design at --rate, models, delays, "
        "operating point; docs/logs.md)",
    )
    design.set_defaults(run=run_design)

    lev = sub.add_parser("levelling", help="run the paper's levelling study")
    _add_config_arguments(lev)
    lev.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    lev.add_argument(
        "--controller",
        choices=("lqg", "lqg-discrete", "lqi-discrete", "pid"),
        default="lqg",
        help="lqg: the paper's continuous design (runs at its physics step, ignores --rate and "
        "timing.controller_rate_hz); lqg-discrete: the paper's DARE design at --rate; "
        "lqi-discrete: delay-aware LQI with integral action ([lqi] weights); pid",
    )
    lev.add_argument(
        "--rate",
        type=float,
        default=None,
        help="controller rate in Hz of the discrete controllers and the PID baselines "
        "(default: the configuration's timing.controller_rate_hz)",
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
    ident.add_argument(
        "--out",
        default=None,
        help="also write identification.json and Fig. 2 (fig_identification_log.png with --data)",
    )
    add_identify_arguments(ident)
    ident.set_defaults(run=_identify)
    add_excite_parser(sub, _add_config_arguments)

    loops = sub.add_parser(
        "rod-loops", help="measure the inner rod-position loops at three poses of the pass"
    )
    _add_config_arguments(loops, default="realistic")
    loops.add_argument(
        "--json", action="store_true", help="print JSON (SI units: steps in m) instead of a table"
    )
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
    add_study_commands(sub, _add_config_arguments, _config_of, _progress, _writable_directory)
    add_tune_lqg_parser(sub, _add_config_arguments, _config_of)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except SimulationError as error:
        sys.stderr.write(f"excavator: simulation failed: {error}\n")
        return 1
    except (ExcavatorError, ValueError) as error:
        sys.stderr.write(f"excavator: error: {error}\n")
        return 2
    except OSError as error:
        where = f"{error.filename}: " if error.filename else ""
        sys.stderr.write(f"excavator: error: {where}{error.strerror or error}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
