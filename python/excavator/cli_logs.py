"""``excavator identify --data LOG`` and ``excavator excite``: identification from a machine's
log and the excitation plans to record one (formats in ``docs/logs.md``).

A malformed log or bad option gives one line on stderr and exit status 2 (the caller's handler
turns :class:`excavator.logs.LogError`, a ``ValueError``, into that); a poor fit or weak
excitation is a warning line on stderr and does not change the exit status.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path

import numpy as np

from . import paper
from ._json import json_text, print_json
from .subspace import DEFAULT_HORIZON

HELP_DATA = (
    "identify from a log instead of the simulator: CSV (or Parquet with pyarrow) with a header "
    "t (s), <joint>_cmd and <joint> for joints boom, stick, bucket (any subset), radians unless "
    "--degrees; see docs/logs.md"
)


def add_identify_arguments(parser: argparse.ArgumentParser) -> None:
    """The log options of ``excavator identify``."""
    group = parser.add_argument_group("identification from a log")
    group.add_argument("--data", metavar="LOG", default=None, help=HELP_DATA)
    group.add_argument(
        "--columns",
        metavar="MAP",
        default=None,
        help="other column names, e.g. t=time,boom_cmd=u1,boom=y1",
    )
    group.add_argument("--degrees", action="store_true", help="the log's angles are in degrees")
    group.add_argument(
        "--joints", default=None, help="comma list of the joints to fit (default: all in the log)"
    )
    group.add_argument(
        "--delay",
        default="auto",
        help="dead time: auto (fitted, default), 0, or SECONDS",
    )
    group.add_argument(
        "--max-delay", type=float, default=0.2, help="longest fitted dead time, s (default 0.2)"
    )
    group.add_argument(
        "--validation",
        type=float,
        default=0.3,
        help="final fraction of the log held out for the validation fit (default 0.3)",
    )
    group.add_argument(
        "--max-gap",
        type=float,
        default=None,
        help="longest allowed step between time stamps, s (default 10 median periods)",
    )
    group.add_argument(
        "--coupled",
        action="store_true",
        help="also fit one discrete state-space model of all the log's joints together "
        "(subspace identification, PO-MOESP) and compare it with the per-joint models on the "
        "held-out part",
    )
    group.add_argument(
        "--order",
        type=int,
        default=None,
        help="the coupled model's state dimension (default 2 per joint: 6)",
    )
    group.add_argument(
        "--horizon",
        type=int,
        default=None,
        help=f"the subspace method's block rows (default {DEFAULT_HORIZON}); a short log needs "
        "fewer",
    )


def _delay(text: str) -> str | float:
    if text == "auto":
        return text
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"--delay must be auto, 0 or a delay in seconds, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"--delay must be auto, 0 or a delay >= 0 in seconds, got {text!r}")
    return value


def _figure(fits: dict, source: str, coupled=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(fits), 1, figsize=(9, 2.6 * len(fits)), squeeze=False)
    for ax, (joint, f) in zip(axes[:, 0], fits.items(), strict=True):
        ax.plot(f.t, np.degrees(f.u), color="0.6", lw=0.8, label="command")
        ax.plot(f.t, np.degrees(f.y), lw=0.8, label="measured")
        ax.plot(f.t, np.degrees(f.y_model), lw=1.0, label="model")
        if coupled is not None:
            ax.plot(
                f.t,
                np.degrees(coupled.y_model[:, coupled.joints.index(joint)]),
                lw=1.0,
                ls="--",
                label=f"coupled (order {coupled.order})",
            )
        if f.split < f.t.size:
            ax.axvspan(f.t[f.split], f.t[-1], color="0.9", zorder=0, label="held out")
        val = (
            ""
            if f.validation_fit_percent is None
            else f", held out {f.validation_fit_percent:.1f} %"
        )
        ax.set_title(
            f"{joint}: m {f.m:.3g}, b {f.b:.3g}, c {f.c:.3g}, tau {f.tau * 1e3:.1f} ms; "
            f"fit {f.fit_percent:.1f} %{val}",
            fontsize=9,
        )
        ax.set_ylabel("angle (deg)")
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Identification from {source}", fontsize=10)
    fig.tight_layout()
    return fig


def run_identify_log(args: argparse.Namespace) -> int:
    """``excavator identify --data LOG``."""
    from . import plotting
    from .cli import _writable_directory
    from .logcoupled import check_options, fit_log_coupled
    from .logfit import fit_log
    from .logs import parse_columns, read_log

    directory = _writable_directory(args.out) if args.out is not None else None
    joints = None if args.joints is None else tuple(j.strip() for j in args.joints.split(","))
    if not 0.0 <= args.validation < 1.0:
        raise ValueError(f"--validation must be in [0, 1), got {args.validation}")
    if args.max_gap is not None and not args.max_gap > 0:
        raise ValueError(f"--max-gap must be a positive number of seconds, got {args.max_gap}")
    if not (math.isfinite(args.max_delay) and args.max_delay >= 0):
        raise ValueError(f"--max-delay must be a delay >= 0 in seconds, got {args.max_delay}")
    if not args.coupled:
        for flag, value in (("--order", args.order), ("--horizon", args.horizon)):
            if value is not None:
                raise ValueError(f"{flag} is an option of the coupled model: give --coupled")
    horizon = DEFAULT_HORIZON if args.horizon is None else args.horizon
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        log = read_log(
            args.data,
            columns=parse_columns(args.columns),
            degrees=args.degrees,
            joints=joints,
            max_gap=args.max_gap,
        )
        if args.coupled:
            # Before the per-joint fits, so a bad --order fails at once.
            check_options(log, args.order, horizon, args.validation)
        fits = fit_log(
            log,
            delay=_delay(args.delay),
            validation=args.validation,
            max_delay=args.max_delay,
        )
        coupled = None
        if args.coupled:
            coupled = fit_log_coupled(
                log,
                order=args.order,
                horizon=horizon,
                validation=args.validation,
                per_joint=fits,
            )
    for w in caught:
        sys.stderr.write(f"excavator: warning: {w.message}\n")
    out = {j: f.summary() for j, f in fits.items()}
    if coupled is not None:
        out["coupled"] = coupled.summary()
    if directory is not None:
        (directory / "identification.json").write_text(json_text(out))
        figure = _figure(fits, Path(args.data).name, coupled)
        plotting.save(figure, directory / "fig_identification_log.png")
    if args.json:
        return print_json(out)
    print(
        f"{'joint':<8}{'m':>11}{'b':>10}{'c':>8}{'tau ms':>8}{'fit %':>8}{'held-out %':>12}"
        "   standard errors (m, b, c, tau ms)"
    )
    for j, f in fits.items():
        se = f.std_err
        val = "" if f.validation_fit_percent is None else f"{f.validation_fit_percent:.2f}"
        print(
            f"{j:<8}{f.m:>11.4e}{f.b:>10.5f}{f.c:>8.4f}{f.tau * 1e3:>8.2f}{f.fit_percent:>8.2f}"
            f"{val:>12}   ({se['m']:.2e}, {se['b']:.2e}, {se['c']:.2e}, {se['tau'] * 1e3:.2f})"
        )
    if coupled is not None:
        _print_coupled(coupled)
    return 0


def _print_coupled(coupled) -> None:
    from .logcoupled import INITIAL_STATE_SAMPLES

    grid = "resampled onto a uniform grid" if coupled.resampled else "the log's uniform stamps"
    print(
        f"\ncoupled model (PO-MOESP): order {coupled.order}, step {coupled.model.dt * 1e3:.3f} ms "
        f"({grid}), spectral radius {np.max(np.abs(coupled.model.poles)):.4f}"
    )
    print(f"{'joint':<8}{'fit %':>8}{'held-out %':>12}{'per-joint held-out %':>22}")
    val = coupled.validation_fit_percent or {}
    per_joint = coupled.per_joint_validation_fit_percent or {}
    for j in coupled.joints:
        v = f"{val[j]:.2f}" if j in val else ""
        p = f"{per_joint[j]:.2f}" if j in per_joint else ""
        print(f"{j:<8}{coupled.fit_percent[j]:>8.2f}{v:>12}{p:>22}")
    if val:
        count = min(INITIAL_STATE_SAMPLES, coupled.t.size - coupled.split)
        print(
            "held-out fits of both models from the held-out part's initial state (least squares "
            f"on its first {count} samples)"
        )


def add_excite_parser(sub, add_config_arguments) -> None:
    """``excavator excite``."""
    from .excitation import KINDS

    excite = sub.add_parser(
        "excite", help="write a plan of desired angles for an identification test on the machine"
    )
    add_config_arguments(excite, default="realistic")
    excite.add_argument(
        "--joint",
        required=True,
        help=f"joint to excite ({', '.join(paper.JOINTS)}; a comma list excites several at once)",
    )
    excite.add_argument("--kind", choices=KINDS, required=True, help="excitation signal")
    excite.add_argument("--duration", type=float, required=True, help="plan length, s")
    excite.add_argument(
        "--amplitude-deg", type=float, default=3.0, help="peak deviation from the pose (default 3)"
    )
    excite.add_argument("--rate", type=float, default=100.0, help="plan rate, Hz (default 100)")
    excite.add_argument("--seed", type=int, default=0, help="PRBS seed (default 0)")
    excite.add_argument("--degrees", action="store_true", help="write the angles in degrees")
    excite.add_argument("--out", required=True, metavar="PLAN.csv", help="the plan to write")
    excite.set_defaults(run=run_excite)


def run_excite(args: argparse.Namespace) -> int:
    from .cli import _config_of
    from .excitation import plan
    from .logs import write_log

    if args.seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {args.seed}")
    p = plan(
        _config_of(args),
        args.joint,
        args.kind,
        args.duration,
        amplitude_deg=args.amplitude_deg,
        rate=args.rate,
        seed=args.seed,
    )
    path = write_log(args.out, p.t, p.commands(), degrees=args.degrees)
    span = ", ".join(
        f"{j} {np.degrees(p.q[:, i].min()):.2f}..{np.degrees(p.q[:, i].max()):.2f} deg"
        for i, j in enumerate(paper.JOINTS)
    )
    print(f"Wrote {path} ({p.t.size} samples at {p.rate:g} Hz; {span})")
    return 0
