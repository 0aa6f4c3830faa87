"""CAREX / DAREX benchmarks (Benner, Laub, Mehrmann 1995) for ``solve_care`` / ``solve_dare``.

Checked per example (data and tolerances in ``riccati_cases.py``, ported from SciPy's test-suite):

* every real example passes SciPy's own residual check at SciPy's own tolerance (CAREX 11, which
  has no stabilising solution, raises ``RiccatiError`` by default and passes it with
  ``allow_marginal=True``, which returns the almost-stabilising solution SciPy returns);
* the five examples SciPy marks as known failures (CAREX 7, 12, 17, 19, 20) reach a relative
  residual ``||res||_F / (sum of the Frobenius norms of the equation's terms) <= 1e-10`` (the target
  asks for 3 of 5; ``test_carex_known_failures_at_least_three`` states that target on its own);
* the solution agrees with SciPy's where SciPy succeeds, within ten times SciPy's own measured
  error (``SCIPY_CARE_ERROR`` / ``SCIPY_DARE_ERROR`` below) and in any case to 1e-10;
* for the small examples (n <= 10) it agrees, to the same tolerance, with a 60-digit Newton
  reference (``mp_riccati.py``);
* the generalized examples (descriptor E, cross term S) pass SciPy's checks;
* SciPy's complex DARE examples are rejected with ``TypeError`` (this API is real-only).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose, assert_array_almost_equal

sys.path.insert(0, str(Path(__file__).resolve().parent))

import excavator
import mp_riccati as mpr  # noqa: E402
import riccati_cases as rc  # noqa: E402
from excavator import lqg  # noqa: E402

# SciPy 1.17's relative Frobenius error ||X_scipy - X_ref|| / ||X_ref||, measured on this machine
# (Dec 2026). X_ref is the 60-digit Newton solution of mp_riccati for n <= 10; for n > 10 it is
# SciPy's solution refined by Newton steps whose residual is evaluated in long double until the
# update stalls (CAREX 6: 6.9e-13, 15: 3.9e-15, 16: 2.9e-15, 18: 3.1e-10; DAREX 15: 2.9e-13).
SCIPY_CARE_ERROR = {
    "CAREX 1": 4.9e-16,
    "CAREX 2": 8.8e-16,
    "CAREX 3": 5.6e-16,
    "CAREX 4": 1.1e-14,
    "CAREX 5": 1.5e-13,
    "CAREX 6": 6.9e-13,
    "CAREX 8": 1.2e-13,
    "CAREX 9": 3.6e-15,
    "CAREX 10": 7.0e-16,
    "CAREX 13": 2.1e-11,
    "CAREX 14": 4.7e-4,
    "CAREX 15": 3.9e-15,
    "CAREX 16": 2.9e-15,
    "CAREX 18": 3.1e-10,
}
SCIPY_DARE_ERROR = {
    "SciPy gh-2251": 1.3e-15,
    "DAREX 1": 9.6e-16,
    "DAREX 2": 5.4e-16,
    "DAREX 3": 0.0,
    "DAREX 4": 8.9e-16,
    "DAREX 5": 2.0e-16,
    "DAREX 6": 1.4e-14,
    "DAREX 7": 7.0e-15,
    "DAREX 8": 9.6e-13,
    "DAREX 9": 1.8e-14,
    "DAREX 10": 3.8e-16,
    "DAREX 11": 2.3e-15,
    "DAREX 12": 8.5e-16,
    "DAREX 13": 4.0e-13,
    "DAREX 14": 1.8e-8,
    "DAREX 15": 2.9e-13,
}

# CAREX 11 has no stabilising solution in the strict sense: its Hamiltonian has the double
# (defective) eigenvalues +-i, and the solution SciPy and the collection report,
# X = [[2, 1], [1, 1]] (exact; it makes A - B K = [[0, -1], [1, 0]]), is only almost stabilising.
# It is checked against that closed form, not against Newton (whose Lyapunov operator is singular).
CAREX11_EXACT = np.array([[2.0, 1.0], [1.0, 1.0]])

RELRES_TARGET = 1e-10

# Examples without a *stabilising* solution in floating point, where this package raises
# RiccatiError by design (docs/design.md, "Benchmarks without a stabilising solution"):
# CAREX 11: the Hamiltonian has the defective eigenvalues +-i; SciPy returns the almost
#   stabilising X = [[2, 1], [1, 1]], whose closed loop has eigenvalues +-i.
NO_STABILISING_SOLUTION = {"CAREX 11"}

CAREX_PASSING = [
    c for c in rc.CAREX if not c.knownfailure and c.name not in NO_STABILISING_SOLUTION
]
KNOWN_FAILURES_SOLVED = [
    c for c in rc.CAREX_KNOWN_FAILURES if c.name not in NO_STABILISING_SOLUTION
]


def _ids(cases):
    return [c.name for c in cases]


def _f(M) -> np.ndarray:
    return np.atleast_2d(np.asarray(M, dtype=np.float64))


def care_relative_residual(A, B, Q, R, X, E=None, S=None) -> float:
    """||res||_F / (||A'XE|| + ||E'XA|| + ||(E'XB + S) R^-1 (B'XE + S')|| + ||Q||), Frobenius."""
    A, B, Q, R, X = (_f(M) for M in (A, B, Q, R, X))
    E = np.eye(A.shape[0]) if E is None else _f(E)
    S = np.zeros_like(B) if S is None else _f(S)
    F = E.T @ X @ B + S
    terms = [A.T @ X @ E, E.T @ X @ A, F @ np.linalg.solve(R, F.T), Q]
    res = terms[0] + terms[1] - terms[2] + terms[3]
    return float(np.linalg.norm(res) / sum(np.linalg.norm(t) for t in terms))


def dare_relative_residual(A, B, Q, R, X, E=None, S=None) -> float:
    A, B, Q, R, X = (_f(M) for M in (A, B, Q, R, X))
    E = np.eye(A.shape[0]) if E is None else _f(E)
    S = np.zeros_like(B) if S is None else _f(S)
    F = A.T @ X @ B + S
    terms = [A.T @ X @ A, E.T @ X @ E, F @ np.linalg.solve(R + B.T @ X @ B, F.T), Q]
    res = terms[0] - terms[1] - terms[2] + terms[3]
    return float(np.linalg.norm(res) / sum(np.linalg.norm(t) for t in terms))


def rel_diff(X, Y) -> float:
    return float(np.linalg.norm(np.asarray(X) - np.asarray(Y)) / np.linalg.norm(Y))


@functools.cache
def _cached_solve(kind: str, name: str):
    """One solve per example and test run (CAREX 20 is 421 x 421); a raised error is cached too."""
    cases, solver = (rc.CAREX, lqg.solve_care) if kind == "care" else (rc.DARE_REAL, lqg.solve_dare)
    c = next(c for c in cases if c.name == name)
    try:
        return solver(c.A, c.B, c.Q, c.R), None
    except Exception as exc:  # re-raised by the caller, in every test that uses the example
        return None, exc


def _care(name: str) -> np.ndarray:
    X, exc = _cached_solve("care", name)
    if exc is not None:
        raise exc
    return X


def _dare(name: str) -> np.ndarray:
    X, exc = _cached_solve("dare", name)
    if exc is not None:
        raise exc
    return X


def _check_solution_shape(X, n):
    X = np.asarray(X)
    assert X.shape == (n, n)
    assert X.dtype == np.float64
    assert np.all(np.isfinite(X))
    assert_allclose(X, X.T, rtol=0, atol=1e-13 * np.linalg.norm(X))


# --------------------------------------------------------------------------------------------------
# CARE
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case", CAREX_PASSING, ids=_ids(CAREX_PASSING))
def test_carex_scipy_residual_check(case):
    """SciPy's TestSolveContinuousAre check, verbatim: 0 = XA + A'X - XB R^-1 B'X + Q."""
    a, b, q, r = case.A, case.B, case.Q, case.R
    x = _care(case.name)
    _check_solution_shape(x, np.asarray(a).shape[0])
    res = x @ a + a.conj().T @ x + q
    out_fact = x @ b
    res -= out_fact @ scipy.linalg.solve(np.atleast_2d(r), out_fact.conj().T)
    assert_array_almost_equal(res, np.zeros_like(res), decimal=case.tol)


@pytest.mark.parametrize("name", sorted(NO_STABILISING_SOLUTION))
def test_carex_without_stabilising_solution_raises(name):
    with pytest.raises(excavator.RiccatiError, match="imaginary axis"):
        _care(name)


def test_carex_11_almost_stabilising_solution_on_request():
    """With ``allow_marginal=True`` the maximal solution comes back, and passes SciPy's own
    residual check at SciPy's own tolerance; X is only determined to about sqrt(eps) there (the
    problem's condition number is infinite), so it is compared with the exact X to 1e-7."""
    case = next(c for c in rc.CAREX if c.name == "CAREX 11")
    a, b, q, r = case.A, case.B, case.Q, case.R
    x, info = lqg.solve_care(a, b, q, r, allow_marginal=True, return_info=True)
    _check_solution_shape(x, np.asarray(a).shape[0])
    res = x @ a + a.conj().T @ x + q
    out_fact = x @ b
    res -= out_fact @ scipy.linalg.solve(np.atleast_2d(r), out_fact.conj().T)
    assert_array_almost_equal(res, np.zeros_like(res), decimal=case.tol)
    assert rel_diff(x, CAREX11_EXACT) < 1e-7
    # Its closed loop A - BK = [[0, -1], [1, 0]]: eigenvalues +-i.
    ev = np.sort_complex(info.closed_loop_eigenvalues)
    assert_allclose(ev, [-1j, 1j], atol=1e-6)
    assert info.relative_residual < 1e-14


@pytest.mark.parametrize("case", KNOWN_FAILURES_SOLVED, ids=_ids(KNOWN_FAILURES_SOLVED))
def test_carex_known_failure_relative_residual(case):
    """The examples SciPy cannot solve to its residual tolerance: relative residual <= 1e-10."""
    X = _care(case.name)
    _check_solution_shape(X, np.asarray(case.A).shape[0])
    relres = care_relative_residual(case.A, case.B, case.Q, case.R, X)
    assert relres <= RELRES_TARGET, f"{case.name}: relative residual {relres:.3e}"


def test_carex_known_failures_at_least_three():
    """The target: at least 3 of SciPy's 5 known-failure CAREX examples at 1e-10."""
    passed = []
    for case in rc.CAREX_KNOWN_FAILURES:
        try:
            X = _care(case.name)
        except np.linalg.LinAlgError:
            continue
        if care_relative_residual(case.A, case.B, case.Q, case.R, X) <= RELRES_TARGET:
            passed.append(case.name)
    assert len(passed) >= 3, f"only {passed} reach {RELRES_TARGET}"


CAREX_VS_SCIPY = [c for c in CAREX_PASSING if c.name in SCIPY_CARE_ERROR]


@pytest.mark.parametrize("case", CAREX_VS_SCIPY, ids=_ids(CAREX_VS_SCIPY))
def test_carex_matches_scipy(case):
    X_scipy = scipy.linalg.solve_continuous_are(case.A, case.B, case.Q, case.R)
    tol = max(1e-10, 10 * SCIPY_CARE_ERROR[case.name])
    d = rel_diff(_care(case.name), X_scipy)
    assert d <= tol, f"{case.name}: ||X - X_scipy|| / ||X_scipy|| = {d:.3e} > {tol:.1e}"


CAREX_SMALL = [c for c in CAREX_PASSING if np.asarray(c.A).shape[0] <= 10 and c.name != "CAREX 11"]


@pytest.mark.parametrize("case", CAREX_SMALL, ids=_ids(CAREX_SMALL))
def test_carex_matches_extended_precision(case):
    ref = mpr.care_mp(case.A, case.B, case.Q, case.R)
    tol = max(1e-10, 10 * SCIPY_CARE_ERROR[case.name])
    err = mpr.rel_err(_care(case.name), ref.X_mp)
    assert err <= tol, f"{case.name}: relative error {err:.3e} > {tol:.1e}"


def test_carex11_closed_form_is_not_stabilising():
    """Why CAREX 11 raises: the collection's exact X solves the equation but leaves A - B K
    with eigenvalues +-i (checked here independently of the package)."""
    case = next(c for c in rc.CAREX if c.name == "CAREX 11")
    A, B, R = _f(case.A), _f(case.B), _f(case.R)
    K = np.linalg.solve(R, B.T @ CAREX11_EXACT)
    assert care_relative_residual(case.A, case.B, case.Q, case.R, CAREX11_EXACT) < 1e-15
    assert_allclose(np.abs(np.linalg.eigvals(A - B @ K).real), 0.0, atol=1e-12)


@pytest.mark.parametrize("case", rc.GENERALIZED_CARE, ids=_ids(rc.GENERALIZED_CARE))
def test_generalized_care_scipy_check(case):
    """SciPy's test_solve_generalized_continuous_are, verbatim, and agreement with SciPy."""
    a, b, q, r, e, s = case.A, case.B, case.Q, case.R, case.E, case.S
    x = lqg.solve_care(a, b, q, r, S=s, E=e)
    _check_solution_shape(x, a.shape[0])
    res = a.conj().T.dot(x.dot(e)) + e.conj().T.dot(x.dot(a)) + q
    out_fact = e.conj().T.dot(x).dot(b) + s
    res -= out_fact.dot(scipy.linalg.solve(np.atleast_2d(r), out_fact.conj().T))
    assert_array_almost_equal(res, np.zeros_like(res), decimal=case.tol)
    X_scipy = scipy.linalg.solve_continuous_are(a, b, q, r, e=e, s=s)
    assert rel_diff(x, X_scipy) <= 1e-11
    assert care_relative_residual(a, b, q, r, x, E=e, S=s) <= 1e-12  # SciPy: 1.0e-13


def test_care_info_diagnostics():
    """``return_info=True``: the reported relative residual agrees with an independent computation
    (within a factor 100, allowing for another choice of norms), and the condition estimate
    separates a well-conditioned example (CAREX 1) from an ill-conditioned one (CAREX 14: a
    closed-loop pole at -5e-13)."""
    estimates = {}
    for name in ("CAREX 1", "CAREX 3", "CAREX 14"):
        c = next(c for c in rc.CAREX if c.name == name)
        X, info = lqg.solve_care(c.A, c.B, c.Q, c.R, return_info=True)
        assert_allclose(X, _care(name), rtol=1e-13, atol=0)
        relres, cond = info.relative_residual, info.condition_estimate
        assert isinstance(relres, float) and isinstance(cond, float)
        assert np.isfinite(relres) and relres >= 0
        assert np.isfinite(cond) and cond > 0
        ours = care_relative_residual(c.A, c.B, c.Q, c.R, X)
        assert relres <= 100 * max(ours, 1e-15), (name, relres, ours)
        assert ours <= 100 * max(relres, 1e-15), (name, relres, ours)
        estimates[name] = cond
    assert estimates["CAREX 14"] >= 1e3 * estimates["CAREX 1"], estimates


# --------------------------------------------------------------------------------------------------
# DARE
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case", rc.DARE_REAL, ids=_ids(rc.DARE_REAL))
def test_darex_scipy_residual_check(case):
    """SciPy's TestSolveDiscreteAre check, verbatim: X = A'XA - (A'XB)(R + B'XB)^-1 (B'XA) + Q."""
    a, b, q, r = case.A, case.B, case.Q, case.R
    x = _dare(case.name)
    _check_solution_shape(x, np.asarray(a).shape[0])
    bH = b.conj().T
    xa, xb = x @ a, x @ b
    res = a.conj().T @ xa - x + q
    res -= a.conj().T @ xb @ (scipy.linalg.solve(r + bH @ xb, bH) @ xa)
    assert_allclose(res, np.zeros_like(res), atol=case.tol)


@pytest.mark.parametrize("case", rc.DARE_REAL, ids=_ids(rc.DARE_REAL))
def test_darex_matches_scipy(case):
    X_scipy = scipy.linalg.solve_discrete_are(case.A, case.B, case.Q, case.R)
    tol = max(1e-10, 10 * SCIPY_DARE_ERROR[case.name])
    d = rel_diff(_dare(case.name), X_scipy)
    assert d <= tol, f"{case.name}: ||X - X_scipy|| / ||X_scipy|| = {d:.3e} > {tol:.1e}"


DARE_SMALL = [c for c in rc.DARE_REAL if np.asarray(c.A).shape[0] <= 10]


@pytest.mark.parametrize("case", DARE_SMALL, ids=_ids(DARE_SMALL))
def test_darex_matches_extended_precision(case):
    ref = mpr.dare_mp(case.A, case.B, case.Q, case.R)
    tol = max(1e-10, 10 * SCIPY_DARE_ERROR[case.name])
    err = mpr.rel_err(_dare(case.name), ref.X_mp)
    assert err <= tol, f"{case.name}: relative error {err:.3e} > {tol:.1e}"


@pytest.mark.parametrize("case", rc.GENERALIZED_DARE, ids=_ids(rc.GENERALIZED_DARE))
def test_generalized_dare_scipy_check(case):
    """SciPy's test_solve_generalized_discrete_are, verbatim, and agreement with SciPy."""
    a, b, q, r, e, s = case.A, case.B, case.Q, case.R, case.E, case.S
    x = lqg.solve_dare(a, b, q, r, S=s, E=e)
    _check_solution_shape(x, a.shape[0])
    X_scipy = scipy.linalg.solve_discrete_are(a, b, q, r, e=e, s=s)
    if e is None:
        e = np.eye(a.shape[0])
    if s is None:
        s = np.zeros_like(b)
    res = a.conj().T.dot(x.dot(a)) - e.conj().T.dot(x.dot(e)) + q
    res -= (a.conj().T.dot(x.dot(b)) + s).dot(
        scipy.linalg.solve(r + b.conj().T.dot(x.dot(b)), (b.conj().T.dot(x.dot(a)) + s.conj().T))
    )
    assert_allclose(res, np.zeros_like(res), atol=case.tol)
    assert rel_diff(x, X_scipy) <= 1e-11
    assert dare_relative_residual(a, b, q, r, x, E=e, S=s) <= 1e-12  # SciPy: <= 4.7e-13


@pytest.mark.parametrize("case", rc.DARE_COMPLEX, ids=_ids(rc.DARE_COMPLEX))
def test_complex_dare_examples_rejected(case):
    with pytest.raises(TypeError):
        lqg.solve_dare(case.A, case.B, case.Q, case.R)
