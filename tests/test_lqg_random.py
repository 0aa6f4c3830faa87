"""A quick subset of the random property test (``benchmarks/riccati_random.py`` runs 10,000+):
where SciPy returns a stabilising small-residual solution we return one too, with a residual no
larger than SciPy's (or below 1e-13), and nothing we return is a wrong answer."""

from __future__ import annotations

import numpy as np
import pytest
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


# Equations on which the float64 evaluation put our residual above SciPy's while the exact one
# does not (on two of them even the correctly rounded solution evaluates above SciPy's).
FLOAT64_NOISE_SEEDS = [1991, 3818, 4868, 5385, 9358]


@pytest.mark.parametrize("seed", FLOAT64_NOISE_SEEDS)
def test_float64_noise_cases_pass_the_exact_comparison(seed):
    outcome = rr.run(seed)
    assert outcome.scipy is not None
    assert not outcome.failure, outcome
    assert not outcome.wrong, outcome


def test_exact_residual_agrees_with_mpmath():
    """The integer evaluation against 40-digit mpmath, on SciPy's and our solutions."""
    checked = 0
    for seed in list(range(40)) + FLOAT64_NOISE_SEEDS:
        case = rr.draw(seed)
        for X in (rr.scipy_solution(case), rr.ours(case)):
            if not isinstance(X, np.ndarray):
                continue
            exact, reference = rr.exact_relative_residual(case, X), rr.exact_residual(case, X)
            assert abs(exact - reference) <= 1e-12 * reference, (seed, exact, reference)
            checked += 1
    assert checked > 40
