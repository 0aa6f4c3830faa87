"""Property-based fuzzing of every public function of ``excavator.lqg``.

The oracle: each call returns a verified answer (a stabilising solution with a small residual,
checked here independently with numpy / SciPy; an exponential matching SciPy's) or raises a
clear error (``RiccatiError``, ``ValueError``, ``OverflowError``, ``TypeError``, never with NaN
in the message), within a time bound.
"""

from __future__ import annotations

import os
import time

import excavator
import mpmath
import numpy as np
import pytest
import scipy.linalg as sla
from excavator import lqg
from lqg_examples import DARE_EXAMPLES, DLQE_EXAMPLES, LQE_EXAMPLES, LQR_EXAMPLE

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

EXAMPLES = 200
TIME_BOUND_S = 2.0
RESIDUAL = 2e-8  # just above the solvers' ceiling sqrt(eps)
CLEAR_ERRORS = (excavator.RiccatiError, ValueError, OverflowError)

_COMMON = dict(
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    database=None,
)
# CI: the same examples every run. A longer search (new examples each run, or a seed's with
# `--hypothesis-seed`): LQG_HYPOTHESIS_PROFILE=fuzz LQG_FUZZ_EXAMPLES=5000 python -m pytest ...
settings.register_profile("lqg-ci", max_examples=EXAMPLES, derandomize=True, **_COMMON)
settings.register_profile(
    "lqg-fuzz", max_examples=int(os.environ.get("LQG_FUZZ_EXAMPLES", "2500")), **_COMMON
)
SETTINGS = settings(settings.get_profile(f"lqg-{os.environ.get('LQG_HYPOTHESIS_PROFILE', 'ci')}"))

entries = st.one_of(
    st.floats(-10, 10, allow_nan=False, width=64),
    st.sampled_from([0.0, 1.0, -1.0, 1e-8, 1e6, -1e6]),
)


def matrices(rows, cols):
    return hnp.arrays(np.float64, (rows, cols), elements=entries)


def symmetric(n):
    return matrices(n, n).map(lambda m: (m + m.T) / 2)


def psd(n):
    return matrices(n, n).map(lambda m: m @ m.T / max(1.0, n))


def pd(n):
    return psd(n).map(lambda m: m + np.eye(n))


@st.composite
def problem(draw, indefinite=True):
    n = draw(st.integers(1, 4))
    m = draw(st.integers(1, 3))
    A = draw(matrices(n, n))
    B = draw(matrices(n, m))
    Q = draw(symmetric(n) if indefinite else psd(n))
    if indefinite and draw(st.booleans()):
        R = draw(symmetric(m)) + np.diag(draw(st.sampled_from([1.0, -1.0, 3.0])) * np.ones(m))
    else:
        R = draw(pd(m))
    S = draw(st.none() | matrices(n, m).map(lambda s: s / 10))
    E = draw(st.none() | matrices(n, n).map(lambda e: np.eye(n) + e / 20))
    return A, B, Q, R, S, E


def timed(call):
    started = time.perf_counter()
    try:
        out = call()
    except CLEAR_ERRORS as e:
        out = e
    elapsed = time.perf_counter() - started
    assert elapsed < TIME_BOUND_S, f"took {elapsed:.2f} s"
    if isinstance(out, Exception):
        assert "nan" not in str(out).lower(), str(out)
        assert str(out)
    return out


def _mp(M):
    if isinstance(M, mpmath.matrix):
        return M
    M = np.atleast_2d(M)
    return mpmath.matrix([[mpmath.mpf(float(v)) for v in row] for row in M])


def _norm(M):
    return mpmath.sqrt(sum(M[i, j] ** 2 for i in range(M.rows) for j in range(M.cols)))


def _relres(discrete, A, B, Q, R, X, S, E):
    """The relative residual in 30-digit arithmetic (an ill-conditioned R makes the float64
    evaluation itself inaccurate), and the gain in float64."""
    n, m = B.shape
    E = np.eye(n) if E is None else E
    S = np.zeros((n, m)) if S is None else S
    with mpmath.workdps(30):
        a, b, q, r, x, s, e = map(_mp, (A, B, Q, R, X, S, E))
        if discrete:
            t1, t2 = a.T * x * a, e.T * x * e
            c = a.T * x * b + s
            mid = r + b.T * x * b
        else:
            t1, t2 = a.T * x * e, e.T * x * a
            c = e.T * x * b + s
            mid = r
        k = mpmath.inverse(mid) * c.T
        t3 = c * k
        res = (t1 - t2 if discrete else t1 + t2) - t3 + q
        scale = _norm(t1) + _norm(t2) + _norm(t3) + _norm(q)
        # A solution X = 0 (Q = 0 and nothing to stabilise) comes back as round-off far below
        # any magnitude of the problem; its terms are then all of that size and their ratio says
        # nothing. Terms below sqrt(smallest normal) count as zero.
        floor = mpmath.mpf(np.sqrt(np.finfo(float).tiny))
        value = float(_norm(res) / max(scale, floor))
        gain = np.array([[float(k[i, j]) for j in range(k.cols)] for i in range(k.rows)])
    return value, gain


def exact_weight(G, W):
    """G W G' of the float64 data in 30 digits: numpy's float64 product can lose every digit to
    cancellation (a W of 1e11 that G maps to something small), and then poses another problem."""
    with mpmath.workdps(30):
        g = _mp(G)
        return g * _mp(W) * g.T


def relres_care(A, B, Q, R, X, S, E):
    return _relres(False, A, B, Q, R, X, S, E)


def relres_dare(A, B, Q, R, X, S, E):
    return _relres(True, A, B, Q, R, X, S, E)


def assert_stable(A, B, K, E, discrete):
    """The closed loop of the returned (float) gain, its eigenvalues in extended precision: a
    strongly non-normal A - B K has eigenvalues that float64 eigensolvers (numpy's included)
    cannot place to within their distance from the boundary. 30 digits, and more where an
    eigenvalue lies closer to the boundary than those resolve (an eigenvalue of 1e-80 beside one
    of 1 needs some 90); one that 480 digits do not separate from the boundary fails."""
    n = A.shape[0]
    E = np.eye(n) if E is None else E
    for dps in (30, 60, 120, 240, 480):
        with mpmath.workdps(dps):
            closed = mpmath.inverse(_mp(E)) * (_mp(A) - _mp(B) * _mp(K))
            if closed.rows == 1:
                lam = [closed[0, 0]]  # mpmath.eig does not take a 1 x 1 matrix
            else:
                lam = mpmath.eig(closed, left=False, right=False)
            margins = [1 - abs(x) if discrete else -mpmath.re(x) for x in lam]
            # Ten digits of the working precision left for the eigenvalues' conditioning.
            resolution = mpmath.mpf(10) ** (10 - dps) * max(1, mpmath.mnorm(closed, 1))
            if all(abs(d) > resolution for d in margins):
                assert all(d > 0 for d in margins), lam
                return
    raise AssertionError(f"an eigenvalue within {float(resolution):.1e} of the boundary: {lam}")


def check_riccati(args, discrete):
    A, B, Q, R, S, E = args
    solver = lqg.solve_dare if discrete else lqg.solve_care
    out = timed(lambda: solver(A, B, Q, R, S=S, E=E))
    if isinstance(out, Exception):
        return
    res, K = (relres_dare if discrete else relres_care)(A, B, Q, R, out, S, E)
    assert res <= RESIDUAL, res
    assert_stable(A, B, K, E, discrete)


@SETTINGS
@given(problem())
def test_solve_care(args):
    check_riccati(args, discrete=False)


@SETTINGS
@given(problem())
@example(DARE_EXAMPLES[0])
@example(DARE_EXAMPLES[1])
def test_solve_dare(args):
    check_riccati(args, discrete=True)


@st.composite
def regulator(draw):
    A, B, Q, R, S, _ = draw(problem(indefinite=False))
    return A, B, Q, R, S


@SETTINGS
@given(regulator())
@example(LQR_EXAMPLE)
def test_lqr(args):
    A, B, Q, R, N = args
    out = timed(lambda: lqg.lqr(A, B, Q, R, N))
    if isinstance(out, Exception):
        return
    K, X, _ = out
    res, K_check = relres_care(A, B, Q, R, X, N, None)
    assert res <= RESIDUAL
    assert np.allclose(K, K_check, rtol=1e-6, atol=1e-9 * max(1, np.abs(K).max()))
    assert_stable(A, B, K, None, False)


@SETTINGS
@given(regulator())
def test_dlqr(args):
    A, B, Q, R, N = args
    out = timed(lambda: lqg.dlqr(A, B, Q, R, N))
    if isinstance(out, Exception):
        return
    K, X, _ = out
    res, _ = relres_dare(A, B, Q, R, X, N, None)
    assert res <= RESIDUAL
    assert_stable(A, B, K, None, True)


@st.composite
def estimator(draw):
    n = draw(st.integers(1, 4))
    p = draw(st.integers(1, 3))
    g = draw(st.integers(1, 3))
    return (
        draw(matrices(n, n)),
        draw(matrices(n, g)),
        draw(matrices(p, n)),
        draw(psd(g)),
        draw(pd(p)),
    )


@SETTINGS
@given(estimator())
@example(LQE_EXAMPLES[0])
@example(LQE_EXAMPLES[1])
def test_lqe(args):
    A, G, C, W, V = args
    out = timed(lambda: lqg.lqe(A, G, C, W, V))
    if isinstance(out, Exception):
        return
    L, P, _ = out
    res, _ = relres_care(A.T, C.T, exact_weight(G, W), V, P, None, None)
    assert res <= RESIDUAL
    assert_stable(A.T, C.T, L.T, None, False)


@pytest.mark.parametrize("predictor", [False, True])
@SETTINGS
@given(args=estimator())
@example(args=DLQE_EXAMPLES[0])
@example(args=DLQE_EXAMPLES[1])
def test_dlqe(predictor, args):
    A, G, C, W, V = args
    fn = lqg.dlqe_predictor if predictor else lqg.dlqe
    out = timed(lambda: fn(A, G, C, W, V))
    if isinstance(out, Exception):
        return
    gain, P = out[0], out[1]
    res, _ = relres_dare(A.T, C.T, exact_weight(G, W), V, P, None, None)
    assert res <= RESIDUAL
    L = gain if predictor else A @ gain
    assert_stable(A.T, C.T, L.T, None, True)


@st.composite
def integral(draw):
    n = draw(st.integers(1, 4))
    m = draw(st.integers(1, 3))
    p = draw(st.integers(1, 3))
    dt = draw(st.none() | st.sampled_from([1e-3, 0.1, 1.0]))
    return (
        draw(matrices(n, n)),
        draw(matrices(n, m)),
        draw(matrices(p, n)),
        draw(psd(n + p)) + 1e-3 * np.eye(n + p),
        draw(pd(m)),
        dt,
    )


@SETTINGS
@given(integral())
def test_lqi(args):
    A, B, C, Q, R, dt = args
    out = timed(lambda: lqg.lqi(A, B, C, Q, R, dt=dt))
    if isinstance(out, Exception):
        return
    K, _, _ = out
    n, m = B.shape
    p = C.shape[0]
    Aa = np.zeros((n + p, n + p))
    Aa[:n, :n] = A
    Ba = np.vstack([B, np.zeros((p, m))])
    if dt is None:
        Aa[n:, :n] = -C
    else:
        Aa[n:, :n] = -C * dt
        Aa[n:, n:] = np.eye(p)
    assert_stable(Aa, Ba, K, None, dt is not None)


def power_of_two_scale(off, diag):
    """2^k bringing ||off|| to about max(||diag||, 1): the oracle's exponential then does not
    lose e^{A dt} to a huge off-diagonal block (which enters the result linearly)."""
    size = np.abs(off).sum(axis=0).max()
    if size == 0:
        return 1.0
    return 2.0 ** round(np.log2(size / max(np.abs(diag).sum(axis=0).max(), 1.0)))


exponents = st.sampled_from([1e-3, 0.01, 1.0, 10.0, 1e3, 1e6, 1e42, 1e200])


@SETTINGS
@given(matrices(2, 2), matrices(2, 1), exponents, st.floats(1e-4, 1.0))
def test_c2d(A, B, scale, dt):
    A = A * scale / 10
    out = timed(lambda: lqg.c2d(A, B, dt))
    if isinstance(out, Exception):
        return
    Ad, Bd = out
    assert np.all(np.isfinite(Ad)) and np.all(np.isfinite(Bd))
    if np.linalg.norm(A * dt, 1) < 50:
        beta = power_of_two_scale(B * dt, A * dt)
        F = sla.expm(np.block([[A, B / beta], [np.zeros((1, 3))]]) * dt)
        assert np.allclose(Ad, F[:2, :2], rtol=1e-8, atol=1e-10 * max(1, np.abs(F[:2, :2]).max()))
        Bd_ref = F[:2, 2:] * beta
        assert np.allclose(Bd, Bd_ref, rtol=1e-8, atol=1e-10 * max(1e-300, np.abs(Bd_ref).max()))


@SETTINGS
@given(matrices(2, 2), psd(2), exponents, st.floats(1e-4, 1.0))
def test_c2d_noise(A, W, scale, dt):
    A = A * scale / 10
    out = timed(lambda: lqg.c2d_noise(A, W, dt))
    if isinstance(out, Exception):
        return
    assert np.all(np.isfinite(out))
    if np.linalg.norm(A * dt, 1) < 20:
        beta = power_of_two_scale(W * dt, A * dt)
        F = sla.expm(np.block([[-A, W / beta], [np.zeros((2, 2)), A.T]]) * dt)
        Wd = F[2:, 2:].T @ F[:2, 2:] * beta
        # Van Loan's product F22' F12 carries rounding of eps |F22| |F12| (large for a stiff,
        # stable A: e^{-A dt} is then huge), in SciPy's evaluation as in ours.
        inherent = 100 * np.finfo(float).eps * np.abs(F[2:, 2:]).max() * np.abs(F[:2, 2:]).max()
        assert np.allclose(out, (Wd + Wd.T) / 2, rtol=1e-7, atol=1e-9 + inherent * beta)


@SETTINGS
@given(
    st.lists(st.floats(1e-6, 1e6), min_size=1, max_size=4),
    st.lists(st.floats(1e-6, 1e6), min_size=1, max_size=3),
)
def test_bryson(max_x, max_u):
    Q, R = lqg.bryson(max_x, max_u)
    assert np.allclose(np.diag(Q), 1 / np.array(max_x) ** 2)
    assert np.allclose(np.diag(R), 1 / np.array(max_u) ** 2)


@SETTINGS
@given(
    st.sampled_from([0.5, 1.0, 1e3, 1e200]),
    st.lists(st.sampled_from([0.0, 1.0, -3.0, 1e100, 1e308]), min_size=1, max_size=6),
)
def test_kalman_filter_steps_are_finite_or_refused(a, inputs):
    kf = timed(lambda: lqg.KalmanFilter([[a]], [[1.0]], [[1.0]], [[1.0]], [[1.0]], P0=[[1.0]]))
    if isinstance(kf, Exception):
        return
    for k, u in enumerate(inputs):
        before = (kf.x.copy(), kf.P.copy())
        step = (lambda u=u: kf.predict([u])) if k % 2 == 0 else (lambda u=u: kf.update([u]))
        out = timed(step)
        if isinstance(out, Exception):
            assert isinstance(out, OverflowError)
            np.testing.assert_array_equal(kf.x, before[0])
            np.testing.assert_array_equal(kf.P, before[1])
        assert np.all(np.isfinite(kf.x)) and np.all(np.isfinite(kf.P))


# DAREs found by the fuzzing above where a float64 residual accepted what the exact one (and the
# closed loop's eigenvalues in extended precision) refutes: a descriptor with entries of 5e4
# beside ones of 1 (condition estimates 1e16-1e22), and barely reachable modes (A entries of
# 1e-58 and 1e-225, Q = 0). The first two have no float64 solution whose exact residual is small
# (SciPy: 2.2e-7 and no solution); the others have one (SciPy's residuals 2.5e-3, 2.8e-17,
# 6.3e-9; the third's closed loop computed in float64 has |lambda| <= 0.78 for a gain whose
# exact closed loop has an eigenvalue at 1.00003).
_E4 = np.array(
    [
        [8.395578875950318e-01, 5e4, 5e4, 0.0],
        [5e-02, 1.0000000005, 5e4, -6.389688337755714e-02],
        [5e4, 5e4, 5.0001e04, 5e4],
        [-2.589572570636433e-01, -5e-02, 5e4, 9.5e-01],
    ]
)
FUZZED_DARES = {
    "descriptor-4": (
        np.full((4, 4), 1e6),
        np.full((4, 1), -1e6),
        np.diag([1e6, 0.0, 0.0, 0.0]),
        np.eye(1),
        None,
        _E4,
    ),
    "descriptor-3": (
        np.array([[0.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
        np.array([[1e6], [-1e6], [1.0]]),
        np.diag([-1.0520569922794092, 0.0, 0.0]),
        np.eye(1),
        None,
        np.array([[0.95, 3.2363927190164465e-01, 5e4], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
    ),
    "descriptor-2": (
        np.full((2, 2), 1e6),
        np.ones((2, 1)),
        np.array([[1.0, 4.360520602527693], [4.360520602527693, 0.3229733945126263]]),
        np.array([[6.838601705887206]]),
        None,
        np.array([[5.0001e04, 0.0], [5e4, 1.05]]),
    ),
    "hidden-unstable-mode": (
        np.array(
            [
                [1.0, 0.0, -1.9],
                [2.9009517091701547e-58, -1.0, -1e6],
                [9.0, -6.5994605329026195, 1e6],
            ]
        ),
        np.array([[8.770900813216784, -1e6, -8.748731151490077], [0, 0, 0], [0, 0, 0]]),
        np.zeros((3, 3)),
        np.eye(3),
        None,
        np.eye(3),
    ),
    "barely-reachable": (
        np.array(
            [
                [-4.9028076942631072e-45, -5.1194876743566944, 1e6],
                [-2.4140584754921968e-225, 1e-8, 1e6],
                [1.0, -1.0, 6.8128721591061314],
            ]
        ),
        np.array([[2.2250738585069563e-311, -2.4236196874086267e-121, 1e6], [0, 0, 0], [0, 0, 0]]),
        np.zeros((3, 3)),
        np.eye(3),
        None,
        None,
    ),
}
# No float64 solution certified: a RiccatiError saying so.
UNCERTIFIABLE = {"descriptor-4", "descriptor-3"}


# SciPy's solution of this one is stabilising in extended precision, but its closed loop has
# entries near 1e58 (the gain of a mode reached through 1e-58): the Stein equation that would
# certify its stability overflows in float64, and ours is refused as not certifiable.
NOT_YET_CERTIFIED = {"hidden-unstable-mode"}


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(name, marks=pytest.mark.xfail(strict=True, raises=excavator.RiccatiError))
        if name in NOT_YET_CERTIFIED
        else name
        for name in sorted(FUZZED_DARES)
    ],
)
def test_fuzzed_dare_is_verified_or_refused_as_uncertifiable(name):
    A, B, Q, R, S, E = FUZZED_DARES[name]
    if name in UNCERTIFIABLE:
        with pytest.raises(excavator.RiccatiError, match="cannot be certified"):
            lqg.solve_dare(A, B, Q, R, S=S, E=E)
        try:
            expected = sla.solve_discrete_are(A, B, Q, R, e=E, s=S)
        except np.linalg.LinAlgError:
            return
        assert relres_dare(A, B, Q, R, expected, S, E)[0] > RESIDUAL  # SciPy's fails too
        return
    X = lqg.solve_dare(A, B, Q, R, S=S, E=E)
    res, K = relres_dare(A, B, Q, R, X, S, E)
    assert res <= RESIDUAL, res
    assert_stable(A, B, K, E, True)
