"""One physics step of the plant with valve hydraulics (preset ``realistic``: chamber pressures,
orifice flows, spool lag, the inner loops) against the servo plant (preset ``paper``) and MuJoCo
stepping the same URDF at the same dt, in one round-robin run.

``benchmarks/sim.py`` measures the step-time target (one step <= 2x MuJoCo) on the ``paper`` preset;
this script adds the valve model, at the ``realistic`` preset's default step (1e-4 s), the arm
held at the levelling start pose with the tip in the soil (rapier backend, through
``Simulator.step(n=...)``, one thread). Run: ``python benchmarks/valve_step.py`` (about 1 min;
``--rounds 3`` for a smoke run); writes ``benchmarks/results/valve_step.json``.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from _common import ROOT, machine, package_versions, quartiles, rotated_rounds
from excavator import _core, config, sim
from sim import held_step_timer, mujoco_model, rollout_timer


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--no-json", action="store_true")
    args = parser.parse_args(argv)
    dt = float(config.load("realistic")["simulation"]["dt"])
    n = args.steps
    plants = {
        name: sim.Simulator(config.load(name).replace({"simulation": {"dt": dt}}), seed=0)
        for name in ("paper", "realistic")
    }
    q0 = {k: np.asarray(p.q).copy() for k, p in plants.items()}
    # MuJoCo's position actuators take the servo's gains, so the model comes from the paper plant;
    # the arm (URDF) is the same in both presets.
    model, mq0, _ = mujoco_model(plants["paper"])
    cases = {
        "paper (servo)": held_step_timer(plants["paper"], q0["paper"], n),
        "realistic (valve)": held_step_timer(plants["realistic"], q0["realistic"], n),
        "mujoco": rollout_timer(model, mq0, n)[0],
    }
    for f in cases.values():
        f()
    samples = rotated_rounds(list(cases), args.rounds, lambda k: cases[k]())
    stats = {k: quartiles(v) for k, v in samples.items()}
    ref = stats["mujoco"]["median_s"]
    print(f"one physics step, dt {dt:g} s, held at the levelling start pose, rapier, one thread")
    print(f"{'case':<20}{'median us':>10}{'q1-q3 us':>16}{'x MuJoCo':>10}")
    for k, s in stats.items():
        q = f"{s['q1_s'] * 1e6:.2f}-{s['q3_s'] * 1e6:.2f}"
        print(f"{k:<20}{s['median_s'] * 1e6:>10.2f}{q:>16}{s['median_s'] / ref:>10.2f}")
    if not args.no_json:
        path = ROOT / "benchmarks" / "results" / "valve_step.json"
        path.write_text(
            json.dumps(
                {
                    "dt": dt,
                    "steps": n,
                    "rounds": args.rounds,
                    "stats": stats,
                    "ratio_to_mujoco": {k: s["median_s"] / ref for k, s in stats.items()},
                    "machine": machine(_core.__file__),
                    "versions": package_versions(("excavator", "mujoco", "numpy")),
                },
                indent=2,
            )
            + "\n"
        )
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
