"""The paper's regulator and estimator gains (Table 1, sections 4.2 and 4.3): to every printed
digit, and against a 60-digit reference.

Source of the numbers: the paper, "Linear Quadratic Gaussian Control for Robotic Excavator":
Table 1 (m, b, c of each joint model 1/(m s^2 + b s + c)), section 4.2 (Q, R and the printed
K), section 4.3 (W = diag{0.1}, V = diag{0.02} and the printed L). The same numbers are in
``docs/reference/boreks2201.toml`` ([paper.table1], [paper.design]); they are copied here so
that a typo in that file cannot pass unnoticed, and ``test_hard_copy_matches_reference_toml``
checks the two against each other.

The printed L is reproduced to every printed digit except the boom's first entry: printed 0.0651,
exact 0.0642 (``docs/reference/boreks2201.md``: "report that difference, do not tune towards it").

Accuracy target: relative Frobenius error of K and L at most 1e-12 against an
extended-precision reference (``mp_riccati.py``). Measured here (Dec 2026; no Slycot installed, so
python-control's ``lqr`` is SciPy's): SciPy 1.17 ``solve_continuous_are`` K 5.5e-11, P 7.5e-14,
python-control 0.10.2 ``lqr`` the same; L (both) 1.0e-15. At 1 kHz (ZOH): SciPy / python-control
``dlqr`` K 7.4e-15.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose, assert_array_equal

sys.path.insert(0, str(Path(__file__).resolve().parent))

import mp_riccati as mpr  # noqa: E402
from excavator import lqg  # noqa: E402
from spectra import assert_same_spectrum  # noqa: E402

REFERENCE_TOML = Path(__file__).resolve().parents[1] / "docs" / "reference" / "boreks2201.toml"

# Table 1: (m, b, c) for boom, stick, bucket.
TABLE1 = {
    "boom": (1.1285e-4, 0.020057, 1.0),
    "stick": (1.0065e-4, 0.020011, 1.0),
    "bucket": (1.0001e-4, 0.020000, 1.0),
}
JOINTS = ("boom", "stick", "bucket")
# Section 4.2 and 4.3.
Q_DIAG = [1.5, 5e-4, 1.5, 5e-4, 2.0, 2e-4]
R_DIAG = [1e-5, 1e-5, 1e-5]
W_DIAG = [0.1] * 6
V_DIAG = [0.02] * 3
K_PRINTED = np.array(
    [
        [386.30, 7.06, 0, 0, 0, 0],
        [0, 0, 386.30, 7.06, 0, 0],
        [0, 0, 0, 0, 446.21, 4.46],
    ]
)
L_PRINTED_ENTRIES = [
    [0.0651, -2.4979],
    [0.0626, -2.4980],
    [0.0625, -2.4980],
]  # per joint: (angle, rate) rows
L_BOOM_FIRST_EXACT = 0.0642  # the exact value to 4 decimals; the paper prints 0.0651

DT_DISCRETE = 1e-3  # 1 kHz


def paper_model():
    """A, B, C of section 4.2. Per joint, x = (theta, theta_dot) and
    theta_ddot = (-c theta - b theta_dot + u) / m."""
    A = np.zeros((6, 6))
    B = np.zeros((6, 3))
    C = np.zeros((3, 6))
    for i, joint in enumerate(JOINTS):
        m, b, c = TABLE1[joint]
        A[2 * i, 2 * i + 1] = 1.0
        A[2 * i + 1, 2 * i] = -c / m
        A[2 * i + 1, 2 * i + 1] = -b / m
        B[2 * i + 1, i] = 1.0 / m
        C[i, 2 * i] = 1.0
    return A, B, C


def weights():
    return np.diag(Q_DIAG), np.diag(R_DIAG), np.diag(W_DIAG), np.diag(V_DIAG)


def l_printed_exact() -> np.ndarray:
    """The printed L as a 6x3 matrix, with the boom's first entry replaced by the exact 0.0642."""
    L = np.zeros((6, 3))
    for i, (angle, rate) in enumerate(L_PRINTED_ENTRIES):
        L[2 * i, i] = angle
        L[2 * i + 1, i] = rate
    L[0, 0] = L_BOOM_FIRST_EXACT
    return L


def zoh(A, B, dt):
    """ZOH through SciPy's expm of [[A, B], [0, 0]] dt (independent of the code under test)."""
    n, m = B.shape
    F = scipy.linalg.expm(np.block([[A, B], [np.zeros((m, n + m))]]) * dt)
    return F[:n, :n], F[:n, n:]


def van_loan(A, W, dt):
    """Van Loan: Wd = int_0^dt e^{As} W e^{A's} ds from expm([[-A, W], [0, A']] dt)."""
    n = A.shape[0]
    F = scipy.linalg.expm(np.block([[-A, W], [np.zeros((n, n)), A.T]]) * dt)
    Wd = F[n:, n:].T @ F[:n, n:]
    return (Wd + Wd.T) / 2


@pytest.fixture(scope="module")
def model():
    return paper_model()


@pytest.fixture(scope="module")
def lqr_reference(model):
    A, B, _ = model
    Q, R, _, _ = weights()
    return mpr.lqr_mp(A, B, Q, R)


@pytest.fixture(scope="module")
def lqe_reference(model):
    A, _, C = model
    _, _, W, V = weights()
    return mpr.lqe_mp(A, np.eye(6), C, W, V)


def test_hard_copy_matches_reference_toml():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        pytest.skip("tomllib needs Python >= 3.11")
    with REFERENCE_TOML.open("rb") as f:
        ref = tomllib.load(f)["paper"]
    for joint in JOINTS:
        t = ref["table1"][joint]
        assert (t["m"], t["b"], t["c"]) == TABLE1[joint]
    d = ref["design"]
    assert d["Q_diag"] == Q_DIAG
    assert d["R_diag"] == R_DIAG
    assert d["W_diag"] == W_DIAG
    assert d["V_diag"] == V_DIAG
    assert_array_equal(np.array(d["K_printed"], dtype=float), K_PRINTED)
    assert d["L_printed_column_entries"] == L_PRINTED_ENTRIES


def test_lqr_reproduces_printed_K(model):
    A, B, _ = model
    Q, R, _, _ = weights()
    K, S, E = lqg.lqr(A, B, Q, R)
    K = np.asarray(K)
    assert K.shape == (3, 6)
    assert_array_equal(
        np.round(K, 2), K_PRINTED
    )  # 386.30 7.06 / 386.30 7.06 / 446.21 4.46, zeros elsewhere


def test_lqe_reproduces_printed_L_except_boom_first_entry(model):
    A, _, C = model
    _, _, W, V = weights()
    L, P, E = lqg.lqe(A, np.eye(6), C, W, V)
    L = np.asarray(L)
    assert L.shape == (6, 3)
    assert_array_equal(np.round(L, 4), l_printed_exact())
    assert np.round(L[0, 0], 4) != 0.0651  # the paper's misprint is not reproduced


def test_gains_are_decoupled(model, lqr_reference, lqe_reference):
    """The joints are physically decoupled: every cross-joint entry of K and L is zero to rounding
    (python-control with Slycot puts entries of 0.01 there)."""
    A, B, C = model
    Q, R, W, V = weights()
    K = np.asarray(lqg.lqr(A, B, Q, R)[0])
    L = np.asarray(lqg.lqe(A, np.eye(6), C, W, V)[0])
    K_mask = np.kron(np.eye(3), np.ones((1, 2))).astype(bool)
    L_mask = np.kron(np.eye(3), np.ones((2, 1))).astype(bool)
    assert np.max(np.abs(K[~K_mask])) <= 1e-12 * np.linalg.norm(K)
    assert np.max(np.abs(L[~L_mask])) <= 1e-12 * np.linalg.norm(L)


def test_lqr_extended_precision(model, lqr_reference):
    A, B, _ = model
    Q, R, _, _ = weights()
    K, S, E = lqg.lqr(A, B, Q, R)
    err_K = mpr.rel_err(K, lqr_reference.K_mp)
    err_S = mpr.rel_err(S, lqr_reference.X_mp)
    assert err_K <= 1e-12, f"rel. error of K {err_K:.2e} (SciPy: 5.5e-11)"
    assert err_S <= 1e-12, f"rel. error of S {err_S:.2e} (SciPy: 7.5e-14)"
    E_ref = np.linalg.eigvals(A - B @ lqr_reference.K)
    assert_same_spectrum(E, E_ref, rtol=1e-9, atol=0.0)
    assert np.all(np.asarray(E).real < 0)


def test_lqe_extended_precision(model, lqe_reference):
    A, _, C = model
    _, _, W, V = weights()
    L, P, E = lqg.lqe(A, np.eye(6), C, W, V)
    err_L = mpr.rel_err(L, lqe_reference.K_mp)
    err_P = mpr.rel_err(P, lqe_reference.X_mp)
    assert err_L <= 1e-12, f"rel. error of L {err_L:.2e}"
    assert err_P <= 1e-12, f"rel. error of P {err_P:.2e}"
    E_ref = np.linalg.eigvals(A - lqe_reference.K @ C)
    assert_same_spectrum(E, E_ref, rtol=1e-9, atol=0.0)


def test_lqr_and_lqe_reference_reproduce_the_paper(lqr_reference, lqe_reference):
    """The oracle itself reproduces the printed digits (the tests above check the same numbers)."""
    assert_array_equal(np.round(lqr_reference.K, 2), K_PRINTED)
    assert_array_equal(np.round(lqe_reference.K, 4), l_printed_exact())


@pytest.fixture(scope="module")
def discrete_model(model):
    A, B, C = model
    Ad, Bd = zoh(A, B, DT_DISCRETE)
    return Ad, Bd, C


def test_dlqr_1khz_extended_precision(discrete_model):
    Ad, Bd, _ = discrete_model
    Q, R, _, _ = weights()
    ref = mpr.dlqr_mp(Ad, Bd, Q, R)
    K, S, E = lqg.dlqr(Ad, Bd, Q, R)
    err_K = mpr.rel_err(K, ref.K_mp)
    err_S = mpr.rel_err(S, ref.X_mp)
    assert err_K <= 1e-12, f"rel. error of K {err_K:.2e} (SciPy: 7.4e-15)"
    assert err_S <= 1e-12, f"rel. error of S {err_S:.2e}"
    # docs/reference/boreks2201.md: "with the paper's Q and R at 1 kHz the boom gain becomes
    # about [5.6, 0.11]"
    assert_allclose(np.asarray(K)[0, :2], [5.5747, 0.10595], rtol=1e-4)
    E_ref = np.linalg.eigvals(Ad - Bd @ ref.K)
    assert_same_spectrum(E, E_ref, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(E)) < 1


def test_dlqe_1khz_extended_precision(model, discrete_model):
    """Discrete estimator at 1 kHz (process noise discretised by Van Loan with SciPy's expm):
    filter gain M, predictor gain L = A M and prior covariance P, against Newton-Hewer."""
    A, _, C = model
    Ad, _, _ = discrete_model
    _, _, W, V = weights()
    Wd = van_loan(A, W, DT_DISCRETE)
    ref, M_mp = mpr.dlqe_mp(Ad, np.eye(6), C, Wd, V)
    M, P, E = lqg.dlqe(Ad, np.eye(6), C, Wd, V)
    L, P2, E2 = lqg.dlqe_predictor(Ad, np.eye(6), C, Wd, V)
    assert mpr.rel_err(M, M_mp) <= 1e-12
    assert mpr.rel_err(P, ref.X_mp) <= 1e-12
    assert mpr.rel_err(L, ref.K_mp) <= 1e-12
    assert mpr.rel_err(P2, ref.X_mp) <= 1e-12
    E_ref = np.linalg.eigvals(Ad - ref.K @ C)
    for ev in (E, E2):
        assert_same_spectrum(ev, E_ref, rtol=1e-9, atol=1e-12)
