"""A quick subset of the random property test (``benchmarks/riccati_random.py`` runs 10,000+):
where SciPy returns a stabilising small-residual solution we return one too, with a residual no
larger than SciPy's (or below 1e-13), and nothing we return is a wrong answer."""

from __future__ import annotations

import riccati_random as rr

QUICK_CASES = 300


def test_random_equations_solved_wherever_scipy_solves():
    outcomes = [rr.run(seed) for seed in range(QUICK_CASES)]
    solved_by_scipy = [o for o in outcomes if o.scipy is not None]
    assert len(solved_by_scipy) > QUICK_CASES // 3
    failures = [o for o in outcomes if o.failure]
    assert not failures, failures[:5]
    wrong = [o for o in outcomes if o.wrong]
    assert not wrong, wrong[:5]
