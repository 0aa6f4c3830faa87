"""Design studies on the command line (:mod:`excavator.studies`).

* ``excavator montecarlo [--preset|--config] [--set ...] [--controller C] [--runs N] [--seed N]
  [--scheduler ADDRESS] [--out DIR] [--json]`` writes ``DIR/runs.parquet`` (``runs.csv``
  without pyarrow), ``DIR/summary.json``, ``DIR/fig_mc_errors.png`` and
  ``DIR/fig_mc_envelope.png``; ``--json`` prints the summary.
* ``excavator sweep ... --grid KEY=V1,V2,... (repeatable) [--seeds N]`` writes ``DIR/sweep.parquet``
  (or ``.csv``) and ``DIR/summary.json`` (the percentiles per grid point).

``--scheduler tcp://host:port`` sends the runs to a Dask cluster (``pip install
"excavator[dask]"``); without it they run here on every core.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path

from . import studies
from ._json import json_text, print_json


def _common(parser: argparse.ArgumentParser, out: str) -> None:
    parser.add_argument(
        "--controller",
        choices=studies.CONTROLLERS,
        default=studies.DEFAULT_CONTROLLER,
        help=f"controller, designed once on the nominal machine (default "
        f"{studies.DEFAULT_CONTROLLER})",
    )
    parser.add_argument(
        "--rate",
        type=float,
        default=None,
        help="controller rate in Hz (default: the configuration's timing.controller_rate_hz)",
    )
    parser.add_argument("--seed", type=int, default=0, help="the study's seed (default 0)")
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a Dask scheduler (tcp://host:port) to run on; default: here, on every core",
    )
    parser.add_argument("--out", default=out, help=f"output directory (default {out})")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def _executor(args):
    return None if args.scheduler is None else studies.connect(args.scheduler)


def _montecarlo(args, config_of: Callable, progress: Callable, writable: Callable) -> int:
    if args.runs < 1:
        raise ValueError(f"--runs must be at least 1, got {args.runs}")
    out = writable(args.out)
    executor = _executor(args)
    with progress(args.runs, enabled=not args.json, unit="run") as advance:
        mc = studies.monte_carlo(
            config_of(args),
            args.runs,
            controller=args.controller,
            seed=args.seed,
            rate=args.rate,
            executor=executor,
            progress=lambda n: [advance() for _ in range(n)],
        )
        mc.write(out)
    summary = mc.summary()
    if args.json:
        return print_json(summary)
    e = summary["levelling_error_m"]
    print(
        f"Monte Carlo: {summary['config']}, controller {summary['controller']}, "
        f"{summary['runs']} runs (seed {summary['seed']}), {summary['stalled']} stalled, "
        f"{summary['failures']} failed, "
        f"{summary['wall_time_s']:.1f} s"
    )
    print(f"{'levelling error (mm)':<22}{'p50':>9}{'p95':>9}{'p99':>9}{'max':>9}")
    for key in studies.ERRORS:
        row = e[key]
        print(f"{key:<22}" + "".join(f"{1e3 * row[p]:9.2f}" for p in ("p50", "p95", "p99", "max")))
    print(f"wrote {out}/")
    return 0


def _grid(items: list[str]) -> dict[str, list]:
    grid: dict[str, list] = {}
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not key or not values:
            raise ValueError(f"--grid wants KEY=V1,V2,..., got {item!r}")
        parsed = []
        for v in values.split(","):
            try:
                parsed.append(json.loads(v))
            except json.JSONDecodeError:
                parsed.append(v)
        grid[key.strip()] = parsed
    return grid


def _sweep(args, config_of: Callable, progress: Callable, writable: Callable) -> int:
    if not args.grid:
        raise ValueError("sweep needs at least one --grid KEY=V1,V2,...")
    if args.seeds < 1:
        raise ValueError(f"--seeds must be at least 1, got {args.seeds}")
    grid = _grid(args.grid)
    out = writable(args.out)
    executor = _executor(args)
    points = 1
    for v in grid.values():
        points *= len(v)
    started = time.perf_counter()
    with progress(points * args.seeds, enabled=not args.json, unit="run") as advance:
        table = studies.sweep(
            config_of(args),
            grid,
            controller=args.controller,
            seeds=range(args.seeds),
            seed=args.seed,
            rate=args.rate,
            executor=executor,
            progress=lambda n: [advance() for _ in range(n)],
        )
    path = studies.write_table(table, Path(out) / "sweep")
    keys = [k for k in grid if k != "controller"] + ["controller"]
    points_out = []
    for combo, rows in table.groupby(keys, sort=False, dropna=False):
        ok = rows[rows["status"] == "ok"]
        stalled = int((rows["status"] == "stalled").sum())
        points_out.append(
            {
                **dict(
                    zip(keys, (c.item() if hasattr(c, "item") else c for c in combo), strict=True)
                ),
                "runs": len(rows),
                "stalled": stalled,
                "failures": int(len(rows) - len(ok) - stalled),
                "levelling_error_m": {k: studies.percentiles(ok[k]) for k in studies.ERRORS},
            }
        )
    summary = {
        "grid": grid,
        "seeds": args.seeds,
        "seed": args.seed,
        "points": points_out,
        "wall_time_s": time.perf_counter() - started,
    }
    (Path(out) / "summary.json").write_text(json_text(summary))
    if args.json:
        return print_json(summary)
    print(
        f"{'point':<50}{'runs':>5}{'stalled':>8}{'failed':>7}{'x max p95':>11}{'z max p95':>11}"
        "  (mm)"
    )
    for p in points_out:
        label = ", ".join(f"{k}={p[k]}" for k in keys)
        e = p["levelling_error_m"]
        print(
            f"{label:<50}{p['runs']:>5}{p['stalled']:>8}{p['failures']:>7}"
            f"{1e3 * e['x_max_abs']['p95']:11.2f}{1e3 * e['z_max_abs']['p95']:11.2f}"
        )
    print(f"wrote {path}")
    return 0


def add_study_commands(sub, add_config_arguments, config_of, progress, writable) -> None:
    """Register ``montecarlo`` and ``sweep`` on the subparsers ``sub``."""
    mc = sub.add_parser("montecarlo", help="Monte Carlo of the levelling pass over [uncertainty]")
    add_config_arguments(mc, default="realistic")
    mc.add_argument("--runs", type=int, default=100, help="number of runs (default 100)")
    _common(mc, "out/montecarlo")
    mc.set_defaults(run=lambda a: _montecarlo(a, config_of, progress, writable))

    sw = sub.add_parser("sweep", help="a grid over configuration keys, controllers and rates")
    add_config_arguments(sw, default="paper")
    sw.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="a dotted configuration key, controller or rate, with its values (repeatable)",
    )
    sw.add_argument("--seeds", type=int, default=1, help="runs per grid point (default 1)")
    _common(sw, "out/sweep")
    sw.set_defaults(run=lambda a: _sweep(a, config_of, progress, writable))


__all__ = ["add_study_commands"]
