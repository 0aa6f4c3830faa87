"""Design studies: the realistic preset's 10 s levelling run against real time on one core and its
accuracy against a 1e-5 s reference run, 1000 Monte Carlo runs on the local executor, and a
two-worker Dask LocalCluster against a one-worker one on the same study.

    python benchmarks/studies.py [--quick] [--parts single,montecarlo,cluster] [--no-json]

1. ``single``: ``sim.run`` of the realistic preset's levelling pass, noise off, ``lqi-discrete``
   at the preset's ``timing.controller_rate_hz`` (designed once, on the nominal machine), one
   seed: one thread of rayon's pool runs it (``RAYON_NUM_THREADS`` is left alone: part 2 needs
   every thread of the pool). The preset as shipped and its variants (arm backend, physics
   step) are timed in one round-robin, the order rotated each round (medians over rounds).
   Accuracy: the largest distance, over every controller sample, between the run's tooth tip and
   that of a run at
   ``simulation.dt = 1e-5`` s on the rapier backend (the project's plant; its valve plant is then
   updated every 1e-4 s, see ``VALVE_STEPS`` in ``plant.rs``); a run at 1e-5 s on the
   analytic backend is the second reference, which says how well the two agree. The process's
   CPU time of each run is recorded beside its wall time (one Rust thread runs it): on a shared
   machine it says what a core of one's own would give.
2. ``montecarlo``: ``studies.monte_carlo("realistic", 1000)`` (``lqi-discrete``) on the local
   executor, both cores; the design is made (and cached) before the clock starts. Wall and CPU
   time of the process.
3. ``cluster``: a 1-worker and a 2-worker ``LocalCluster`` (processes, one thread each, loopback)
   both up; the same study runs on each in turn, the order swapped every round; the speed-up is
   the ratio of the median times.

The machine is shared: the load average (1 min) is recorded before and after every part.
Writes JSON to ``benchmarks/results/studies.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np
from _common import ROOT, machine, package_versions, quartiles, rotated_rounds
from excavator import _core, config, sim, studies, trajectory
from excavator.studies._tasks import nominal_spec
from excavator.study import at_controller_period

QUICK = ["levelling.x_end=3.64", "levelling.duration=2.0"]
REFERENCE_DT = 1e-5
#: (backend, dt) variants of part 1 besides the preset's own.
VARIANTS = [(b, dt) for b in ("rapier", "analytic") for dt in (1e-4, 2e-4, 5e-4, 1e-3)]


def load() -> float:
    return os.getloadavg()[0]


def _prepared(cfg, backend: str, dt: float, rate: float):
    c = at_controller_period(cfg.replace({"simulation": {"dt": dt, "backend": backend}}), 1 / rate)
    return c, trajectory.levelling(c, dt=1.0 / rate)


def single(quick: bool, rounds: int) -> dict:
    cfg = config.load("realistic", sets=QUICK if quick else []).replace(
        {"noise": {"enabled": False}}
    )
    rate = float(cfg["timing"]["controller_rate_hz"])
    duration = float(cfg["levelling"]["duration"])
    spec = nominal_spec(cfg, "lqi-discrete", rate)
    shipped = (cfg["simulation"]["backend"], float(cfg["simulation"]["dt"]))
    cases = {f"{b} dt={dt:g}": (b, dt) for b, dt in [shipped, *VARIANTS]}
    prepared = {k: _prepared(cfg, b, dt, rate) for k, (b, dt) in cases.items()}
    before = load()
    refs = {}
    for backend in ("rapier", "analytic"):
        c, reference = _prepared(cfg, backend, REFERENCE_DT, rate)
        start = time.perf_counter()
        refs[backend] = sim.run(c, reference, spec, seeds=[0])[0]
        refs[f"{backend}_wall_s"] = time.perf_counter() - start
    tips: dict[str, np.ndarray] = {}
    cpu: dict[str, list[float]] = {k: [] for k in cases}

    def sample(key: str) -> float:
        c, reference = prepared[key]
        start, start_cpu = time.perf_counter(), time.process_time()
        run = sim.run(c, reference, spec, seeds=[0])[0]
        wall = time.perf_counter() - start
        cpu[key].append(time.process_time() - start_cpu)
        if key in tips:
            assert np.array_equal(tips[key], run.tip), f"{key}: not bit-identical between rounds"
        tips[key] = run.tip
        return wall

    samples = rotated_rounds(list(cases), rounds, sample)
    ref_tip = refs["rapier"].tip
    rows = []
    for key, (backend, dt) in cases.items():
        wall = statistics.median(samples[key])
        dev = np.hypot(*(tips[key] - ref_tip).T)
        rows.append(
            {
                "case": key,
                "preset": (backend, dt) == shipped,
                "backend": backend,
                "dt": dt,
                "wall": quartiles(samples[key]),
                "real_time_factor": duration / wall,
                "cpu_s": statistics.median(cpu[key]),
                "real_time_factor_cpu": duration / statistics.median(cpu[key]),
                "max_tip_deviation_m": float(dev.max()),
                "t_of_max_deviation_s": float(refs["rapier"].t[int(dev.argmax())]),
            }
        )
        print(json.dumps({k: rows[-1][k] for k in rows[-1] if k != "wall"}), flush=True)
    between = float(np.max(np.hypot(*(refs["analytic"].tip - ref_tip).T)))
    return {
        "controller": "lqi-discrete",
        "rate_hz": rate,
        "duration_s": duration,
        "rounds": rounds,
        "reference": {
            "dt": REFERENCE_DT,
            "wall_s": {b: refs[f"{b}_wall_s"] for b in ("rapier", "analytic")},
            "rapier_vs_analytic_max_tip_deviation_m": between,
        },
        "rows": rows,
        "load_before": before,
        "load_after": load(),
    }


def montecarlo(quick: bool, runs: int) -> dict:
    cfg = config.load("realistic", sets=QUICK if quick else [])
    studies.monte_carlo(cfg, 2)  # the design, cached
    before = load()
    start, start_cpu = time.perf_counter(), time.process_time()
    mc = studies.monte_carlo(cfg, runs)
    wall = time.perf_counter() - start
    cpu = time.process_time() - start_cpu
    s = mc.summary()
    out = {
        "runs": runs,
        "wall_s": wall,
        "runs_per_s": runs / wall,
        "cpu_s": cpu,
        "cpu_s_per_run_median": float(mc.table["wall_time_s"].median()),
        "stalled": s["stalled"],
        "failures": s["failures"],
        "load_before": before,
        "load_after": load(),
    }
    print(json.dumps(out), flush=True)
    return out


def cluster(quick: bool, runs: int, rounds: int) -> dict:
    from dask.distributed import Client, LocalCluster

    cfg = config.load("realistic", sets=QUICK if quick else [])
    studies.monte_carlo(cfg, 1)  # the design, cached here; tasks carry it as data
    clusters, clients = {}, {}
    try:
        for workers in (1, 2):
            clusters[workers] = LocalCluster(
                n_workers=workers,
                processes=True,
                threads_per_worker=1,
                host="127.0.0.1",
                dashboard_address=None,
            )
            clients[workers] = Client(clusters[workers])
            studies.monte_carlo(cfg, 2 * workers, executor=clients[workers], chunk_size=1)
        before = load()
        names = ["1 worker", "2 workers"]

        def sample(name: str) -> float:
            client = clients[1 if name == "1 worker" else 2]
            start = time.perf_counter()
            studies.monte_carlo(cfg, runs, executor=client, chunk_size=4)
            return time.perf_counter() - start

        samples = rotated_rounds(names, rounds, sample)
    finally:
        for c in clients.values():
            c.close()
        for c in clusters.values():
            c.close()
    t1, t2 = (statistics.median(samples[n]) for n in names)
    out = {
        "runs": runs,
        "rounds": rounds,
        "chunk_size": 4,
        "1 worker": quartiles(samples[names[0]]),
        "2 workers": quartiles(samples[names[1]]),
        "speedup": t1 / t2,
        "speedup_per_round": [a / b for a, b in zip(*samples.values(), strict=True)],
        "load_before": before,
        "load_after": load(),
    }
    print(json.dumps(out), flush=True)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short pass, few runs (smoke run)")
    parser.add_argument("--parts", default="single,montecarlo,cluster")
    parser.add_argument("--runs", type=int, default=1000, help="Monte Carlo runs (part 2)")
    parser.add_argument("--cluster-runs", type=int, default=64, help="runs per study (part 3)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument(
        "--json", type=Path, default=ROOT / "benchmarks" / "results" / "studies.json"
    )
    parser.add_argument("--no-json", action="store_true")
    args = parser.parse_args(argv)
    parts = set(args.parts.split(","))
    report = {
        "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": machine(_core.__file__),
        "versions": package_versions(("numpy", "pandas", "dask", "distributed")),
        "quick": args.quick,
    }
    if "single" in parts:
        report["single"] = single(args.quick, 2 if args.quick else args.rounds)
    if "montecarlo" in parts:
        report["montecarlo"] = montecarlo(args.quick, 20 if args.quick else args.runs)
    if "cluster" in parts:
        report["cluster"] = cluster(
            args.quick, 8 if args.quick else args.cluster_runs, 2 if args.quick else args.rounds
        )
    if not args.no_json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1, default=float) + "\n")
        print(f"JSON: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
