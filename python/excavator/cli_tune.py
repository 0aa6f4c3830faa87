"""``excavator tune-lqg``: the weights of lqi-discrete for a configuration's plant
(:mod:`excavator.tune_lqg`), printed and written as a configuration overlay."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path


def _run(args: argparse.Namespace, config_of) -> int:
    from .tune_lqg import overlay, tune

    if args.evaluations < 1:
        raise ValueError(f"--evaluations must be at least 1, got {args.evaluations}")
    config = config_of(args)
    command = "excavator " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    quiet = args.json or not sys.stderr.isatty()

    def progress(k: int, cost: float) -> None:
        if not quiet:
            sys.stderr.write(f"\r  evaluation {k}/{args.evaluations}: cost {cost:.4f}")

    if args.seeds < 1:
        raise ValueError(f"--seeds must be at least 1, got {args.seeds}")
    tuning = tune(config, evaluations=args.evaluations, seeds=range(args.seeds), progress=progress)
    if not quiet:
        sys.stderr.write("\n")
    base = args.config if args.config is not None else (args.preset or args.default_preset)
    text = overlay(tuning, base, command)
    if args.out:
        Path(args.out).write_text(text)
    if args.json:
        print(
            json.dumps(
                {
                    "weights": tuning.weights,
                    "steps": tuning.steps,
                    "cost": tuning.cost,
                    "levelling_error_m": tuning.levelling_error_m,
                    "margins": tuning.margins,
                },
                indent=2,
            )
        )
    else:
        print(text, end="")
        e = tuning.levelling_error_m
        print(f"# steps: {', '.join(tuning.steps) or 'none (already a local optimum)'}")
        if e:
            print(
                f"# worst over seeds 0-{args.seeds - 1}: max |e_x| {100 * e['x_max_abs']:.2f} cm, "
                f"max |e_z| {100 * e['z_max_abs']:.2f} cm, RMSE z {100 * e['z_rmse']:.2f} cm; "
                f"twice the delays: max |e_z| {100 * e['z_max_abs_doubled']:.2f} cm"
            )
        for j, m in tuning.margins.items():
            print(
                f"# {j}: gain margin {m['gain_margin_db']:.1f} dB, phase margin "
                f"{m['phase_margin_deg']:.0f} deg, delay margin {1000 * m['delay_margin_s']:.0f} ms"
            )
    return 0


def add_tune_lqg_parser(sub, add_config_arguments, config_of) -> None:
    tune = sub.add_parser(
        "tune-lqg",
        help="design lqi-discrete's weights for the plant (Bryson, then a coordinate search)",
    )
    add_config_arguments(tune, default="realistic")
    tune.add_argument(
        "--evaluations",
        type=int,
        default=400,
        help="most evaluations, each the levelling pass over the seeds on the nominal and on "
        "twice the delays (default 400)",
    )
    tune.add_argument(
        "--seeds", type=int, default=10, help="seeds 0..N-1 of each evaluation (default 10)"
    )
    tune.add_argument("--out", default=None, metavar="FILE", help="write the overlay TOML here")
    tune.add_argument("--json", action="store_true", help="print JSON instead of the overlay")
    tune.set_defaults(run=lambda args: _run(args, config_of))
