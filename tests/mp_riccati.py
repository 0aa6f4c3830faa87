"""Extended-precision reference solutions of the algebraic Riccati equations (test oracle).

Not a test module (no ``test_`` prefix): ``tests/test_paper_gains.py`` and benchmarks import it.

The float64 data of a problem are taken as exact (every float64 is an exact mpmath number) and the
stabilising solution of *that* problem is computed in ``dps`` (default 60) significant digits by
Newton's method, started from SciPy's float64 solution:

* CARE ``A'X + XA - (XB + S) R^-1 (B'X + S') + Q = 0``: Newton-Kleinman (Kleinman 1968). Each step
  solves the Lyapunov equation ``Ak' X + X Ak + Qk = 0`` with ``K = R^-1 (B'X + S')``,
  ``Ak = A - B K`` and ``Qk = Q - S K - K'S' + K'R K``.
* DARE ``A'XA - X - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q = 0``: Newton-Hewer (Hewer 1971). Each
  step solves the Stein equation ``X = Ak' X Ak + Qk`` with ``K = (R + B'XB)^-1 (B'XA + S')``.

The linear matrix equations are solved through their Kronecker form in mpmath, so this is meant for
the small problems of the test-suite (n up to about 10). Newton's method converges quadratically
from a stabilising start; the iteration stops when the update is below ``10**-(dps - 15)``
relative, then the residual of the Riccati equation is checked in extended precision (relative
residual below ``10**-(dps - 20)``) and the closed loop is checked to be stable. Any failure raises
``AssertionError``: the oracle never silently returns a wrong answer.
"""

from __future__ import annotations

from dataclasses import dataclass

import mpmath
import numpy as np
import scipy.linalg

DPS = 60


@dataclass
class MpSolution:
    """A reference solution: ``X`` solves the Riccati equation, ``K`` is the corresponding gain.

    ``X_mp``/``K_mp`` are mpmath matrices in ``dps`` digits; ``X``/``K`` are rounded to float64.
    """

    X: np.ndarray
    K: np.ndarray
    X_mp: mpmath.matrix
    K_mp: mpmath.matrix
    iterations: int
    relative_residual: float
    dps: int


def to_mp(M) -> mpmath.matrix:
    """Exact conversion of a real float64 array (1-D arrays become columns) to an mpmath matrix."""
    a = np.asarray(M, dtype=np.float64)
    if a.ndim == 0:
        a = a.reshape(1, 1)
    elif a.ndim == 1:
        a = a.reshape(-1, 1)
    out = mpmath.matrix(a.shape[0], a.shape[1])
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            out[i, j] = mpmath.mpf(float(a[i, j]))
    return out


def to_np(M: mpmath.matrix) -> np.ndarray:
    """Round an mpmath matrix to float64."""
    return np.array(
        [[float(M[i, j]) for j in range(M.cols)] for i in range(M.rows)],
        dtype=np.float64,
    )


def fro(M: mpmath.matrix) -> mpmath.mpf:
    return mpmath.norm(M, 2)  # mpmath's 2-norm of a matrix is the Frobenius (entrywise) norm


def rel_err(approx, ref_mp: mpmath.matrix, dps: int = DPS) -> float:
    """||approx - ref||_F / ||ref||_F in extended precision (``approx`` is a float64 array)."""
    with mpmath.workdps(dps):
        a = to_mp(approx)
        if (a.rows, a.cols) != (ref_mp.rows, ref_mp.cols):
            raise AssertionError(
                f"shape {(a.rows, a.cols)} != reference shape {(ref_mp.rows, ref_mp.cols)}"
            )
        return float(fro(a - ref_mp) / fro(ref_mp))


def _sym(X: mpmath.matrix) -> mpmath.matrix:
    return (X + X.T) / 2


def _unvec(v: mpmath.matrix, n: int) -> mpmath.matrix:
    X = mpmath.matrix(n, n)
    for j in range(n):
        for i in range(n):
            X[i, j] = v[j * n + i]
    return X


def _vec(M: mpmath.matrix) -> mpmath.matrix:
    n, m = M.rows, M.cols
    v = mpmath.matrix(n * m, 1)
    for j in range(m):
        for i in range(n):
            v[j * n + i] = M[i, j]
    return v


def _kron(A: mpmath.matrix, B: mpmath.matrix) -> mpmath.matrix:
    out = mpmath.matrix(A.rows * B.rows, A.cols * B.cols)
    for i in range(A.rows):
        for j in range(A.cols):
            a = A[i, j]
            if a == 0:
                continue
            for k in range(B.rows):
                for m in range(B.cols):
                    out[i * B.rows + k, j * B.cols + m] = a * B[k, m]
    return out


def solve_mp(A: mpmath.matrix, B: mpmath.matrix) -> mpmath.matrix:
    """``A^-1 B`` for a matrix right-hand side (mpmath's ``lu_solve`` takes one column)."""
    out = mpmath.matrix(A.cols, B.cols)
    for j in range(B.cols):
        col = mpmath.lu_solve(A, B.column(j))
        for i in range(A.cols):
            out[i, j] = col[i]
    return out


def lyap_mp(Ac: mpmath.matrix, Qc: mpmath.matrix) -> mpmath.matrix:
    """Solve ``Ac' X + X Ac + Qc = 0`` (vec form: (I kron Ac' + Ac' kron I) vec X = -vec Qc)."""
    n = Ac.rows
    eye = mpmath.eye(n)
    M = _kron(eye, Ac.T) + _kron(Ac.T, eye)
    return _sym(_unvec(mpmath.lu_solve(M, -_vec(Qc)), n))


def stein_mp(Ac: mpmath.matrix, Qc: mpmath.matrix) -> mpmath.matrix:
    """Solve ``X = Ac' X Ac + Qc`` (vec form: (I - Ac' kron Ac') vec X = vec Qc)."""
    n = Ac.rows
    M = mpmath.eye(n * n) - _kron(Ac.T, Ac.T)
    return _sym(_unvec(mpmath.lu_solve(M, _vec(Qc)), n))


def _prepare(A, B, Q, R, S):
    A = np.atleast_2d(np.asarray(A, dtype=np.float64))
    B = np.asarray(B, dtype=np.float64)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    Q = np.atleast_2d(np.asarray(Q, dtype=np.float64))
    R = np.atleast_2d(np.asarray(R, dtype=np.float64))
    S = np.zeros_like(B) if S is None else np.asarray(S, dtype=np.float64).reshape(B.shape)
    return A, B, Q, R, S


def _care_residual(A, B, Q, R, S, X):
    XB_S = X * B + S
    terms = [A.T * X, X * A, XB_S * solve_mp(R, XB_S.T), Q]
    res = terms[0] + terms[1] - terms[2] + terms[3]
    return fro(res) / sum(fro(t) for t in terms)


def _dare_residual(A, B, Q, R, S, X):
    G = A.T * X * B + S
    terms = [A.T * X * A, X, G * solve_mp(R + B.T * X * B, G.T), Q]
    res = terms[0] - terms[1] - terms[2] + terms[3]
    return fro(res) / sum(fro(t) for t in terms)


def _check_stable(Ac: mpmath.matrix, discrete: bool) -> None:
    ev = np.linalg.eigvals(to_np(Ac))
    if discrete:
        if not np.max(np.abs(ev)) < 1.0:
            raise AssertionError(
                f"reference DARE solution is not stabilising: |eig| max {np.max(np.abs(ev))}"
            )
    elif not np.max(ev.real) < 0.0:
        raise AssertionError(
            f"reference CARE solution is not stabilising: max Re(eig) {np.max(ev.real)}"
        )


def _newton_care(Am, Bm, Qm, Rm, Sm, X0, dps, maxiter):
    X = _sym(to_mp(X0))
    tol = mpmath.mpf(10) ** (-(dps - 15))
    step = None
    for it in range(1, maxiter + 1):  # noqa: B007 (it is returned)
        K = solve_mp(Rm, Bm.T * X + Sm.T)
        Ac = Am - Bm * K
        Qc = Qm - Sm * K - K.T * Sm.T + K.T * Rm * K
        Xn = lyap_mp(Ac, Qc)
        step = fro(Xn - X) / fro(Xn)
        X = Xn
        if step < tol:
            break
    else:
        raise AssertionError(
            f"Newton-Kleinman did not converge in {maxiter} steps (last step {step})"
        )
    K = solve_mp(Rm, Bm.T * X + Sm.T)
    _check_stable(Am - Bm * K, discrete=False)
    relres = _care_residual(Am, Bm, Qm, Rm, Sm, X)
    if not relres < mpmath.mpf(10) ** (-(dps - 20)):
        raise AssertionError(f"reference CARE residual too large: {relres}")
    return X, K, it, float(relres)


def _newton_dare(Am, Bm, Qm, Rm, Sm, X0, dps, maxiter):
    X = _sym(to_mp(X0))
    tol = mpmath.mpf(10) ** (-(dps - 15))
    step = None
    for it in range(1, maxiter + 1):  # noqa: B007 (it is returned)
        K = solve_mp(Rm + Bm.T * X * Bm, Bm.T * X * Am + Sm.T)
        Ac = Am - Bm * K
        Qc = Qm - Sm * K - K.T * Sm.T + K.T * Rm * K
        Xn = stein_mp(Ac, Qc)
        step = fro(Xn - X) / fro(Xn)
        X = Xn
        if step < tol:
            break
    else:
        raise AssertionError(f"Newton-Hewer did not converge in {maxiter} steps (last step {step})")
    K = solve_mp(Rm + Bm.T * X * Bm, Bm.T * X * Am + Sm.T)
    _check_stable(Am - Bm * K, discrete=True)
    relres = _dare_residual(Am, Bm, Qm, Rm, Sm, X)
    if not relres < mpmath.mpf(10) ** (-(dps - 20)):
        raise AssertionError(f"reference DARE residual too large: {relres}")
    return X, K, it, float(relres)


def _solve(discrete, A, B, Q, R, S, X0, dps, maxiter) -> MpSolution:
    A, B, Q, R, S = _prepare(A, B, Q, R, S)
    if X0 is None:
        solver = scipy.linalg.solve_discrete_are if discrete else scipy.linalg.solve_continuous_are
        X0 = solver(A, B, Q, R, s=S)
    newton = _newton_dare if discrete else _newton_care
    with mpmath.workdps(dps):
        Am, Bm, Qm, Rm, Sm = (to_mp(M) for M in (A, B, Q, R, S))
        X, K, it, relres = newton(Am, Bm, Qm, Rm, Sm, X0, dps, maxiter)
        return MpSolution(to_np(X), to_np(K), X, K, it, relres, dps)


def care_mp(A, B, Q, R, S=None, X0=None, dps: int = DPS, maxiter: int = 40) -> MpSolution:
    """Stabilising CARE solution in ``dps`` digits, ``K = R^-1 (B'X + S')``; from ``X0``/SciPy."""
    return _solve(False, A, B, Q, R, S, X0, dps, maxiter)


def dare_mp(A, B, Q, R, S=None, X0=None, dps: int = DPS, maxiter: int = 40) -> MpSolution:
    """Stabilising DARE solution in ``dps`` digits; ``K = (R + B'XB)^-1 (B'XA + S')``."""
    return _solve(True, A, B, Q, R, S, X0, dps, maxiter)


def lqr_mp(A, B, Q, R, N=None, dps: int = DPS) -> MpSolution:
    """Continuous LQR reference (python-control's ``lqr`` conventions): ``K = R^-1 (B'X + N')``."""
    return care_mp(A, B, Q, R, S=N, dps=dps)


def dlqr_mp(A, B, Q, R, N=None, dps: int = DPS) -> MpSolution:
    """Discrete LQR reference: ``K = (R + B'XB)^-1 (B'XA + N')``."""
    return dare_mp(A, B, Q, R, S=N, dps=dps)


def _dual_data(A, G, C, W, V, N):
    A, G, C, W, V = (np.atleast_2d(np.asarray(M, dtype=np.float64)) for M in (A, G, C, W, V))
    Gm = to_mp(G)
    Qm = Gm * to_mp(W) * Gm.T  # G W G' in extended precision
    Sm = mpmath.zeros(A.shape[0], C.shape[0]) if N is None else Gm * to_mp(N)
    return A, C, V, Qm, Sm


def lqe_mp(A, G, C, W, V, N=None, dps: int = DPS) -> MpSolution:
    """Continuous Kalman filter reference, by duality; ``E[w v'] = N`` for the noise input ``G w``.

    ``P`` (returned as ``X``) solves ``A P + P A' - (P C' + G N) V^-1 (C P + N'G') + G W G' = 0``;
    the returned ``K`` is the estimator gain ``L = (P C' + G N) V^-1`` (n x p).
    """
    with mpmath.workdps(dps):
        A, C, V, Qm, Sm = _dual_data(A, G, C, W, V, N)
        P0 = scipy.linalg.solve_continuous_are(A.T, C.T, to_np(Qm), V, s=to_np(Sm))
        Am, Bm, Rm = to_mp(A.T), to_mp(C.T), to_mp(V)
        P, Kd, it, relres = _newton_care(Am, Bm, Qm, Rm, Sm, P0, dps, 40)
        L = Kd.T
        return MpSolution(to_np(P), to_np(L), P, L, it, relres, dps)


def dlqe_mp(A, G, C, W, V, N=None, dps: int = DPS) -> tuple[MpSolution, mpmath.matrix]:
    """Discrete Kalman filter reference. Returns ``(sol, M_mp)``.

    ``sol.X`` is the steady-state prior covariance ``P`` (dual DARE, ``Q = G W G'``, ``S = G N``),
    ``sol.K`` the predictor gain ``L = (A P C' + G N)(C P C' + V)^-1``; ``M_mp`` the filter gain
    ``M = P C' (C P C' + V)^-1`` in extended precision (``to_np`` rounds it).
    """
    with mpmath.workdps(dps):
        A, C, V, Qm, Sm = _dual_data(A, G, C, W, V, N)
        P0 = scipy.linalg.solve_discrete_are(A.T, C.T, to_np(Qm), V, s=to_np(Sm))
        Am, Bm, Rm = to_mp(A.T), to_mp(C.T), to_mp(V)
        P, Kd, it, relres = _newton_dare(Am, Bm, Qm, Rm, Sm, P0, dps, 40)
        L = Kd.T
        Cm = Bm.T
        M = (solve_mp(Cm * P * Cm.T + Rm, Cm * P)).T  # P C' (C P C' + V)^-1, as (S^-1 C P)'
        return MpSolution(to_np(P), to_np(L), P, L, it, relres, dps), M
