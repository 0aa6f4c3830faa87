"""``excavator.lqg`` against independent oracles: SciPy, python-control, closed forms, quadrature,
and a hand-written reference Kalman filter.

Conventions assumed (the project's API conventions):
* ``lqr``/``dlqr``: python-control's (K, S, E) with cost x'Qx + u'Ru + 2 x'N u.
* ``lqe``: noise ``G w`` with E[ww'] = W, E[vv'] = V, E[wv'] = N; P solves
  A P + P A' - (P C' + G N) V^-1 (C P + N'G') + G W G' = 0 and L = (P C' + G N) V^-1
  (python-control's docstring convention; its own lqe/dlqe raise for N).
* ``dlqe``: filter gain M = P C' (C P C' + V)^-1, P the steady-state prior covariance;
  ``dlqe_predictor``: L = (A P C' + G N)(C P C' + V)^-1 (= A M when N is None);
  E = eig(A - L C) for both.
* ``lqi``: [x; z] with dz/dt = r - C x, or z[k+1] = z[k] + dt (r - C x[k]) when ``dt`` is given
  (then A, B are the discrete-time model).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from excavator import lqg
from numpy.testing import assert_allclose

sys.path.insert(0, str(Path(__file__).resolve().parent))

from spectra import assert_same_spectrum  # noqa: E402

SIZES = [1, 2, 5, 10, 30]


def rel(X, Y) -> float:
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    assert X.shape == Y.shape, (X.shape, Y.shape)
    return float(np.linalg.norm(X - Y) / np.linalg.norm(Y))


def random_system(n, seed, discrete=False):
    """A generic (hence stabilisable and detectable) system with m = p = max(1, n // 3)."""
    rng = np.random.default_rng(seed)
    m = max(1, n // 3)
    A = rng.standard_normal((n, n))
    if discrete:
        A /= math.sqrt(n)  # spectral radius about 1: some modes stable, some not
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((m, n))
    M = rng.standard_normal((n, n))
    Q = M @ M.T / n + 0.1 * np.eye(n)
    Nm = rng.standard_normal((m, m))
    R = Nm @ Nm.T / m + np.eye(m)
    S = 0.05 * rng.standard_normal((n, m))
    E = np.eye(n) + 0.1 * rng.standard_normal((n, n)) / math.sqrt(n)
    return A, B, C, Q, R, S, E


def care_relres(A, B, Q, R, X, S=None, E=None):
    n = A.shape[0]
    E = np.eye(n) if E is None else E
    S = np.zeros_like(B) if S is None else S
    F = E.T @ X @ B + S
    t = [A.T @ X @ E, E.T @ X @ A, F @ np.linalg.solve(R, F.T), Q]
    return np.linalg.norm(t[0] + t[1] - t[2] + t[3]) / sum(np.linalg.norm(x) for x in t)


def dare_relres(A, B, Q, R, X, S=None, E=None):
    n = A.shape[0]
    E = np.eye(n) if E is None else E
    S = np.zeros_like(B) if S is None else S
    F = A.T @ X @ B + S
    t = [A.T @ X @ A, E.T @ X @ E, F @ np.linalg.solve(R + B.T @ X @ B, F.T), Q]
    return np.linalg.norm(t[0] - t[1] - t[2] + t[3]) / sum(np.linalg.norm(x) for x in t)


# --------------------------------------------------------------------------------------------------
# solve_care / solve_dare against SciPy (with cross term S and descriptor E)
# --------------------------------------------------------------------------------------------------
VARIANTS = ["plain", "S", "E", "S+E"]
#: Every variant at the small sizes, one large case (with the cross term).
CASES = [(n, v) for n in SIZES for v in VARIANTS] + [(200, "S")]


@pytest.mark.parametrize(("n", "variant"), CASES)
def test_solve_care_vs_scipy(n, variant):
    A, B, _, Q, R, S, E = random_system(n, seed=100 + n)
    S = S if "S" in variant else None
    E = E if "E" in variant else None
    X = lqg.solve_care(A, B, Q, R, S=S, E=E)
    X_ref = scipy.linalg.solve_continuous_are(A, B, Q, R, e=E, s=S)
    assert rel(X, X_ref) <= 1e-9
    assert care_relres(A, B, Q, R, np.asarray(X), S=S, E=E) <= 1e-12
    # stabilising: eig(A - B K, E) in the open left half plane, K = R^-1 (B'XE + S')
    Ee = np.eye(n) if E is None else E
    K = np.linalg.solve(R, B.T @ X @ Ee + (0 if S is None else S.T))
    assert np.max(scipy.linalg.eigvals(A - B @ K, Ee).real) < 0


@pytest.mark.parametrize(("n", "variant"), CASES)
def test_solve_dare_vs_scipy(n, variant):
    A, B, _, Q, R, S, E = random_system(n, seed=200 + n, discrete=True)
    S = S if "S" in variant else None
    E = E if "E" in variant else None
    X = lqg.solve_dare(A, B, Q, R, S=S, E=E)
    if E is None:
        X_ref = scipy.linalg.solve_discrete_are(A, B, Q, R, s=S)
    else:
        # SciPy 1.17's generalized DARE is inaccurate here (relative residual 3.8e-3 at n = 30), so
        # the reference solves the equivalent standard DARE: with Ah = A E^-1, Qh = E^-T Q E^-1 and
        # Sh = E^-T S, the same X solves Ah'X Ah - X - (Ah'XB + Sh)(R + B'XB)^-1 (..)' + Qh = 0.
        Ei = np.linalg.inv(E)
        Qh = Ei.T @ Q @ Ei
        Sh = None if S is None else Ei.T @ S
        X_ref = scipy.linalg.solve_discrete_are(A @ Ei, B, (Qh + Qh.T) / 2, R, s=Sh)
    assert rel(X, X_ref) <= 1e-9
    assert dare_relres(A, B, Q, R, np.asarray(X), S=S, E=E) <= 1e-12
    Ee = np.eye(n) if E is None else E
    K = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A + (0 if S is None else S.T))
    assert np.max(np.abs(scipy.linalg.eigvals(A - B @ K, Ee))) < 1


# --------------------------------------------------------------------------------------------------
# lqr / dlqr / lqe / dlqe against python-control (and SciPy where python-control has no N)
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("with_N", [False, True])
@pytest.mark.parametrize("n", SIZES)
def test_lqr_vs_control(n, with_N):
    A, B, _, Q, R, S, _ = random_system(n, seed=300 + n)
    N = S if with_N else None
    K, X, E = lqg.lqr(A, B, Q, R, N)
    Kc, Xc, Ec = control.lqr(A, B, Q, R, N) if with_N else control.lqr(A, B, Q, R)
    assert np.asarray(K).shape == (B.shape[1], n)
    assert rel(K, Kc) <= 1e-9
    assert rel(X, Xc) <= 1e-9
    assert_same_spectrum(E, Ec, rtol=1e-8)
    assert_same_spectrum(E, np.linalg.eigvals(A - B @ np.asarray(K)), rtol=1e-10)


@pytest.mark.parametrize("with_N", [False, True])
@pytest.mark.parametrize("n", SIZES)
def test_dlqr_vs_control(n, with_N):
    A, B, _, Q, R, S, _ = random_system(n, seed=400 + n, discrete=True)
    N = S if with_N else None
    K, X, E = lqg.dlqr(A, B, Q, R, N)
    Kc, Xc, Ec = control.dlqr(A, B, Q, R, N) if with_N else control.dlqr(A, B, Q, R)
    assert rel(K, Kc) <= 1e-9
    assert rel(X, Xc) <= 1e-9
    assert_same_spectrum(E, Ec, rtol=1e-8)
    assert np.max(np.abs(E)) < 1


def noise_model(n, seed):
    rng = np.random.default_rng(seed)
    A, _, C, _, _, _, _ = random_system(n, seed)
    q = max(1, n // 2)
    G = rng.standard_normal((n, q))
    Mw = rng.standard_normal((q, q))
    W = Mw @ Mw.T / q + 0.1 * np.eye(q)
    p = C.shape[0]
    Mv = rng.standard_normal((p, p))
    V = Mv @ Mv.T / p + 0.5 * np.eye(p)
    N = 0.05 * rng.standard_normal((q, p))
    return A, G, C, W, V, N


def white_noise_model(n, seed):
    """G = I (python-control checks G W G' for exact symmetry, which a general G breaks)."""
    rng = np.random.default_rng(seed)
    A, _, C, _, _, _, _ = random_system(n, seed)
    Mw = rng.standard_normal((n, n))
    W = Mw @ Mw.T / n + 0.1 * np.eye(n)
    p = C.shape[0]
    Mv = rng.standard_normal((p, p))
    V = Mv @ Mv.T / p + 0.5 * np.eye(p)
    return A, np.eye(n), C, W, V


@pytest.mark.parametrize("n", SIZES)
def test_lqe_vs_control(n):
    A, G, C, W, V = white_noise_model(n, seed=500 + n)
    L, P, E = lqg.lqe(A, G, C, W, V)
    Lc, Pc, Ec = control.lqe(A, G, C, W, V)
    assert np.asarray(L).shape == (n, C.shape[0])
    assert rel(L, Lc) <= 1e-9
    assert rel(P, Pc) <= 1e-9
    assert_same_spectrum(E, Ec, rtol=1e-8)
    assert_same_spectrum(E, np.linalg.eigvals(A - np.asarray(L) @ C), rtol=1e-10)


@pytest.mark.parametrize("with_N", [False, True])
@pytest.mark.parametrize("n", SIZES)
def test_lqe_general_G_vs_scipy(n, with_N):
    """General noise input G (n x q) and cross covariance N (python-control raises for N): the dual
    CARE with Q = G W G' and S = G N, solved by SciPy."""
    A, G, C, W, V, N = noise_model(n, seed=600 + n)
    N = N if with_N else None
    L, P, E = lqg.lqe(A, G, C, W, V, N)
    GN = np.zeros((n, C.shape[0])) if N is None else G @ N
    P_ref = scipy.linalg.solve_continuous_are(A.T, C.T, G @ W @ G.T, V, s=GN)
    L_ref = (P_ref @ C.T + GN) @ np.linalg.inv(V)
    assert rel(P, P_ref) <= 1e-9
    assert rel(L, L_ref) <= 1e-9
    assert_same_spectrum(E, np.linalg.eigvals(A - L_ref @ C), rtol=1e-8)


def dlqe_reference(A, G, C, W, V, N=None):
    S = None if N is None else G @ N
    P = scipy.linalg.solve_discrete_are(A.T, C.T, G @ W @ G.T, V, s=S)
    Sy = C @ P @ C.T + V
    M = P @ C.T @ np.linalg.inv(Sy)
    L = (A @ P @ C.T + (0 if S is None else S)) @ np.linalg.inv(Sy)
    return M, L, P


@pytest.mark.parametrize("n", SIZES)
def test_dlqe_filter_and_predictor(n):
    A, G, C, W, V = white_noise_model(n, seed=700 + n)
    A = A / math.sqrt(n)
    M, P, E = lqg.dlqe(A, G, C, W, V)
    L, P2, E2 = lqg.dlqe_predictor(A, G, C, W, V)
    M, P, L, P2 = (np.asarray(x) for x in (M, P, L, P2))
    Lc, Pc, Ec = control.dlqe(A, G, C, W, V)  # python-control's dlqe returns the PREDICTOR gain
    M_ref, L_ref, P_ref = dlqe_reference(A, G, C, W, V)
    assert rel(M, M_ref) <= 1e-9
    assert rel(L, L_ref) <= 1e-9
    assert rel(L, Lc) <= 1e-9
    assert rel(A @ M, Lc) <= 1e-9  # L = A M
    assert rel(P, Pc) <= 1e-9 and rel(P2, Pc) <= 1e-9
    # the filter gain is not the predictor gain (unless A = I)
    assert rel(M, Lc) > 1e-3
    # M is the current-estimate gain: P_post = (I - M C) P and P = A P_post A' + G W G'
    P_post = (np.eye(n) - M @ C) @ P
    assert rel(A @ P_post @ A.T + G @ W @ G.T, P) <= 1e-9
    for ev in (E, E2):
        assert_same_spectrum(ev, Ec, rtol=1e-8)
        assert_same_spectrum(ev, np.linalg.eigvals(A - A @ M @ C), rtol=1e-8)


@pytest.mark.parametrize("with_N", [False, True])
@pytest.mark.parametrize("n", SIZES)
def test_dlqe_general_G_vs_scipy(n, with_N):
    A, G, C, W, V, N = noise_model(n, seed=800 + n)
    N = N if with_N else None
    A = A / math.sqrt(n)
    M, P, E = lqg.dlqe(A, G, C, W, V, N)
    L, _, E2 = lqg.dlqe_predictor(A, G, C, W, V, N)
    M_ref, L_ref, P_ref = dlqe_reference(A, G, C, W, V, N)
    assert rel(P, P_ref) <= 1e-9
    assert rel(M, M_ref) <= 1e-9
    assert rel(L, L_ref) <= 1e-9
    for ev in (E, E2):
        assert_same_spectrum(ev, np.linalg.eigvals(A - L_ref @ C), rtol=1e-8)


# --------------------------------------------------------------------------------------------------
# Closed forms
# --------------------------------------------------------------------------------------------------
SCALARS = [
    (1.0, 1.0, 1.0, 1.0),
    (-2.0, 0.5, 3.0, 0.1),
    (3.0, -2.0, 0.5, 4.0),
    (0.0, 1.0, 2.0, 1e-4),
]


@pytest.mark.parametrize("a, b, q, r", SCALARS)
def test_scalar_care_closed_form(a, b, q, r):
    root = math.sqrt(a * a + b * b * q / r)
    X_exact = r * (a + root) / (b * b)
    K_exact = (a + root) / b
    X = lqg.solve_care([[a]], [[b]], [[q]], [[r]])
    assert_allclose(X, [[X_exact]], rtol=1e-14)
    K, S, E = lqg.lqr([[a]], [[b]], [[q]], r)  # scalar R for one input
    assert_allclose(K, [[K_exact]], rtol=1e-14)
    assert_allclose(S, [[X_exact]], rtol=1e-14)
    assert_allclose(np.asarray(E).real, [-root], rtol=1e-14)


@pytest.mark.parametrize("a, b, q, r", SCALARS + [(0.999, 0.01, 1.0, 1.0)])
def test_scalar_dare_closed_form(a, b, q, r):
    # X = a^2 X - a^2 b^2 X^2 / (r + b^2 X) + q  <=>  b^2 X^2 + (r - a^2 r - q b^2) X - q r = 0
    beta = r - a * a * r - q * b * b
    X_exact = (-beta + math.sqrt(beta * beta + 4 * b * b * q * r)) / (2 * b * b)
    K_exact = a * b * X_exact / (r + b * b * X_exact)
    X = lqg.solve_dare([[a]], [[b]], [[q]], [[r]])
    assert_allclose(X, [[X_exact]], rtol=1e-13)
    K, S, E = lqg.dlqr([[a]], [[b]], [[q]], r)
    assert_allclose(K, [[K_exact]], rtol=1e-13)
    assert_allclose(np.asarray(E).real, [a * r / (r + b * b * X_exact)], rtol=1e-12, atol=1e-15)


def test_double_integrator_closed_form():
    """A = [[0, 1], [0, 0]], B = [0; 1], Q = I, R = 1: K = [1, sqrt(3)],
    S = [[sqrt3, 1], [1, sqrt3]], closed-loop poles (-sqrt(3) +- i) / 2."""
    s3 = math.sqrt(3.0)
    K, S, E = lqg.lqr([[0, 1], [0, 0]], [[0], [1]], np.eye(2), 1.0)
    assert_allclose(K, [[1.0, s3]], rtol=1e-14)
    assert_allclose(S, [[s3, 1.0], [1.0, s3]], rtol=1e-14)
    assert_same_spectrum(E, [(-s3 + 1j) / 2, (-s3 - 1j) / 2], rtol=1e-14)


def test_double_integrator_filter_closed_form():
    """Dual: position measured, white acceleration noise of intensity 1, V = 1: L = [sqrt(2); 1]."""
    L, P, E = lqg.lqe([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], [[1.0]], [[1.0]])
    assert_allclose(L, [[math.sqrt(2.0)], [1.0]], rtol=1e-14)
    assert_allclose(P, [[math.sqrt(2.0), 1.0], [1.0, math.sqrt(2.0)]], rtol=1e-14)


def test_decoupled_diagonal_matches_scalar_closed_forms():
    """A block-diagonal problem is solved block by block: every entry against the scalar formula,
    every coupling entry exactly zero to rounding (the paper's model is of this kind)."""
    a = np.array([-1.0, 2.0, 0.5, -3.0e3])
    b = np.array([1.0, 3.0, 1e-2, 1e4])
    q = np.array([1.0, 0.1, 5.0, 2.0])
    r = np.array([1.0, 2.0, 1e-3, 1e-5])
    K, S, _ = lqg.lqr(np.diag(a), np.diag(b), np.diag(q), np.diag(r))
    root = np.sqrt(a * a + b * b * q / r)
    assert_allclose(np.diag(K), (a + root) / b, rtol=1e-13)
    assert_allclose(np.diag(S), r * (a + root) / (b * b), rtol=1e-13)
    off = ~np.eye(4, dtype=bool)
    assert np.max(np.abs(np.asarray(K)[off])) <= 1e-13 * np.max(np.abs(K))


def test_unweighted_unstable_mode_is_mirrored():
    """Q = 0 on an unstable mode: the stabilising solution still exists (minimum-energy control
    mirrors the pole): a = 1, b = 1, q = 0, r = 1 gives K = 2; discrete a = 2 gives K = 1.5 and
    the closed loop 1 / a = 0.5."""
    K, S, E = lqg.lqr([[1.0]], [[1.0]], [[0.0]], 1.0)
    assert_allclose(K, [[2.0]], rtol=1e-14)
    assert_allclose(np.asarray(E).real, [-1.0], rtol=1e-14)
    Kd, Sd, Ed = lqg.dlqr([[2.0]], [[1.0]], [[0.0]], 1.0)
    assert_allclose(Kd, [[1.5]], rtol=1e-14)
    assert_allclose(Sd, [[3.0]], rtol=1e-14)
    assert_allclose(np.abs(Ed), [0.5], rtol=1e-14)


@pytest.mark.parametrize("a, g, c, w, v", [(1.0, 1.0, 1.0, 1.0, 1.0), (-2.0, 0.5, 3.0, 2.0, 0.1)])
def test_scalar_lqe_closed_form(a, g, c, w, v):
    root = math.sqrt(a * a + c * c * g * g * w / v)
    P_exact = v * (a + root) / (c * c)
    L, P, E = lqg.lqe([[a]], [[g]], [[c]], [[w]], [[v]])
    assert_allclose(P, [[P_exact]], rtol=1e-14)
    assert_allclose(L, [[P_exact * c / v]], rtol=1e-14)
    assert_allclose(np.asarray(E).real, [-root], rtol=1e-14)


# --------------------------------------------------------------------------------------------------
# lqi against manual augmentation solved by SciPy
# --------------------------------------------------------------------------------------------------
def lqi_system(seed=900):
    rng = np.random.default_rng(seed)
    n, m, p = 4, 2, 2
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    Mq = rng.standard_normal((n + p, n + p))
    Q = Mq @ Mq.T / (n + p) + 0.1 * np.eye(n + p)
    R = np.diag([1.0, 2.0])
    N = 0.05 * rng.standard_normal((n + p, m))
    return A, B, C, Q, R, N


@pytest.mark.parametrize("with_N", [False, True])
def test_lqi_continuous_vs_augmented(with_N):
    A, B, C, Q, R, N = lqi_system()
    N = N if with_N else None
    n, m = B.shape
    p = C.shape[0]
    Aa = np.block([[A, np.zeros((n, p))], [-C, np.zeros((p, p))]])
    Ba = np.vstack([B, np.zeros((p, m))])
    X_ref = scipy.linalg.solve_continuous_are(Aa, Ba, Q, R, s=N)
    K_ref = np.linalg.solve(R, Ba.T @ X_ref + (0 if N is None else N.T))
    K, S, E = lqg.lqi(A, B, C, Q, R, N)
    assert np.asarray(K).shape == (m, n + p)
    assert rel(K, K_ref) <= 1e-9
    assert rel(S, X_ref) <= 1e-9
    assert_same_spectrum(E, np.linalg.eigvals(Aa - Ba @ K_ref), rtol=1e-8)


@pytest.mark.parametrize("with_N", [False, True])
def test_lqi_discrete_vs_augmented(with_N):
    A, B, C, Q, R, N = lqi_system(seed=901)
    N = N if with_N else None
    dt = 0.01
    n, m = B.shape
    p = C.shape[0]
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, C, np.zeros((p, m))), dt, method="zoh")
    Aa = np.block([[Ad, np.zeros((n, p))], [-dt * C, np.eye(p)]])
    Ba = np.vstack([Bd, np.zeros((p, m))])
    X_ref = scipy.linalg.solve_discrete_are(Aa, Ba, Q, R, s=N)
    K_ref = np.linalg.solve(R + Ba.T @ X_ref @ Ba, Ba.T @ X_ref @ Aa + (0 if N is None else N.T))
    K, S, E = lqg.lqi(Ad, Bd, C, Q, R, N, dt=dt)
    assert rel(K, K_ref) <= 1e-9
    assert rel(S, X_ref) <= 1e-9
    assert_same_spectrum(E, np.linalg.eigvals(Aa - Ba @ K_ref), rtol=1e-8)
    assert np.max(np.abs(E)) < 1


def test_lqi_tracks_a_step_without_steady_state_error():
    """Closed loop u = -K [x; z] on the paper-like servo x'' = (-x - 0.02 x' + u) / 1e-4 (sampled at
    1 kHz) with a constant load disturbance: y converges to the reference r = 0.3."""
    m_, b_, c_ = 1.0e-4, 0.02, 1.0
    A = np.array([[0.0, 1.0], [-c_ / m_, -b_ / m_]])
    B = np.array([[0.0], [1.0 / m_]])
    C = np.array([[1.0, 0.0]])
    dt = 1e-3
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, C, np.zeros((1, 1))), dt, method="zoh")
    K, _, _ = lqg.lqi(Ad, Bd, C, np.diag([1.0, 1e-4, 100.0]), [[1e-3]], dt=dt)
    K = np.asarray(K)
    x, z, r, d = np.zeros(2), 0.0, 0.3, 0.05
    for _ in range(5000):
        u = -(K[:, :2] @ x + K[:, 2] * z)
        z = z + dt * (r - C[0] @ x)
        x = Ad @ x + Bd[:, 0] * (u[0] + d)
    assert abs(C[0] @ x - r) <= 1e-6


# --------------------------------------------------------------------------------------------------
# c2d and c2d_noise
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dt", [1e-3, 0.1, 1.0])
@pytest.mark.parametrize("n", [1, 2, 5, 10])
def test_c2d_vs_scipy_signal(n, dt):
    rng = np.random.default_rng(1000 + n)
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, max(1, n // 2)))
    C = np.eye(n)
    Ad_ref, Bd_ref, *_ = scipy.signal.cont2discrete(
        (A, B, C, np.zeros((n, B.shape[1]))), dt, method="zoh"
    )
    Ad, Bd = lqg.c2d(A, B, dt)
    assert_allclose(Ad, Ad_ref, rtol=1e-12, atol=1e-14)
    assert_allclose(Bd, Bd_ref, rtol=1e-12, atol=1e-14)


def test_c2d_double_integrator_closed_form():
    dt = 0.05
    Ad, Bd = lqg.c2d([[0, 1], [0, 0]], [[0], [1]], dt)
    assert_allclose(Ad, [[1.0, dt], [0.0, 1.0]], rtol=1e-15, atol=1e-17)
    assert_allclose(Bd, [[dt * dt / 2], [dt]], rtol=1e-14)


def test_c2d_paper_model_vs_expm():
    """The stiff paper model (entries near -9e3) at 1 kHz, against SciPy's expm of the block."""
    m, b = 1.1285e-4, 0.020057
    A = np.array([[0.0, 1.0], [-1.0 / m, -b / m]])
    B = np.array([[0.0], [1.0 / m]])
    F = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 3))]]) * 1e-3)
    Ad, Bd = lqg.c2d(A, B, 1e-3)
    assert_allclose(Ad, F[:2, :2], rtol=1e-11, atol=1e-13)
    assert_allclose(Bd, F[:2, 2:], rtol=1e-11, atol=1e-13)


def quadrature_noise(A, W, dt, nodes=60):
    """Gauss-Legendre quadrature of int_0^dt e^{As} W e^{A's} ds (SciPy expm at every node)."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    s = 0.5 * dt * (x + 1.0)
    total = np.zeros_like(W, dtype=float)
    for si, wi in zip(s, w, strict=True):
        Phi = scipy.linalg.expm(A * si)
        total += wi * Phi @ W @ Phi.T
    return 0.5 * dt * total


@pytest.mark.parametrize("dt", [1e-3, 0.1, 1.0])
@pytest.mark.parametrize("n", [1, 2, 5])
def test_c2d_noise_vs_quadrature(n, dt):
    rng = np.random.default_rng(1100 + n)
    A = rng.standard_normal((n, n))
    Mw = rng.standard_normal((n, n))
    W = Mw @ Mw.T
    Wd = lqg.c2d_noise(A, W, dt)
    Wd_ref = quadrature_noise(A, W, dt)
    assert_allclose(Wd, Wd_ref, rtol=1e-11, atol=1e-14 * np.linalg.norm(Wd_ref))
    assert_allclose(Wd, np.asarray(Wd).T, rtol=0, atol=1e-15 * np.linalg.norm(Wd_ref))


def test_c2d_noise_closed_forms():
    # scalar: w (e^{2 a dt} - 1) / (2 a); a = 0: w dt
    a, w, dt = -3.0, 2.0, 0.2
    assert_allclose(
        lqg.c2d_noise([[a]], [[w]], dt), [[w * math.expm1(2 * a * dt) / (2 * a)]], 1e-14
    )
    assert_allclose(lqg.c2d_noise([[0.0]], [[w]], dt), [[w * dt]], rtol=1e-14)
    # double integrator, acceleration noise q: q [[dt^3/3, dt^2/2], [dt^2/2, dt]]
    q = 0.7
    Wd = lqg.c2d_noise([[0, 1], [0, 0]], [[0, 0], [0, q]], dt)
    assert_allclose(Wd, q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]), rtol=1e-13)


def test_c2d_noise_paper_model_vs_quadrature():
    m, b = 1.1285e-4, 0.020057
    A = np.array([[0.0, 1.0], [-1.0 / m, -b / m]])
    W = 0.1 * np.eye(2)
    Wd = lqg.c2d_noise(A, W, 1e-3)
    assert_allclose(Wd, quadrature_noise(A, W, 1e-3, nodes=120), rtol=1e-10)


# --------------------------------------------------------------------------------------------------
# KalmanFilter
# --------------------------------------------------------------------------------------------------
def test_kalman_scalar_by_hand():
    a, b, c, w, v = 0.9, 0.5, 2.0, 0.1, 0.3
    kf = lqg.KalmanFilter([[a]], [[b]], [[c]], [[w]], [[v]], x0=[1.0], P0=[[2.0]])
    kf.predict([1.0])
    x, P = a * 1.0 + b * 1.0, a * a * 2.0 + w
    assert_allclose(np.ravel(kf.x), [x], rtol=1e-15)
    assert_allclose(kf.P, [[P]], rtol=1e-15)
    kf.update([3.0])
    k = P * c / (c * c * P + v)
    x = x + k * (3.0 - c * x)
    P = (1 - k * c) ** 2 * P + k * k * v  # Joseph form; equals (1 - k c) P in exact arithmetic
    assert_allclose(np.ravel(kf.x), [x], rtol=1e-14)
    assert_allclose(kf.P, [[P]], rtol=1e-14)
    assert_allclose(P, (1 - k * c) * (a * a * 2.0 + w), rtol=1e-14)


def reference_filter(A, B, C, W, V, x, P, us, ys):
    """Textbook predict / Joseph update, written out independently of the code under test."""
    out = []
    for u, y in zip(us, ys, strict=True):
        x = A @ x + B @ u
        P = A @ P @ A.T + W
        S = C @ P @ C.T + V
        K = np.linalg.solve(S, C @ P).T
        x = x + K @ (y - C @ x)
        IKC = np.eye(len(x)) - K @ C
        P = IKC @ P @ IKC.T + K @ V @ K.T
        out.append((x.copy(), P.copy()))
    return out


def test_kalman_matches_reference_filter_on_random_data():
    rng = np.random.default_rng(1200)
    n, m, p = 4, 2, 2
    A = rng.standard_normal((n, n)) / 2
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    Mw = rng.standard_normal((n, n))
    W = Mw @ Mw.T / n
    V = np.diag([0.2, 0.5])
    x0 = rng.standard_normal(n)
    P0 = np.eye(n) * 3.0
    us = rng.standard_normal((20, m))
    ys = rng.standard_normal((20, p))
    kf = lqg.KalmanFilter(A, B, C, W, V, x0=x0, P0=P0)
    ref = reference_filter(A, B, C, W, V, x0, P0, us, ys)
    for (x_ref, P_ref), u, y in zip(ref, us, ys, strict=True):
        kf.predict(u)
        kf.update(y)
        assert_allclose(np.ravel(kf.x), x_ref, rtol=1e-11, atol=1e-12)
        assert_allclose(kf.P, P_ref, rtol=1e-11, atol=1e-12)


def test_kalman_covariance_converges_to_dlqe():
    rng = np.random.default_rng(1300)
    n, m, p = 5, 2, 2
    A = rng.standard_normal((n, n)) / math.sqrt(n)
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    Mw = rng.standard_normal((n, n))
    W = Mw @ Mw.T / n + 0.01 * np.eye(n)
    V = np.diag([0.3, 0.1])
    M_ref, _, P_ref = dlqe_reference(A, np.eye(n), C, W, V)
    kf = lqg.KalmanFilter(A, B, C, W, V, x0=np.zeros(n), P0=10.0 * np.eye(n))
    for _ in range(400):
        kf.predict(np.zeros(m))
        P_prior = np.array(kf.P, copy=True)
        kf.update(np.zeros(p))
    assert rel(P_prior, P_ref) <= 1e-9
    assert rel(kf.P, (np.eye(n) - M_ref @ C) @ P_ref) <= 1e-9
    M, P, _ = lqg.dlqe(A, np.eye(n), C, W, V)
    assert rel(P_prior, P) <= 1e-9


def test_kalman_joseph_update_keeps_covariance_symmetric_psd():
    """A nearly noise-free measurement (V = 1e-12) of a state with a large, strongly correlated
    prior: the simple update (I - KC) P gives an asymmetry of 1.4e-12 relative and an eigenvalue
    of -2.6e-8 relative in float64; the Joseph form stays symmetric to rounding, eigenvalues > 0."""
    C = np.array([[1.0, 0.5]])
    P0 = np.array([[1e6, 999.0], [999.0, 1.0]])
    kf = lqg.KalmanFilter(np.eye(2), np.zeros((2, 1)), C, np.zeros((2, 2)), [[1e-12]], P0=P0)
    for _ in range(3):
        kf.update([0.0])
        P = np.asarray(kf.P)
        assert np.max(np.abs(P - P.T)) <= 1e-13 * np.linalg.norm(P)
        assert np.min(np.linalg.eigvalsh((P + P.T) / 2)) > 0


# --------------------------------------------------------------------------------------------------
# Input coercion
# --------------------------------------------------------------------------------------------------
A2 = np.array([[0.0, 1.0], [-2.0, -3.0]])
B2 = np.array([[0.0], [1.0]])
C2 = np.array([[1.0, 0.0]])
Q2 = np.array([[2.0, 0.5], [0.5, 1.0]])  # float32-exact values throughout
R2 = np.array([[0.5]])


def _strided(M):
    big = np.zeros((2 * M.shape[0], 3 * M.shape[1]))
    big[::2, ::3] = M
    view = big[::2, ::3]
    assert M.size == 1 or not view.flags.c_contiguous
    return view


COERCIONS = {
    "list": lambda M: M.tolist(),
    "float32": lambda M: M.astype(np.float32),
    "fortran": np.asfortranarray,
    "strided": _strided,
    "transposed-view": lambda M: np.ascontiguousarray(M.T).T,
}

CALLS = {
    "solve_care": lambda A, B, C, Q, R: lqg.solve_care(A, B, Q, R),
    "solve_dare": lambda A, B, C, Q, R: lqg.solve_dare(A, B, Q, R),
    "lqr": lambda A, B, C, Q, R: lqg.lqr(A, B, Q, R),
    "dlqr": lambda A, B, C, Q, R: lqg.dlqr(A, B, Q, R),
    "lqe": lambda A, B, C, Q, R: lqg.lqe(A, B, C, R, R),
    "dlqe": lambda A, B, C, Q, R: lqg.dlqe(A, B, C, R, R),
    "c2d": lambda A, B, C, Q, R: lqg.c2d(A, B, 0.1),
    "c2d_noise": lambda A, B, C, Q, R: lqg.c2d_noise(A, Q, 0.1),
}


def _outputs(result):
    if isinstance(result, tuple):
        return [np.asarray(r) for r in result]
    return [np.asarray(result)]


def _assert_same(result, expected):
    for r, e in zip(_outputs(result), _outputs(expected), strict=True):
        assert r.shape == e.shape
        assert r.dtype == e.dtype
        assert_allclose(r, e, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("call", list(CALLS))
@pytest.mark.parametrize("coercion", list(COERCIONS))
def test_coercion_gives_float64_result(call, coercion):
    f = CALLS[call]
    expected = f(A2, B2, C2, Q2, R2)
    for r in _outputs(expected):
        assert r.dtype in (np.float64, np.complex128)
    conv = COERCIONS[coercion]
    _assert_same(f(conv(A2), conv(B2), conv(C2), conv(Q2), conv(R2)), expected)


@pytest.mark.parametrize("call", ["solve_care", "solve_dare", "lqr", "dlqr"])
def test_integer_arrays(call):
    f = CALLS[call]
    Ai = np.array([[0, 1], [-2, -3]])
    Bi = np.array([[0], [1]])
    Qi = np.array([[2, 1], [1, 1]])
    expected = f(Ai.astype(float), Bi.astype(float), None, Qi.astype(float), np.eye(1))
    _assert_same(f(Ai, Bi, None, Qi, np.array([[1]])), expected)
    _assert_same(f(Ai.astype(np.int32), Bi.astype(np.int8), None, Qi, 1), expected)


@pytest.mark.parametrize("call", ["solve_care", "solve_dare", "lqr", "dlqr"])
@pytest.mark.parametrize("scalar", [0.5, np.float64(0.5), np.array(0.5), np.float32(0.5)])
def test_scalar_R_for_one_input(call, scalar):
    f = CALLS[call]
    _assert_same(f(A2, B2, C2, Q2, scalar), f(A2, B2, C2, Q2, R2))


def test_scalar_V_for_one_output():
    _assert_same(lqg.lqe(A2, B2, C2, 0.5, 0.5), lqg.lqe(A2, B2, C2, R2, R2))


def test_kalman_coercion():
    kf1 = lqg.KalmanFilter(A2, B2, C2, Q2, R2, x0=np.array([1.0, 2.0]), P0=Q2)
    kf2 = lqg.KalmanFilter(
        A2.tolist(),
        B2.astype(np.float32),
        np.asfortranarray(C2),
        _strided(Q2),
        0.5,
        x0=[1, 2],
        P0=Q2,
    )
    for kf in (kf1, kf2):
        kf.predict([0.25])
        kf.update([0.5])
    assert_allclose(kf2.x, kf1.x, rtol=1e-15)
    assert_allclose(kf2.P, kf1.P, rtol=1e-15)
    assert np.asarray(kf1.x).dtype == np.float64


def test_inputs_are_not_modified():
    args = [np.array(M, copy=True) for M in (A2, B2, Q2, R2)]
    lqg.lqr(*args)
    lqg.solve_care(*args)
    lqg.dlqr(*args)
    for a, M in zip(args, (A2, B2, Q2, R2), strict=True):
        assert np.array_equal(a, M)
