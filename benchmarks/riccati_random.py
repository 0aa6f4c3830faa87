"""The random property test at full size: ``python benchmarks/riccati_random.py --cases 10000``.

Draws the equations of ``tests/riccati_random.py`` (seeds 0..cases-1) and reports how many
SciPy solves (stabilising, relative residual <= 1e-8), how many of those we refuse or solve
worse than SciPy (residual above max(SciPy's, 1e-13)), how many wrong answers we return, and
the cases SciPy does not solve and we do. Every residual here is exact (the float64 data and
solutions taken as exact, evaluated in integer arithmetic): the float64 evaluation has rounding
errors of its own, which with an ill-conditioned R exceed the residual of the correctly rounded
solution, so it cannot say which of two solutions solves the equation better. What the float64
evaluation would have said is reported beside, with the seeds where it disagrees. Exit status 1
if any case fails.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import riccati_random as rr  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=10000)
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--json", type=Path, help="write the outcomes' summary here")
    args = parser.parse_args()
    started = time.perf_counter()
    outcomes = [rr.run(seed) for seed in range(args.start, args.start + args.cases)]
    elapsed = time.perf_counter() - started
    scipy_solves = [o for o in outcomes if o.scipy is not None]
    failures = [o for o in outcomes if o.failure]
    refused = [o for o in failures if o.ours is None]
    worse = [o for o in failures if o.ours is not None]
    wrong = [o for o in outcomes if o.wrong]
    only_ours = [o for o in outcomes if o.scipy is None and o.ours is not None and not o.wrong]
    neither = [o for o in outcomes if o.scipy is None and o.ours is None]
    print(f"cases: {len(outcomes)} ({elapsed:.1f} s)")
    print(
        f"SciPy solves (stabilising, exact residual <= {rr.ORACLE_RESIDUAL:g}): {len(scipy_solves)}"
    )
    print(f"  of those we refuse: {len(refused)}")
    print(f"  of those our exact residual > max(SciPy's, {rr.FLOOR:g}): {len(worse)}")
    print(f"wrong answers returned (not stabilising or exact residual > 1e-8): {len(wrong)}")
    print(f"SciPy fails, we solve: {len(only_ours)}")
    print(f"neither solves: {len(neither)}")
    print("by kind (SciPy solves / we refuse):")
    kinds = Counter(o.kind for o in scipy_solves)
    refused_kinds = Counter(o.kind for o in refused)
    for kind, count in kinds.most_common():
        print(f"  {kind}: {count} / {refused_kinds[kind]}")
    for o in (refused + worse + wrong)[:20]:
        print("FAIL", o)
    # Not the criterion: the float64 evaluation's verdict, where it differs from the exact one.
    float64_worse = [o for o in scipy_solves if o.worse_in_float64]
    print(f"  by the float64 evaluation ours > max(SciPy's, {rr.FLOOR:g}): {len(float64_worse)}")
    for o in float64_worse:
        print(
            f"  seed {o.seed}: float64 ours {o.ours_float64:.2e}, SciPy's {o.scipy_float64:.2e};"
            f" exact ours {o.ours:.2e}, SciPy's {o.scipy:.2e}"
        )
    for o in only_ours[:20]:
        print(
            f"  only ours: seed {o.seed} ({o.kind}, n={o.n}, m={o.m}, "
            f"{'DARE' if o.discrete else 'CARE'}): residual {o.ours:.1e}"
        )
    if args.json:
        summary = dict(
            cases=len(outcomes),
            scipy_solves=len(scipy_solves),
            refused=len(refused),
            worse=len(worse),
            worse_seeds=[o.seed for o in worse],
            worse_in_float64=[o.seed for o in float64_worse],
            residuals={
                o.seed: dict(
                    ours=o.ours,
                    scipy=o.scipy,
                    ours_float64=o.ours_float64,
                    scipy_float64=o.scipy_float64,
                )
                for o in worse + float64_worse
            },
            wrong=len(wrong),
            only_ours=[o.seed for o in only_ours],
            neither=len(neither),
        )
        args.json.write_text(json.dumps(summary, indent=1))
    return 1 if failures or wrong else 0


if __name__ == "__main__":
    sys.exit(main())
