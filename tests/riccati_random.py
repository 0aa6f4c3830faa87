"""Random Riccati equations with SciPy as the oracle, for the property test (a quick subset in
``test_lqg_random.py``) and the full run (``benchmarks/riccati_random.py``).

Each case draws n in 1..12, m in 1..4, continuous or discrete, with or without S and E, a
positive semidefinite or an indefinite Q, a positive definite or an indefinite R, and in some
cases a nearly unstabilisable pair (an unstable mode reached only through a tiny entry of B).
A case counts when SciPy returns a solution that is stabilising with a small relative residual;
on those, ``excavator.lqg`` must return a stabilising solution whose residual is no larger than
SciPy's (or below 1e-13). Cases SciPy does not solve and we do are recorded.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import excavator
import numpy as np
import scipy.linalg as sla
from excavator import lqg

# SciPy's answer counts as a solution below this relative residual.
ORACLE_RESIDUAL = 1e-8
# Ours must be no worse than SciPy's, or below this floor.
FLOOR = 1e-13


@dataclass
class Case:
    seed: int
    discrete: bool
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    S: np.ndarray | None
    E: np.ndarray | None
    kind: str


def draw(seed: int) -> Case:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 13))
    m = int(rng.integers(1, 5))
    discrete = bool(rng.integers(0, 2))
    A = rng.standard_normal((n, n))
    if discrete:
        A *= rng.uniform(0.2, 1.5) / np.sqrt(n)
    B = rng.standard_normal((n, m))
    tags = []
    if rng.random() < 0.15:
        # Nearly unstabilisable: the first state is decoupled, unstable, and barely reached.
        A[0, 1:] = 0.0
        A[1:, 0] = 0.0
        A[0, 0] = 1.2 if discrete else 0.3
        B[0, :] *= 10.0 ** rng.uniform(-7, -3)
        tags.append("near-unstabilisable")
    L = rng.standard_normal((n, n))
    if rng.random() < 0.3:
        Q = L @ np.diag(rng.uniform(-1, 1, n)) @ L.T
        tags.append("indefinite Q")
    else:
        k = int(rng.integers(1, n + 1))
        Q = L[:, :k] @ L[:, :k].T
    M = rng.standard_normal((m, m))
    if rng.random() < 0.25:
        signs = rng.choice([-1.0, 1.0], m)
        signs[0] = 1.0
        R = M @ np.diag(signs * rng.uniform(0.5, 2, m)) @ M.T + 0.0
        tags.append("indefinite R")
    else:
        R = M @ M.T + 0.1 * np.eye(m)
    R = 0.5 * (R + R.T)
    Q = 0.5 * (Q + Q.T)
    S = 0.3 * rng.standard_normal((n, m)) if rng.random() < 0.3 else None
    E = np.eye(n) + 0.3 * rng.standard_normal((n, n)) if rng.random() < 0.2 else None
    if S is not None:
        tags.append("S")
    if E is not None:
        tags.append("E")
    return Case(seed, discrete, A, B, Q, R, S, E, ", ".join(tags) or "plain")


def residual(case: Case, X: np.ndarray) -> float:
    """The relative residual as the core defines it."""
    A, B, Q, R = case.A, case.B, case.Q, case.R
    n, m = B.shape
    E = np.eye(n) if case.E is None else case.E
    S = np.zeros((n, m)) if case.S is None else case.S
    if case.discrete:
        t1, t2 = A.T @ X @ A, E.T @ X @ E
        coupling = A.T @ X @ B + S
        middle = R + B.T @ X @ B
        t3 = coupling @ np.linalg.solve(middle, coupling.T)
        res = t1 - t2 - t3 + Q
        scale = sum(np.linalg.norm(t) for t in (t1, t2, t3, Q))
    else:
        t1 = A.T @ X @ E
        coupling = E.T @ X @ B + S
        t3 = coupling @ np.linalg.solve(R, coupling.T)
        res = t1 + t1.T - t3 + Q
        scale = 2 * np.linalg.norm(t1) + np.linalg.norm(t3) + np.linalg.norm(Q)
    return float(np.linalg.norm(res) / scale) if scale > 0 else float(np.linalg.norm(res))


def exact_residual(case: Case, X: np.ndarray, dps: int = 40) -> float:
    """``residual`` in ``dps``-digit arithmetic, the float64 data and X taken as exact: where the
    float64 evaluation's own rounding (eps times the conditioning of R or R + B'XB, times the
    terms) exceeds the residual, it tells which of two solutions solves the equation better."""
    import mpmath

    def mp(M):
        return mpmath.matrix(np.atleast_2d(M).tolist())

    def fro(M):
        return mpmath.sqrt(sum(M[i, j] ** 2 for i in range(M.rows) for j in range(M.cols)))

    n, m = case.B.shape
    E = np.eye(n) if case.E is None else case.E
    S = np.zeros((n, m)) if case.S is None else case.S
    with mpmath.workdps(dps):
        A, B, Q, R, Xm, Sm, Em = map(mp, (case.A, case.B, case.Q, case.R, X, S, E))
        if case.discrete:
            t1, t2 = A.T * Xm * A, Em.T * Xm * Em
            coupling = A.T * Xm * B + Sm
            middle = R + B.T * Xm * B
        else:
            t1 = A.T * Xm * Em
            t2 = t1.T
            coupling = Em.T * Xm * B + Sm
            middle = R
        t3 = coupling * mpmath.inverse(middle) * coupling.T
        res = (t1 - t2 if case.discrete else t1 + t2) - t3 + Q
        scale = fro(t1) + fro(t2) + fro(t3) + fro(Q)
        return float(fro(res) / scale) if scale > 0 else float(fro(res))


def stabilising(case: Case, X: np.ndarray) -> bool:
    A, B, R = case.A, case.B, case.R
    n, m = B.shape
    E = np.eye(n) if case.E is None else case.E
    S = np.zeros((n, m)) if case.S is None else case.S
    if case.discrete:
        K = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A + S.T)
    else:
        K = np.linalg.solve(R, B.T @ X @ E + S.T)
    # E^-1 (A - B K) and the QR algorithm rather than QZ on the pencil: with the huge gains of a
    # barely reachable mode the closed loop is far from normal, and QZ's (equally backward
    # stable) answer can land on the wrong side of the boundary where QR's does not.
    lam = np.linalg.eigvals(np.linalg.solve(E, A - B @ K))
    return bool(np.all(np.abs(lam) < 1)) if case.discrete else bool(np.all(lam.real < 0))


def scipy_solution(case: Case) -> np.ndarray | None:
    solver = sla.solve_discrete_are if case.discrete else sla.solve_continuous_are
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            X = solver(case.A, case.B, case.Q, case.R, e=case.E, s=case.S)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.all(np.isfinite(X)):
        return None
    try:
        ok = residual(case, X) <= ORACLE_RESIDUAL and stabilising(case, X)
    except np.linalg.LinAlgError:
        return None
    return X if ok else None


def ours(case: Case):
    """(X, our residual) or the RiccatiError."""
    solver = lqg.solve_dare if case.discrete else lqg.solve_care
    try:
        X = solver(case.A, case.B, case.Q, case.R, S=case.S, E=case.E)
    except excavator.RiccatiError as e:
        return e
    return X


@dataclass
class Outcome:
    seed: int
    kind: str
    discrete: bool
    n: int
    m: int
    scipy: float | None  # SciPy's residual when it solves
    ours: float | None  # our residual when we solve
    message: str = ""
    wrong: bool = False  # we returned an X that is not a stabilising small-residual solution

    @property
    def failure(self) -> bool:
        """SciPy solves and we refuse, or return something worse or not stabilising."""
        if self.scipy is None:
            return False
        return self.ours is None or self.ours > max(self.scipy, FLOOR)


def run(seed: int) -> Outcome:
    case = draw(seed)
    Xs = scipy_solution(case)
    mine = ours(case)
    n, m = case.B.shape
    out = Outcome(seed, case.kind, case.discrete, n, m, None, None)
    if Xs is not None:
        out.scipy = residual(case, Xs)
    if isinstance(mine, Exception):
        out.message = str(mine)
        return out
    if not stabilising(case, mine):
        out.message = "returned a non-stabilising X"
        out.wrong = True
        return out
    out.ours = residual(case, mine)
    out.wrong = out.ours > ORACLE_RESIDUAL
    return out
