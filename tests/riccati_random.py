"""Random Riccati equations with SciPy as the oracle, for the property test (a quick subset in
``test_lqg_random.py``) and the full run (``benchmarks/riccati_random.py``).

Each case draws n in 1..12, m in 1..4, continuous or discrete, with or without S and E, a
positive semidefinite or an indefinite Q, a positive definite or an indefinite R, and in some
cases a nearly unstabilisable pair (an unstable mode reached only through a tiny entry of B).
A case counts when SciPy returns a solution that is stabilising with a small relative residual;
on those, ``excavator.lqg`` must return a stabilising solution whose residual is no larger than
SciPy's (or below 1e-13). Cases SciPy does not solve and we do are recorded.

The residuals compared are exact: the relative residual of the float64 solution, the float64
data taken as exact, evaluated in integer arithmetic (``exact_relative_residual``). Not the
float64 evaluation, because that evaluation has rounding errors of its own, of about eps times
the conditioning of R (or R + B'XB) times the equation's terms: with an ill-conditioned R they
exceed the residual of the correctly rounded solution, so that comparing two candidates' float64
residuals compares that noise (on some equations even the exactly rounded solution evaluates
above SciPy's). ``residual`` (float64) is kept for what it reports beside.
"""

from __future__ import annotations

import math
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


# ---- Exact residuals -------------------------------------------------------------------------
# A float64 matrix is N 2^e exactly, N an integer matrix (Python ints) and e one exponent; sums and
# products of such pairs are exact, and the Riccati term with (R + B'XB)^-1 is exact too once the
# whole residual is multiplied by the determinant of that matrix (its inverse is the adjugate
# over the determinant). Some ten times faster than 40-digit mpmath, and exact.


def _exact(M):
    M = np.atleast_2d(np.asarray(M, dtype=float))
    pairs = [v.as_integer_ratio() for v in M.flat]  # denominators are powers of two
    shift = max(d.bit_length() - 1 for _, d in pairs)
    N = np.array([p << (shift - (d.bit_length() - 1)) for p, d in pairs], dtype=object)
    return N.reshape(M.shape), -shift


def _mul(x, y):
    return x[0].dot(y[0]), x[1] + y[1]


def _add(x, y, sign=1):
    e = min(x[1], y[1])
    return x[0] * (1 << (x[1] - e)) + sign * y[0] * (1 << (y[1] - e)), e


def _transpose(x):
    return x[0].T, x[1]


def _det(M):
    if M.shape[0] == 1:
        return M[0, 0]
    return sum((-1) ** j * M[0, j] * _det(np.delete(M[1:], j, axis=1)) for j in range(M.shape[0]))


def _adjugate(M):
    m = M.shape[0]
    adj = np.empty((m, m), dtype=object)
    if m == 1:
        adj[0, 0] = 1
        return adj
    for i in range(m):
        for j in range(m):
            adj[j, i] = (-1) ** (i + j) * _det(np.delete(np.delete(M, i, axis=0), j, axis=1))
    return adj


def _norm(x):
    """The Frobenius norm of N 2^e as (mantissa, binary exponent), floats that cannot overflow."""
    squares = int(sum(v * v for v in x[0].flat))
    if squares == 0:
        return 0.0, 0
    k = max(squares.bit_length() - 200, 0)
    k += k % 2
    return math.sqrt(float(squares >> k)), k // 2 + x[1]


def exact_relative_residual(case: Case, X: np.ndarray) -> float:
    """``residual`` evaluated exactly (the float64 data and X taken as exact), rounded once."""
    n, m = case.B.shape
    E = np.eye(n) if case.E is None else case.E
    S = np.zeros((n, m)) if case.S is None else case.S
    a, b, q, r, x, s, e = map(_exact, (case.A, case.B, case.Q, case.R, X, S, E))
    if case.discrete:
        t1 = _mul(_mul(_transpose(a), x), a)
        t2 = _mul(_mul(_transpose(e), x), e)
        coupling = _add(_mul(_mul(_transpose(a), x), b), s)
        middle = _add(r, _mul(_mul(_transpose(b), x), b))
    else:
        t1 = _mul(_mul(_transpose(a), x), e)
        t2 = _transpose(t1)
        coupling = _add(_mul(_mul(_transpose(e), x), b), s)
        middle = r
    M, f = middle
    det = _det(M)
    if det == 0:
        return math.inf
    # (M 2^f)^-1 = adj(M) 2^-f / det(M): every term times det(M) is an integer matrix.
    t3_det = _mul(_mul(coupling, (_adjugate(M), -f)), _transpose(coupling))
    linear = _add(_add(t1, t2, -1 if case.discrete else 1), q)
    res_det = _add((linear[0] * det, linear[1]), t3_det, -1)
    size = abs(det)
    numerator = _norm(res_det)
    terms = [_norm((t[0] * size, t[1])) for t in (t1, t2, q)] + [_norm(t3_det)]
    top = max((e for v, e in terms if v), default=0)
    scale = sum(math.ldexp(v, e - top) for v, e in terms)
    value = math.ldexp(numerator[0], numerator[1] - top)
    return value / scale if scale > 0 else value


def exact_residual(case: Case, X: np.ndarray, dps: int = 40) -> float:
    """``residual`` in ``dps``-digit arithmetic (mpmath), the float64 data and X taken as exact:
    the independent check of ``exact_relative_residual``."""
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
        ok = exact_relative_residual(case, X) <= ORACLE_RESIDUAL and stabilising(case, X)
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
    scipy: float | None  # SciPy's exact residual when it solves
    ours: float | None  # our exact residual when we solve
    message: str = ""
    wrong: bool = False  # we returned an X that is not a stabilising small-residual solution
    scipy_float64: float | None = None  # the same residuals evaluated in float64
    ours_float64: float | None = None

    @property
    def worse_in_float64(self) -> bool:
        """What the float64 evaluation would say (not the criterion; see the module docstring)."""
        if self.scipy_float64 is None or self.ours_float64 is None:
            return False
        return self.ours_float64 > max(self.scipy_float64, FLOOR)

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
        out.scipy = exact_relative_residual(case, Xs)
        out.scipy_float64 = residual(case, Xs)
    if isinstance(mine, Exception):
        out.message = str(mine)
        return out
    if not stabilising(case, mine):
        out.message = "returned a non-stabilising X"
        out.wrong = True
        return out
    out.ours = exact_relative_residual(case, mine)
    out.ours_float64 = residual(case, mine)
    out.wrong = out.ours > ORACLE_RESIDUAL
    return out
