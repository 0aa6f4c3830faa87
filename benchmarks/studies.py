"""Design studies: the realistic preset's 10 s levelling run against real time on one core and its
accuracy against a 1e-5 s reference (noise off, the closed-loop tip at every controller sample),
Monte Carlo throughput on the local executor, and a two-worker Dask LocalCluster against a
one-worker one on the same study.

    python benchmarks/studies.py [--quick] [--runs N] [--no-cluster]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from excavator import config, sim, studies, trajectory
from excavator.studies._tasks import nominal_spec
from excavator.study import at_controller_period

RATE = 1000.0


def one_run(cfg, spec, dt: float, backend: str) -> tuple[float, np.ndarray]:
    c = at_controller_period(
        cfg.replace({"simulation": {"dt": dt, "backend": backend}}), 1.0 / RATE
    )
    reference = trajectory.levelling(c, dt=1.0 / RATE)
    start = time.perf_counter()
    run = sim.run(c, reference, spec, seeds=[0])[0]
    return time.perf_counter() - start, run.tip


def speed_and_accuracy(quick: bool) -> list[dict]:
    cfg = config.load("realistic").replace({"noise": {"enabled": False}})
    if quick:
        cfg = cfg.set("levelling.x_end=3.64", "levelling.duration=2.0")
    duration = cfg["levelling"]["duration"]
    rows = []
    for ctl in ("pid", "lqg-discrete"):
        spec = nominal_spec(cfg, ctl, RATE)
        _, ref_tip = one_run(cfg, spec, 1e-5, "rapier")
        for backend in ("rapier", "analytic"):
            for dt in (1e-4, 1e-3):
                wall, tip = one_run(cfg, spec, dt, backend)
                dev = float(np.max(np.hypot(*(tip - ref_tip).T)))
                rows.append(
                    {
                        "controller": ctl,
                        "backend": backend,
                        "dt": dt,
                        "real_time_factor": duration / wall,
                        "max_tip_deviation_m": dev,
                    }
                )
                print(json.dumps(rows[-1]))
    return rows


def monte_carlo(runs: int, quick: bool, cluster: bool) -> dict:
    cfg = config.load("realistic")
    if quick:
        cfg = cfg.set("levelling.x_end=3.64", "levelling.duration=2.0")
    studies.monte_carlo(cfg, 1)  # the design, cached
    start = time.perf_counter()
    mc = studies.monte_carlo(cfg, runs)
    out = {
        "runs": runs,
        "local_s": time.perf_counter() - start,
        "failures": mc.summary()["failures"],
    }
    print(json.dumps(out))
    if cluster:
        from dask.distributed import Client, LocalCluster

        for workers in (1, 2):
            with (
                LocalCluster(
                    n_workers=workers,
                    processes=True,
                    threads_per_worker=1,
                    host="127.0.0.1",
                    dashboard_address=None,
                ) as lc,
                Client(lc) as c,
            ):
                studies.monte_carlo(cfg, 2 * workers, executor=c, chunk_size=1)  # warm up
                start = time.perf_counter()
                studies.monte_carlo(cfg, runs, executor=c, chunk_size=4)
                out[f"cluster_{workers}_s"] = time.perf_counter() - start
                print(json.dumps(out))
        out["cluster_speedup"] = out["cluster_1_s"] / out["cluster_2_s"]
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--no-cluster", action="store_true")
    parser.add_argument("--skip-accuracy", action="store_true")
    args = parser.parse_args(argv)
    result = {}
    if not args.skip_accuracy:
        result["single_run"] = speed_and_accuracy(args.quick)
    result["monte_carlo"] = monte_carlo(args.runs, args.quick, not args.no_cluster)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
