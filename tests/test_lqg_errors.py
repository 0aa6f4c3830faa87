"""Every error path of ``excavator.lqg`` from Python.

* Malformed input (wrong shape, NaN/inf, asymmetric Q/R/W/V, R or V not positive definite, Q or W
  indefinite for the gain functions) raises ``ValueError`` whose message names the argument, and is
  not a ``RiccatiError`` (the input is rejected before any solve).
* Complex input raises ``TypeError``.
* No stabilising solution raises ``excavator.RiccatiError`` (a ``numpy.linalg.LinAlgError``) whose
  message says why: "stabilis/zable", "detectab", "imaginary axis" or "unit circle".
"""

from __future__ import annotations

import math
import re

import excavator
import numpy as np
import pytest
from excavator import lqg

RiccatiError = excavator.RiccatiError

# A valid base problem: n = 2 states, m = 1 input, p = 1 output, q = 2 noise inputs.
A = np.array([[0.0, 1.0], [-2.0, -3.0]])
B = np.array([[0.0], [1.0]])
C = np.array([[1.0, 0.0]])
Q = np.eye(2)
R = np.array([[1.0]])
S = np.array([[0.1], [0.0]])
E = np.array([[1.0, 0.1], [0.0, 1.0]])
G = np.eye(2)
W = np.eye(2)
V = np.array([[1.0]])
NE = np.array([[0.1], [0.0]])  # lqe cross covariance, q x p
QI = np.eye(3)  # lqi weight on [x; z]
NI = np.zeros((3, 1))
X0 = np.array([0.0, 0.0])
P0 = np.eye(2)


def _ad(A):
    return A / 4.0  # a stable discrete-time A for the discrete functions


# name -> (callable taking keyword arguments, the valid arguments)
FUNCTIONS = {
    "solve_care": (
        lambda A, B, Q, R, S, E: lqg.solve_care(A, B, Q, R, S=S, E=E),
        dict(A=A, B=B, Q=Q, R=R, S=S, E=E),
    ),
    "solve_dare": (
        lambda A, B, Q, R, S, E: lqg.solve_dare(A, B, Q, R, S=S, E=E),
        dict(A=_ad(A), B=B, Q=Q, R=R, S=S, E=E),
    ),
    "lqr": (lambda A, B, Q, R, N: lqg.lqr(A, B, Q, R, N), dict(A=A, B=B, Q=Q, R=R, N=S)),
    "dlqr": (lambda A, B, Q, R, N: lqg.dlqr(A, B, Q, R, N), dict(A=_ad(A), B=B, Q=Q, R=R, N=S)),
    "lqe": (
        lambda A, G, C, W, V, N: lqg.lqe(A, G, C, W, V, N),
        dict(A=A, G=G, C=C, W=W, V=V, N=NE),
    ),
    "dlqe": (
        lambda A, G, C, W, V, N: lqg.dlqe(A, G, C, W, V, N),
        dict(A=_ad(A), G=G, C=C, W=W, V=V, N=NE),
    ),
    "dlqe_predictor": (
        lambda A, G, C, W, V, N: lqg.dlqe_predictor(A, G, C, W, V, N),
        dict(A=_ad(A), G=G, C=C, W=W, V=V, N=NE),
    ),
    "lqi": (
        lambda A, B, C, Q, R, N: lqg.lqi(A, B, C, Q, R, N),
        dict(A=A, B=B, C=C, Q=QI, R=R, N=NI),
    ),
    "lqi_discrete": (
        lambda A, B, C, Q, R, N: lqg.lqi(A, B, C, Q, R, N, dt=0.1),
        dict(A=_ad(A), B=B, C=C, Q=QI, R=R, N=NI),
    ),
    "c2d": (lambda A, B: lqg.c2d(A, B, 0.1), dict(A=A, B=B)),
    "c2d_noise": (lambda A, W: lqg.c2d_noise(A, W, 0.1), dict(A=A, W=W)),
    "KalmanFilter": (
        lambda A, B, C, W, V, x0, P0: lqg.KalmanFilter(A, B, C, W, V, x0=x0, P0=P0),
        dict(A=_ad(A), B=B, C=C, W=W, V=V, x0=X0, P0=P0),
    ),
}

# A wrong shape for each argument (each incompatible with the otherwise valid problem).
WRONG_SHAPES = {
    "A": [np.ones((2, 3)), np.ones((2, 2, 1))],
    "B": [np.ones((3, 1)), np.ones((1, 2))],
    "C": [np.ones((1, 3)), np.ones((1, 1))],
    "G": [np.ones((3, 2))],
    "Q": [np.eye(3), np.ones((2, 3))],
    "R": [np.eye(2)],
    "S": [np.ones((3, 1)), np.ones((2, 2))],
    "E": [np.eye(3), np.ones((2, 3))],
    "W": [np.eye(3)],
    "V": [np.eye(2)],
    "N": [np.ones((3, 1)), np.ones((2, 2))],
    "x0": [np.zeros(3)],
    "P0": [np.eye(3)],
}
LQI_WRONG_SHAPES = {"Q": [np.eye(2), np.eye(4)], "N": [np.ones((2, 1))]}  # Q, N are (n+p)-sized


def _names_argument(message: str, name: str) -> bool:
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", message) is not None


def expect_value_error(call, name):
    with pytest.raises(ValueError) as info:
        call()
    assert not isinstance(info.value, RiccatiError), f"malformed {name} reached the solver"
    assert _names_argument(str(info.value), name), f"message does not name {name!r}: {info.value}"


def _cases():
    cases = []
    for fname, (_, valid) in FUNCTIONS.items():
        for arg in valid:
            cases.append(pytest.param(fname, arg, id=f"{fname}-{arg}"))
    return cases


ALL_ARGS = _cases()


def _call(fname, **override):
    f, valid = FUNCTIONS[fname]
    return f(**{**valid, **override})


def test_base_problems_are_valid():
    """The base problems solve, so every error below is caused by the one modified argument."""
    for fname in FUNCTIONS:
        _call(fname)


@pytest.mark.parametrize("fname, arg", ALL_ARGS)
def test_wrong_shape_names_argument(fname, arg):
    shapes = WRONG_SHAPES[arg]
    if fname.startswith("lqi") and arg in LQI_WRONG_SHAPES:
        shapes = LQI_WRONG_SHAPES[arg]
    for bad in shapes:
        expect_value_error(lambda bad=bad: _call(fname, **{arg: bad}), arg)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("fname, arg", ALL_ARGS)
def test_non_finite_names_argument(fname, arg, value):
    bad = np.array(FUNCTIONS[fname][1][arg], dtype=float, copy=True)
    bad.flat[0] = value
    expect_value_error(lambda: _call(fname, **{arg: bad}), arg)


@pytest.mark.parametrize("fname, arg", ALL_ARGS)
def test_complex_input_is_type_error(fname, arg):
    bad = np.array(FUNCTIONS[fname][1][arg], dtype=complex, copy=True)
    bad.flat[0] += 0.5j
    with pytest.raises(TypeError):
        _call(fname, **{arg: bad})


# --- symmetry -------------------------------------------------------------------------------------
ASYM_2 = np.array([[1.0, 0.5], [0.0, 1.0]])
ASYM_3 = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])

SYMMETRY_CASES = [
    ("solve_care", "Q", dict(Q=ASYM_2)),
    ("solve_care", "R", dict(B=np.eye(2), R=ASYM_2, S=None)),
    ("solve_dare", "Q", dict(Q=ASYM_2)),
    ("solve_dare", "R", dict(B=np.eye(2), R=ASYM_2, S=None)),
    ("lqr", "Q", dict(Q=ASYM_2)),
    ("lqr", "R", dict(B=np.eye(2), R=ASYM_2, N=None)),
    ("dlqr", "Q", dict(Q=ASYM_2)),
    ("dlqr", "R", dict(B=np.eye(2), R=ASYM_2, N=None)),
    ("lqe", "W", dict(W=ASYM_2)),
    ("lqe", "V", dict(C=np.eye(2), V=ASYM_2, N=None)),
    ("dlqe", "W", dict(W=ASYM_2)),
    ("dlqe", "V", dict(C=np.eye(2), V=ASYM_2, N=None)),
    ("dlqe_predictor", "W", dict(W=ASYM_2)),
    ("lqi", "Q", dict(Q=ASYM_3)),
    ("c2d_noise", "W", dict(W=ASYM_2)),
    ("KalmanFilter", "W", dict(W=ASYM_2)),
    ("KalmanFilter", "V", dict(C=np.eye(2), V=ASYM_2)),
    ("KalmanFilter", "P0", dict(P0=ASYM_2)),
]


@pytest.mark.parametrize(
    "fname, arg, override", SYMMETRY_CASES, ids=[f"{f}-{a}" for f, a, _ in SYMMETRY_CASES]
)
def test_asymmetric_weight_names_argument(fname, arg, override):
    expect_value_error(lambda: _call(fname, **override), arg)


def test_rounding_level_asymmetry_is_accepted():
    """Q = M M' formed in floating point may be asymmetric in the last bits: not an error."""
    Qr = Q + np.array([[0.0, 1e-16], [0.0, 0.0]])
    K, _, _ = lqg.lqr(A, B, Qr, R)
    K0, _, _ = lqg.lqr(A, B, Q, R)
    np.testing.assert_allclose(K, K0, rtol=1e-12)


# --- definiteness ---------------------------------------------------------------------------------
NOT_PD = [np.array([[0.0]]), np.array([[-1.0]])]
INDEFINITE_2 = np.diag([1.0, -0.5])
INDEFINITE_3 = np.diag([1.0, 1.0, -0.5])


@pytest.mark.parametrize("fname", ["lqr", "dlqr", "lqi", "lqi_discrete"])
def test_R_not_positive_definite(fname):
    for bad in NOT_PD:
        expect_value_error(lambda bad=bad: _call(fname, R=bad), "R")
    expect_value_error(lambda: _call(fname, B=np.eye(2), R=INDEFINITE_2, N=None), "R")


@pytest.mark.parametrize("fname", ["lqe", "dlqe", "dlqe_predictor", "KalmanFilter"])
def test_V_not_positive_definite(fname):
    for bad in NOT_PD:
        expect_value_error(lambda bad=bad: _call(fname, V=bad), "V")


@pytest.mark.parametrize("fname", ["lqr", "dlqr"])
def test_Q_indefinite(fname):
    expect_value_error(lambda: _call(fname, Q=INDEFINITE_2), "Q")


@pytest.mark.parametrize("fname", ["lqi", "lqi_discrete"])
def test_lqi_Q_indefinite(fname):
    expect_value_error(lambda: _call(fname, Q=INDEFINITE_3), "Q")


@pytest.mark.parametrize("fname", ["lqe", "dlqe", "dlqe_predictor"])
def test_W_indefinite(fname):
    expect_value_error(lambda: _call(fname, W=INDEFINITE_2), "W")


def test_solve_care_accepts_indefinite_Q():
    """solve_care is the general Riccati solver (SciPy's conventions): an indefinite Q with a
    stabilising solution is valid (CAREX 11 and DAREX 4 have one). Scalar a = -1, b = 1, q = -0.5,
    r = 1: X = -1 + sqrt(0.5)."""
    X = lqg.solve_care([[-1.0]], [[1.0]], [[-0.5]], [[1.0]])
    np.testing.assert_allclose(X, [[-1.0 + math.sqrt(0.5)]], rtol=1e-14)


# --- sample period and filter vectors -------------------------------------------------------------
@pytest.mark.parametrize("dt", [0.0, -0.1, math.nan, math.inf])
def test_bad_sample_period(dt):
    expect_value_error(lambda: lqg.c2d(A, B, dt), "dt")
    expect_value_error(lambda: lqg.c2d_noise(A, W, dt), "dt")
    expect_value_error(lambda: lqg.lqi(_ad(A), B, C, QI, R, dt=dt), "dt")


def test_kalman_step_arguments():
    kf = lqg.KalmanFilter(_ad(A), B, C, W, V, x0=X0, P0=P0)
    expect_value_error(lambda: kf.predict(np.zeros(2)), "u")
    expect_value_error(lambda: kf.predict([math.nan]), "u")
    expect_value_error(lambda: kf.update(np.zeros(2)), "y")
    expect_value_error(lambda: kf.update([math.inf]), "y")
    with pytest.raises(TypeError):
        kf.predict([1j])
    with pytest.raises(TypeError):
        kf.update([1j])
    # a rejected step leaves the filter unchanged
    np.testing.assert_array_equal(np.ravel(kf.x), X0)
    np.testing.assert_array_equal(kf.P, P0)


def test_singular_descriptor():
    expect_value_error(
        lambda: lqg.solve_care(A, B, Q, R, E=np.array([[1.0, 1.0], [1.0, 1.0]])), "E"
    )
    expect_value_error(
        lambda: lqg.solve_dare(_ad(A), B, Q, R, E=np.array([[1.0, 1.0], [1.0, 1.0]])), "E"
    )


# --- no stabilising solution ----------------------------------------------------------------------
def test_riccati_error_is_linalg_error():
    assert issubclass(excavator.RiccatiError, np.linalg.LinAlgError)


def expect_riccati_error(call, cause):
    with pytest.raises(RiccatiError) as info:
        call()
    assert isinstance(info.value, np.linalg.LinAlgError)
    assert re.search(cause, str(info.value), re.IGNORECASE), f"{cause!r} not in: {info.value}"


STABILIZ = r"stabili[sz]"
DETECTAB = r"detectab"
IMAGINARY = r"imaginary axis"
UNIT_CIRCLE = r"unit circle"

OSC = np.array([[0.0, 1.0], [-1.0, 0.0]])  # undamped oscillator: eigenvalues +-i
ROT = np.array([[math.cos(0.3), -math.sin(0.3)], [math.sin(0.3), math.cos(0.3)]])  # |eig| = 1


def test_unstabilisable_continuous():
    """The mode at +1 is not reachable from B."""
    A_ = np.diag([1.0, -1.0])
    B_ = np.array([[0.0], [1.0]])
    expect_riccati_error(lambda: lqg.solve_care(A_, B_, np.eye(2), [[1.0]]), STABILIZ)
    expect_riccati_error(lambda: lqg.lqr(A_, B_, np.eye(2), [[1.0]]), STABILIZ)


def test_unstabilisable_discrete():
    A_ = np.diag([2.0, 0.5])
    B_ = np.array([[0.0], [1.0]])
    expect_riccati_error(lambda: lqg.solve_dare(A_, B_, np.eye(2), [[1.0]]), STABILIZ)
    expect_riccati_error(lambda: lqg.dlqr(A_, B_, np.eye(2), [[1.0]]), STABILIZ)


def test_lqi_more_integrators_than_inputs_is_unstabilisable():
    """Two integrated outputs driven by one input: the integrator modes cannot all be stabilised."""
    C2 = np.eye(2)
    expect_riccati_error(lambda: lqg.lqi(A, B, C2, np.eye(4), R), STABILIZ)
    expect_riccati_error(lambda: lqg.lqi(_ad(A), B, C2, np.eye(4), R, dt=0.1), STABILIZ)


def test_undetectable_filter():
    """The mode at +1 (continuous) / 2 (discrete) is not seen by C: (C, A) is not detectable."""
    C_ = np.array([[0.0, 1.0]])
    A_c = np.diag([1.0, -1.0])
    A_d = np.diag([2.0, 0.5])
    expect_riccati_error(lambda: lqg.lqe(A_c, np.eye(2), C_, np.eye(2), [[1.0]]), DETECTAB)
    expect_riccati_error(lambda: lqg.dlqe(A_d, np.eye(2), C_, np.eye(2), [[1.0]]), DETECTAB)
    expect_riccati_error(
        lambda: lqg.dlqe_predictor(A_d, np.eye(2), C_, np.eye(2), [[1.0]]), DETECTAB
    )


def test_imaginary_axis_care():
    """a = 0, b = 1, q = -1, r = 1: -X^2 - 1 = 0 has no real solution; the Hamiltonian
    [[0, -1], [1, 0]] has the simple eigenvalues +-i. Also a 2x2 version."""
    expect_riccati_error(lambda: lqg.solve_care([[0.0]], [[1.0]], [[-1.0]], [[1.0]]), IMAGINARY)
    expect_riccati_error(
        lambda: lqg.solve_care(np.zeros((2, 2)), np.eye(2), -np.eye(2), np.eye(2)), IMAGINARY
    )


def test_imaginary_axis_gains():
    """An undamped oscillator with no weight on it (lqr, Q = 0) or no noise driving it (lqe, W = 0):
    the Hamiltonian has eigenvalues on the imaginary axis and no gain can be stabilising. Either
    description of the cause is accepted (the unweighted marginal mode is also undetectable in Q,
    resp. not reachable from the noise)."""
    expect_riccati_error(
        lambda: lqg.lqr(OSC, [[0.0], [1.0]], np.zeros((2, 2)), [[1.0]]), f"{IMAGINARY}|{DETECTAB}"
    )
    expect_riccati_error(
        lambda: lqg.lqe(OSC, np.eye(2), [[1.0, 0.0]], np.zeros((2, 2)), [[1.0]]),
        f"{IMAGINARY}|{STABILIZ}|{DETECTAB}",
    )


def test_unit_circle_dare():
    """a = b = r = 1, q = -1: X^2 + X + 1 = 0 has no real root and the closed-loop eigenvalue
    1 / (1 + X) would have modulus 1. (SciPy 1.17 returns X = 2.414 here, which is no solution.)"""
    expect_riccati_error(lambda: lqg.solve_dare([[1.0]], [[1.0]], [[-1.0]], [[1.0]]), UNIT_CIRCLE)


def test_marginal_solutions_on_request():
    """Double roots on the stability boundary, in closed form. CARE a = b = r = 1, q = -1:
    X^2 - 2X + 1 = 0, X = 1, closed loop a - X = 0. DARE a = 2, b = r = 1, q = -1:
    X = 4X / (1 + X) - 1, i.e. (X - 1)^2 = 0, X = 1, closed loop 2 / (1 + X) = 1. By default
    both raise; with allow_marginal they return X to about sqrt(eps) (the maximal solution of
    a problem with infinite condition number) at a rounding-level residual."""
    cases = [
        (lqg.solve_care, (1.0, 1.0, -1.0, 1.0), IMAGINARY, 0.0),
        (lqg.solve_dare, (2.0, 1.0, -1.0, 1.0), UNIT_CIRCLE, 1.0),
    ]
    for solve, args, why, closed_loop in cases:
        expect_riccati_error(lambda solve=solve, args=args: solve(*args), why)
        X, info = solve(*args, allow_marginal=True, return_info=True)
        assert X.shape == (1, 1)
        assert abs(X[0, 0] - 1.0) < 1e-7
        assert abs(info.closed_loop_eigenvalues[0] - closed_loop) < 1e-7
        assert info.relative_residual < 1e-14


def test_allow_marginal_still_raises_without_a_solution():
    """No real solution at all, or an unreachable unstable mode: allow_marginal changes nothing."""
    expect_riccati_error(
        lambda: lqg.solve_care([[0.0]], [[1.0]], [[-1.0]], [[1.0]], allow_marginal=True), IMAGINARY
    )
    expect_riccati_error(
        lambda: lqg.solve_dare([[1.0]], [[1.0]], [[-1.0]], [[1.0]], allow_marginal=True),
        UNIT_CIRCLE,
    )
    A_ = np.diag([1.0, -1.0])
    B_ = np.array([[0.0], [1.0]])
    expect_riccati_error(
        lambda: lqg.solve_care(A_, B_, np.eye(2), [[1.0]], allow_marginal=True), STABILIZ
    )


def test_allow_marginal_leaves_stabilising_solutions_alone():
    for solve, a in ((lqg.solve_care, A), (lqg.solve_dare, _ad(A))):
        X0 = solve(a, B, np.eye(2), R)
        X1 = solve(a, B, np.eye(2), R, allow_marginal=True)
        assert np.array_equal(X0, X1)


def test_unit_circle_gains():
    """A rotation (|eig| = 1) with no weight on it / no noise driving it."""
    expect_riccati_error(
        lambda: lqg.dlqr(ROT, [[0.0], [1.0]], np.zeros((2, 2)), [[1.0]]),
        f"{UNIT_CIRCLE}|{DETECTAB}",
    )
    expect_riccati_error(
        lambda: lqg.dlqe(ROT, np.eye(2), [[1.0, 0.0]], np.zeros((2, 2)), [[1.0]]),
        f"{UNIT_CIRCLE}|{STABILIZ}|{DETECTAB}",
    )


def test_riccati_error_caught_as_linalg_error():
    with pytest.raises(np.linalg.LinAlgError):
        lqg.solve_care(np.diag([1.0, -1.0]), [[0.0], [1.0]], np.eye(2), [[1.0]])
