"""A Monte Carlo of the realistic machine over its documented [uncertainty] (soil, payload, link
masses, friction, bulk modulus, valve gains, loop delays and late measurements, noise), with its
summary and figures. Runs the drawn machine cannot do are counted as stalled. Add
--scheduler tcp://host:port to run it on a Dask cluster.

    python examples/realistic_montecarlo.py [--quick] [--runs N] [--scheduler ADDRESS] [--out DIR]
"""

import argparse
import json

from excavator import config, studies

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--quick", action="store_true", help="a short pass and few runs (tests)")
parser.add_argument("--runs", type=int, default=200)
parser.add_argument("--scheduler", default=None)
parser.add_argument("--out", default="out/examples/montecarlo")
args = parser.parse_args()
# Quick: a fifth of the pass in a fifth of the time (the valves and the pump set the speed).
QUICK = ["levelling.x_end=3.64", "levelling.duration=2.0"]

cfg = config.load("realistic", sets=QUICK if args.quick else [])
executor = studies.connect(args.scheduler) if args.scheduler else None
mc = studies.monte_carlo(cfg, 6 if args.quick else args.runs, executor=executor)
written = mc.write(args.out)
summary = mc.summary()
print(json.dumps(summary["levelling_error_m"], indent=1))
print(f"stalled: {summary['stalled']} of {summary['runs']}, failed: {summary['failures']}")
print("wrote", ", ".join(str(p) for p in written))
