"""The random property test at full size: ``python benchmarks/riccati_random.py --cases 10000``.

Draws the equations of ``tests/riccati_random.py`` (seeds 0..cases-1) and reports how many
SciPy solves (stabilising, relative residual <= 1e-8), how many of those we refuse or solve
worse than SciPy (residual above max(SciPy's, 1e-13)), how many wrong answers we return, and
the cases SciPy does not solve and we do. Where our float64 residual is above SciPy's, both are
evaluated again in 40-digit arithmetic (the float64 evaluation has rounding errors of its own,
which with an ill-conditioned R exceed the residual of the correctly rounded solution). Exit
status 1 if any case fails the float64 comparison.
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
    print(f"SciPy solves (stabilising, residual <= {rr.ORACLE_RESIDUAL:g}): {len(scipy_solves)}")
    print(f"  of those we refuse: {len(refused)}")
    print(f"  of those our residual > max(SciPy's, {rr.FLOOR:g}): {len(worse)}")
    print(f"wrong answers returned (not stabilising or residual > 1e-8): {len(wrong)}")
    print(f"SciPy fails, we solve: {len(only_ours)}")
    print(f"neither solves: {len(neither)}")
    print("by kind (SciPy solves / we refuse):")
    kinds = Counter(o.kind for o in scipy_solves)
    refused_kinds = Counter(o.kind for o in refused)
    for kind, count in kinds.most_common():
        print(f"  {kind}: {count} / {refused_kinds[kind]}")
    for o in (refused + worse + wrong)[:20]:
        print("FAIL", o)
    # The float64 residual carries its own rounding; where ours is above SciPy's, the two
    # solutions' residuals in 40-digit arithmetic say which solves the equation better.
    exact = {}
    for o in worse:
        case = rr.draw(o.seed)
        mine, theirs = (
            rr.exact_residual(case, rr.ours(case)),
            rr.exact_residual(case, rr.scipy_solution(case)),
        )
        exact[o.seed] = (mine, theirs)
        print(f"  seed {o.seed} in 40 digits: ours {mine:.2e}, SciPy's {theirs:.2e}")
    worse_exact = [seed for seed, (mine, theirs) in exact.items() if mine > max(theirs, rr.FLOOR)]
    print(f"  of those worse in 40-digit arithmetic too: {len(worse_exact)}")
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
            worse_in_40_digits=worse_exact,
            residuals_in_40_digits={seed: dict(ours=m, scipy=t) for seed, (m, t) in exact.items()},
            wrong=len(wrong),
            only_ours=[o.seed for o in only_ours],
            neither=len(neither),
        )
        args.json.write_text(json.dumps(summary, indent=1))
    return 1 if failures or wrong else 0


if __name__ == "__main__":
    sys.exit(main())
