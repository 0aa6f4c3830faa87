"""Equations other solvers solve that the first method alone refused or got wrong, and the
checks every returned solution passes: a stabilising closed loop and a small residual, or a
``RiccatiError`` whose message names a cause (and never prints NaN).

Oracles: SciPy's ``solve_continuous_are`` / ``solve_discrete_are``, python-control's and
MATLAB's published values, and closed forms for scalar equations.
"""

from __future__ import annotations

import excavator
import numpy as np
import pytest
import scipy.linalg as sla
from excavator import lqg

RiccatiError = excavator.RiccatiError


def care_residual(A, B, Q, R, X, S=None, E=None):
    """Relative residual of the CARE (as ``relative_residual`` of the core defines it)."""
    n, m = B.shape
    E = np.eye(n) if E is None else E
    S = np.zeros((n, m)) if S is None else S
    t1 = A.T @ X @ E
    coupling = E.T @ X @ B + S
    t3 = coupling @ np.linalg.solve(R, coupling.T)
    res = t1 + t1.T - t3 + Q
    scale = 2 * np.linalg.norm(t1) + np.linalg.norm(t3) + np.linalg.norm(Q)
    return np.linalg.norm(res) / scale


def dare_residual(A, B, Q, R, X, S=None, E=None):
    n, m = B.shape
    E = np.eye(n) if E is None else E
    S = np.zeros((n, m)) if S is None else S
    t1 = A.T @ X @ A
    t2 = E.T @ X @ E
    coupling = A.T @ X @ B + S
    t3 = coupling @ np.linalg.solve(R + B.T @ X @ B, coupling.T)
    res = t1 - t2 - t3 + Q
    scale = sum(np.linalg.norm(t) for t in (t1, t2, t3, Q))
    return np.linalg.norm(res) / scale


def assert_close(X, expected, rtol):
    assert np.linalg.norm(X - expected) <= rtol * np.linalg.norm(expected), (X, expected)


# python-control mateqn_test.py::test_dare_g2 data.
G2 = dict(
    A=np.array([[-0.6, 0.0], [-0.1, -0.4]]),
    B=np.array([[1.0], [2.0]]),
    Q=np.array([[2.0, 1.0], [1.0, 3.0]]),
    R=np.array([[1.0]]),
    S=np.array([[1.0], [2.0]]),
    E=np.array([[2.0, 1.0], [1.0, 2.0]]),
)


def test_dare_with_singular_doubling_step_matches_scipy():
    d = G2
    X, info = lqg.solve_dare(d["A"], d["B"], d["Q"], d["R"], S=d["S"], E=d["E"], return_info=True)
    expected = sla.solve_discrete_are(d["A"], d["B"], d["Q"], d["R"], e=d["E"], s=d["S"])
    assert_close(X, expected, 1e-12)
    assert_close(X, np.array([[0.9407, -0.7801], [-0.7801, 1.2245]]), 1e-4)
    assert info.relative_residual < 1e-14


def test_infeasible_indefinite_r_is_a_riccati_error():
    # SciPy's TestSolveContinuousAre::test_infeasible (from arXiv:1505.04861).
    A = np.triu(np.ones((3, 3)))
    A[0, 1] = -1
    B = np.array([[1, 1, 0], [0, 0, 1]], dtype=float).T
    Q = np.full_like(A, -2) + np.diag([8, -1, -1.9])
    R = np.diag([-10.0, 0.1])
    with pytest.raises(np.linalg.LinAlgError):
        sla.solve_continuous_are(A, B, Q, R)
    with pytest.raises(RiccatiError) as info:
        lqg.solve_care(A, B, Q, R)
    assert "nan" not in str(info.value).lower()


def test_icare_documentation_example_with_indefinite_r():
    # MATLAB icare: [X1] = icare(A, B, C'C, 1) equals icare(A, [B 0], 0, blkdiag(1, -1), [0 C']).
    A = np.array([[-2.0, 1.0], [1.0, -2.0]])
    B = np.array([[1.0, 0.0], [0.0, 1.0]])
    C = np.array([[1.0, 0.0], [0.0, 1.0]])
    # A simplified analogue of the doc's H-infinity form: an indefinite R over [B, G].
    Bg = np.hstack([B, 0.5 * np.eye(2)])
    Rg = np.diag([1.0, 1.0, -1.0, -1.0])
    X = lqg.solve_care(A, Bg, C.T @ C, Rg)
    expected = sla.solve_continuous_are(A, Bg, C.T @ C, Rg)
    assert_close(X, expected, 1e-12)
    # The documented identity: both forms give the same X.
    A1 = np.array([[-1.0, 2.0], [0.0, -3.0]])
    B1 = np.array([[1.0], [1.0]])
    C1 = np.array([[1.0, 1.0]])
    X1 = lqg.solve_care(A1, B1, C1.T @ C1, np.array([[1.0]]))
    X2 = lqg.solve_care(
        A1,
        np.hstack([B1, np.zeros((2, 1))]),
        np.zeros((2, 2)),
        np.diag([1.0, -1.0]),
        S=np.hstack([np.zeros((2, 1)), C1.T]),
    )
    assert_close(X2, X1, 1e-12)
    assert_close(X1, sla.solve_continuous_are(A1, B1, C1.T @ C1, np.array([[1.0]])), 1e-12)


@pytest.mark.parametrize("function", ["lqr", "dlqr", "lqe", "dlqe"])
def test_gain_functions_still_require_positive_definite_weights(function):
    A = np.array([[0.5, 0.0], [0.0, 0.3]])
    B = np.eye(2)
    R = np.diag([1.0, -1.0])
    with pytest.raises(ValueError, match="positive definite"):
        if function in ("lqr", "dlqr"):
            getattr(lqg, function)(A, B, np.eye(2), R)
        else:
            getattr(lqg, function)(A, np.eye(2), np.eye(2), np.eye(2), R)


@pytest.mark.parametrize("solver", [lqg.solve_care, lqg.solve_dare])
def test_singular_or_nonsymmetric_r_stays_a_value_error(solver):
    A = np.array([[0.5, 0.1], [0.0, 0.3]])
    B = np.eye(2)
    with pytest.raises(ValueError, match="symmetric"):
        solver(A, B, np.eye(2), np.array([[1.0, 0.5], [0.0, -1.0]]))
    if solver is lqg.solve_care:
        with pytest.raises(ValueError, match="singular"):
            solver(A, B, np.eye(2), np.diag([1.0, 0.0]))
    # The DARE accepts a singular positive semidefinite R (only R + B'XB must be invertible),
    # not a singular indefinite one.
    with pytest.raises(ValueError, match="singular|semidefinite"):
        solver(A, B, np.eye(2), np.diag([-1.0, 0.0]))


def test_care_with_imaginary_axis_hamiltonian_raises():
    A = np.array([[2.0, -1.0], [0.0, -1.0]])
    B = np.array([[-2.0], [1.0]])
    Q = np.array([[-3.0, -2.0], [-2.0, -2.0]])
    H = np.block([[A, -B @ B.T], [-Q, -A.T]])
    assert np.min(np.abs(np.linalg.eigvals(H).real)) < 1e-12
    with pytest.raises(RiccatiError, match="imaginary axis"):
        lqg.solve_care(A, B, Q, np.array([[1.0]]), return_info=True)


def test_lqr_cross_term_without_real_solution_raises():
    # 2S - (S + 100)^2 + 1 = 0 has no real root.
    with pytest.raises(RiccatiError) as info:
        lqg.lqr([[1.0]], [[1.0]], [[1.0]], [[1.0]], N=[[100.0]])
    assert "nan" not in str(info.value).lower()


def test_dare_with_tiny_r_and_cross_term_matches_scipy():
    args = (np.array([[-1.0]]), np.array([[-2.0]]), np.array([[0.5]]), np.array([[1e-17]]))
    S = np.array([[0.1]])
    expected = sla.solve_discrete_are(*args, s=S)
    X, info = lqg.solve_dare(*args, S=S, return_info=True)
    assert_close(X, expected, 1e-9)
    assert abs(X[0, 0] - 0.3936) < 1e-4
    assert info.relative_residual < 1e-12
    assert np.all(np.abs(info.closed_loop_eigenvalues) < 1)


@pytest.mark.parametrize("n_cross", [10.0, 1e8])
def test_dlqr_with_large_cross_term_matches_scipy(n_cross):
    A, B, Q, R, N = [[2.0]], [[1.0]], [[1.0]], [[1.0]], [[n_cross]]
    try:
        expected = sla.solve_discrete_are(*map(np.array, (A, B, Q, R)), s=np.array(N))
    except np.linalg.LinAlgError:
        expected = None
    try:
        K, S, E = lqg.dlqr(A, B, Q, R, N)
    except RiccatiError as e:
        assert "nan" not in str(e).lower()
        # Refusing is only right when SciPy's answer is not a verified solution either.
        if expected is not None:
            res = dare_residual(*map(np.array, (A, B, Q, R)), expected, S=np.array(N))
            closed = 2.0 - (expected[0, 0] + n_cross) / (1 + expected[0, 0])
            assert res > 1e-8 or abs(closed) >= 1
        return
    assert np.all(np.abs(E) < 1)
    assert dare_residual(*map(np.array, (A, B, Q, R)), S, S=np.array(N)) < 1e-12
    if expected is not None:
        assert_close(S, expected, 1e-9)


def test_discrete_lqi_with_more_outputs_than_inputs_is_refused():
    rng = np.random.default_rng(5)
    for _ in range(20):
        A = rng.standard_normal((3, 3)) * 0.3
        B = rng.standard_normal((3, 2))
        C = rng.standard_normal((3, 3))
        with pytest.raises(RiccatiError) as info:
            lqg.lqi(A, B, C, np.eye(6), np.eye(2), dt=0.1)
        assert "nan" not in str(info.value).lower()


def test_cheap_control_dlqr_matches_scipy():
    A = np.diag([0.5, 3.0])
    B = np.array([[1.0], [1.0]])
    R = np.array([[1e-16]])
    expected = sla.solve_discrete_are(A, B, np.eye(2), R)
    K, S, E = lqg.dlqr(A, B, np.eye(2), R)
    assert np.all(np.abs(E) < 1)
    assert_close(S, expected, 1e-8)


@pytest.mark.parametrize("r", [1e-14, 1e-16, 1e-18])
def test_cheap_control_random_dlqr_is_never_refused_where_scipy_solves(r):
    rng = np.random.default_rng(17)
    refused = []
    for trial in range(40):
        n = int(rng.integers(2, 5))
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, 1))
        R = np.array([[r]])
        try:
            Xs = sla.solve_discrete_are(A, B, np.eye(n), R)
        except (np.linalg.LinAlgError, ValueError):
            continue
        closed = A - B @ np.linalg.solve(R + B.T @ Xs @ B, B.T @ Xs @ A)
        if max(abs(np.linalg.eigvals(closed))) >= 1 or dare_residual(A, B, np.eye(n), R, Xs) > 1e-8:
            continue
        try:
            K, X, E = lqg.dlqr(A, B, np.eye(n), R)
        except RiccatiError as e:
            refused.append((trial, str(e)))
            continue
        assert np.all(np.abs(E) < 1)
        assert dare_residual(A, B, np.eye(n), R, X) <= max(
            dare_residual(A, B, np.eye(n), R, Xs), 1e-13
        )
    assert not refused, refused


# A CARE with A = 0 and Q = 0 (one state, two inputs, an indefinite R, a cross term): the
# quadratic term (XB + S) R^-1 (B'X + S') is the whole equation. Its stabilising solution is the
# larger root X* of alpha X^2 + 2 beta X + gamma (alpha = B R^-1 B', beta = B R^-1 S',
# gamma = S R^-1 S'), where the closed loop is -sqrt(beta^2 - alpha gamma) < 0; the quadratic form
# vanishes there by cancellation, so at any float64 X (X* rounded included) the one term of the
# equation is its residual, and the relative residual is 1 in exact arithmetic.
ONLY_QUADRATIC = dict(
    B=np.array([[-6.463967478013761, 0.6093938968750408]]),
    R=np.array([[0.0, 5e5], [5e5, -3.592550368039994]]),
    S=np.array([[-0.1, -0.1]]),
)


def test_care_whose_terms_cancel_at_the_solution_cannot_be_certified():
    import mpmath

    B, R, S = ONLY_QUADRATIC["B"], ONLY_QUADRATIC["R"], ONLY_QUADRATIC["S"]
    zero = np.zeros((1, 1))
    with mpmath.workdps(50):
        b, r, s = (mpmath.matrix(M.tolist()) for M in (B, R, S))
        ri = mpmath.inverse(r)
        alpha, beta, gamma = ((u * ri * v.T)[0, 0] for u, v in ((b, b), (b, s), (s, s)))
        root = (-beta + mpmath.sqrt(beta**2 - alpha * gamma)) / alpha
        assert beta**2 - alpha * gamma > 0  # a stabilising solution exists
        x = mpmath.mpf(float(root))  # X* rounded to float64
        term = ((x * b + s) * ri * (x * b + s).T)[0, 0]
        assert term != 0  # so its relative residual |term| / |term| is 1
    expected = sla.solve_continuous_are(zero, B, zero, R, s=S)
    # SciPy returns it (to the 1e-10 a near double root allows) without a word.
    assert abs(expected[0, 0] - float(root)) <= 1e-9 * abs(float(root))
    with pytest.raises(RiccatiError, match="cannot be certified"):
        lqg.solve_care(zero, B, zero, R, S=S)
