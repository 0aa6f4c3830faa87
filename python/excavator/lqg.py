"""Riccati solvers, optimal gains, discretisation and Kalman filters.

Thin front over the Rust core :mod:`excavator._core`: this module turns array-likes into float64
arrays and documents the conventions; every check (shapes, finiteness, symmetry, definiteness,
solvability) happens in the core and names the offending argument.

Conventions: the Riccati equations are SciPy's (``solve_continuous_are``,
``solve_discrete_are``); the gains return ``(K, S, E)`` as python-control's ``lqr`` does. Unlike
python-control, :func:`dlqe` returns the *filter* gain ``M`` (current estimate); the predictor
gain is :func:`dlqe_predictor`.

Every Riccati solve and discretisation polls Python's signal handlers while it iterates, so
Ctrl-C stops a long one with ``KeyboardInterrupt``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core

__all__ = [
    "KalmanFilter",
    "RiccatiInfo",
    "bryson",
    "c2d",
    "c2d_delayed",  # noqa: F822 - lqg_delay, through __getattr__
    "c2d_noise",
    "dlqe",
    "dlqe_predictor",
    "dlqi_delayed",  # noqa: F822
    "dlqr",
    "lqe",
    "lqi",
    "loop_margins",  # noqa: F822
    "lqr",
    "solve_care",
    "solve_dare",
]

Array = NDArray[np.float64]


_FLOAT64 = np.dtype(np.float64)


def _real_array(name: str, value: ArrayLike) -> np.ndarray:
    """``np.asarray(value)`` if it holds real numbers (or booleans), else ``TypeError``: the one
    rule for matrices and vectors (strings, objects and complex data are refused, not parsed)."""
    array = np.asarray(value)
    if np.iscomplexobj(array):
        raise TypeError(f"{name} must be real, got complex data (dtype {array.dtype})")
    if not (np.issubdtype(array.dtype, np.number) or array.dtype == np.bool_):
        raise TypeError(f"{name} must be a real numeric array, got dtype {array.dtype}")
    return array


def _matrix(name: str, value: ArrayLike) -> Array:
    """A real 2-D float64 array (a scalar becomes 1 x 1); complex input raises ``TypeError``."""
    # Fast path (an identity test of numpy's native float64 descriptor is 45 ns cheaper than ==,
    # per argument of a 6 us lqr); any other float64 descriptor takes the general path below.
    if type(value) is np.ndarray and value.dtype is _FLOAT64 and value.ndim == 2:
        return value
    array = _real_array(name, value)
    if array.ndim == 0:
        array = array.reshape(1, 1)
    elif array.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (or a scalar), got shape {array.shape}")
    return np.asarray(array, dtype=np.float64)


def _optional(name: str, value: ArrayLike | None) -> Array | None:
    return None if value is None else _matrix(name, value)


def _vector(name: str, value: ArrayLike) -> Array:
    array = _real_array(name, value)
    if array.ndim == 0:
        array = array.reshape(1)
    elif array.ndim == 2 and 1 in array.shape:
        array = array.reshape(-1)
    elif array.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {array.shape}")
    return np.ascontiguousarray(array, dtype=np.float64)


@dataclass(frozen=True)
class RiccatiInfo:
    """Diagnostics of a Riccati solve.

    Attributes
    ----------
    relative_residual : float
        ``||residual||_F`` divided by the sum of the Frobenius norms of the equation's terms.
    condition_estimate : float
        Estimate of the relative condition number of ``X`` (Byers' estimate).
    gain : ndarray
        The gain the solution implies: ``R^-1 (B'XE + S')`` (CARE) or
        ``(R + B'XB)^-1 (B'XA + S')`` (DARE).
    closed_loop_eigenvalues : ndarray
        Eigenvalues of the pencil ``(A - B K, E)``.
    iterations : int
        Sign-function (CARE) or doubling (DARE) iterations; 0 when the Schur method gave X.
    refinement_steps : int
        Newton refinement steps taken.
    """

    relative_residual: float
    condition_estimate: float
    gain: Array
    closed_loop_eigenvalues: NDArray[np.complex128]
    iterations: int
    refinement_steps: int


def _riccati(solver: Any, A, B, Q, R, S, E, return_info: bool, allow_marginal: bool):
    X, K, eigenvalues, info = solver(
        _matrix("A", A),
        _matrix("B", B),
        _matrix("Q", Q),
        _matrix("R", R),
        _optional("S", S),
        _optional("E", E),
        bool(return_info),
        bool(allow_marginal),
    )
    if not return_info:
        return X
    return X, RiccatiInfo(
        relative_residual=info["relative_residual"],
        condition_estimate=info["condition_estimate"],
        gain=K,
        closed_loop_eigenvalues=eigenvalues,
        iterations=info["iterations"],
        refinement_steps=info["refinement_steps"],
    )


def solve_care(A, B, Q, R, *, S=None, E=None, return_info=False, allow_marginal=False):
    """Stabilising solution of the continuous algebraic Riccati equation.

    Solves ``A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S') + Q = 0`` (SciPy's
    ``solve_continuous_are``) by the matrix sign function of the balanced Hamiltonian with
    Newton refinement; when that fails, or its result does not pass the checks, by the Schur
    method (ordered real Schur form of the Hamiltonian). Every solution returned has a strictly
    stable closed loop and a relative residual within a small multiple of the rounding level
    scaled by its condition number (at most ``sqrt(eps)``).

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    Q : (n, n) array_like
        Symmetric.
    R : (m, m) array_like
        Symmetric and nonsingular, not necessarily definite (a scalar for one input): an
        indefinite R (H-infinity and game problems) is accepted as by SciPy and MATLAB's
        ``icare``. A singular or non-symmetric R raises ``ValueError``. :func:`lqr` and the
        estimators require a positive definite R (V), which their cost needs.
    S : (n, m) array_like, optional
        Cross term; zero if omitted.
    E : (n, n) array_like, optional
        Nonsingular descriptor; identity if omitted.
    return_info : bool, optional
        Also return a :class:`RiccatiInfo` with the residual and a condition estimate.
    allow_marginal : bool, optional
        If the Hamiltonian has eigenvalues on the imaginary axis (the unit circle for
        :func:`solve_dare`), so that no stabilising solution exists, return the maximal
        (almost-stabilising) solution instead of raising, when one exists: its closed loop has
        eigenvalues on the axis (circle), so a regulator built from it is not asymptotically
        stable (SciPy returns this solution for CAREX 11). Computed by Newton's method from a
        stabilising start (linear convergence); it is returned only if its relative residual
        is at most ``sqrt(eps)`` and its closed-loop eigenvalues lie within 1e-6 (relative)
        of the boundary; X itself is then determined to about ``sqrt(eps)`` only. Default
        ``False``: such problems raise :class:`excavator.RiccatiError`.

    Returns
    -------
    X : (n, n) ndarray
        The symmetric stabilising solution (the maximal one with ``allow_marginal``).
    info : RiccatiInfo
        Only if ``return_info`` is true.

    Raises
    ------
    ValueError
        Malformed input (the message names the argument).
    TypeError
        Complex input.
    excavator.RiccatiError
        No stabilising solution; the message says why.
    """
    return _riccati(_core.solve_care, A, B, Q, R, S, E, return_info, allow_marginal)


def solve_dare(A, B, Q, R, *, S=None, E=None, return_info=False, allow_marginal=False):
    """Stabilising solution of the discrete algebraic Riccati equation.

    Solves ``A'XA - E'XE - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q = 0`` (SciPy's
    ``solve_discrete_are``) by structure-preserving doubling with Newton refinement, and when
    that fails or its result does not pass the checks, by the Schur method on a Cayley
    transform of the symplectic pencil (which needs no inverse of A). Parameters, returns and
    exceptions as :func:`solve_care`; R may also be singular positive semidefinite here (only
    R + B'XB must be nonsingular).
    """
    return _riccati(_core.solve_dare, A, B, Q, R, S, E, return_info, allow_marginal)


_NDARRAY = np.ndarray


def _regulator(core: Any, A, B, Q, R, N):
    """``core(A, B, Q, R, N)`` with the arguments as float64 matrices. ndarrays are passed as
    they are (the binding takes 2-D float64 ones, and refuses others with ``TypeError`` before
    any work); only what it refuses goes through ``_matrix``, whose conversion and messages
    then decide. The per-argument checks in Python cost a seventh of a paper-model ``lqr``."""
    if type(A) is type(B) is type(Q) is type(R) is _NDARRAY and (N is None or type(N) is _NDARRAY):
        try:
            return core(A, B, Q, R, N)
        except TypeError:
            pass
    return core(
        _matrix("A", A), _matrix("B", B), _matrix("Q", Q), _matrix("R", R), _optional("N", N)
    )


def lqr(A, B, Q, R, N=None):
    """Continuous-time linear quadratic regulator.

    Minimises ``integral(x'Qx + u'Ru + 2x'Nu) dt`` for ``dx/dt = Ax + Bu`` with ``u = -Kx``.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    Q : (n, n) array_like
        Symmetric positive semidefinite state weight.
    R : (m, m) array_like
        Symmetric positive definite input weight (a scalar for one input).
    N : (n, m) array_like, optional
        Cross weight.

    Returns
    -------
    K : (m, n) ndarray
        State-feedback gain.
    S : (n, n) ndarray
        Stabilising solution of the Riccati equation.
    E : (n,) ndarray of complex
        Closed-loop eigenvalues, of ``A - BK``.
    """
    return _regulator(_core.lqr, A, B, Q, R, N)


def dlqr(A, B, Q, R, N=None):
    """Discrete-time linear quadratic regulator for ``x[k+1] = A x[k] + B u[k]``.

    Minimises ``sum(x'Qx + u'Ru + 2x'Nu)``; returns ``(K, S, E)`` as :func:`lqr`, with ``E``
    the eigenvalues of ``A - BK`` (inside the unit circle).
    """
    return _regulator(_core.dlqr, A, B, Q, R, N)


def _estimator_args(A, G, C, W, V, N):
    return (
        _matrix("A", A),
        _matrix("G", G),
        _matrix("C", C),
        _matrix("W", W),
        _matrix("V", V),
        _optional("N", N),
    )


def lqe(A, G, C, W, V, N=None):
    """Continuous-time Kalman(-Bucy) estimator gain.

    For ``dx/dt = Ax + Bu + Gw``, ``y = Cx + v`` with white noises of intensities
    ``E[ww'] = W``, ``E[vv'] = V``, ``E[wv'] = N``, the estimator
    ``dx_hat/dt = A x_hat + B u + L (y - C x_hat)`` with ``L = (P C' + G N) V^-1``.

    Returns
    -------
    L : (n, p) ndarray
        Estimator gain.
    P : (n, n) ndarray
        Steady-state error covariance (the filter Riccati equation's solution).
    E : (n,) ndarray of complex
        Estimator eigenvalues, of ``A - LC``.
    """
    return _core.lqe(*_estimator_args(A, G, C, W, V, N))


def dlqe(A, G, C, W, V, N=None):
    """Discrete-time Kalman filter gain (current-estimate form).

    For ``x[k+1] = A x[k] + B u[k] + G w[k]``, ``y[k] = C x[k] + v[k]``, with covariances
    ``W``, ``V`` and cross covariance ``N``: the filter update
    ``x[k|k] = x[k|k-1] + M (y[k] - C x[k|k-1])`` with ``M = P C' (C P C' + V)^-1``.

    Returns
    -------
    M : (n, p) ndarray
        Filter (innovation) gain. python-control's ``dlqe`` returns the predictor gain
        instead; that one is :func:`dlqe_predictor`.
    P : (n, n) ndarray
        Steady-state prior (one-step prediction) error covariance.
    E : (n,) ndarray of complex
        Eigenvalues of ``A - L C`` with ``L`` the predictor gain.
    """
    M, _L, P, _posterior, E = _core.dlqe(*_estimator_args(A, G, C, W, V, N))
    return M, P, E


def dlqe_predictor(A, G, C, W, V, N=None):
    """Discrete-time Kalman predictor gain ``L = (A P C' + G N)(C P C' + V)^-1``.

    The one-step predictor ``x[k+1|k] = A x[k|k-1] + B u[k] + L (y[k] - C x[k|k-1])``; without
    cross covariance ``L = A M`` with ``M`` from :func:`dlqe`. Returns ``(L, P, E)``.
    """
    _M, L, P, _posterior, E = _core.dlqe(*_estimator_args(A, G, C, W, V, N))
    return L, P, E


def lqi(A, B, C, Q, R, N=None, *, dt=None):
    """LQR with integral action on the outputs ``y = C x``.

    The state is augmented with ``z``, ``dz/dt = r - C x`` (continuous) or
    ``z[k+1] = z[k] + dt (r[k] - C x[k])`` (discrete, when ``dt`` is given; ``A``, ``B`` are then
    the discrete model). ``Q`` and ``N`` weight the augmented state ``[x; z]``.

    Returns
    -------
    K : (m, n + p) ndarray
        Gain on ``[x; z]``: ``u = -K [x; z]``.
    S : (n + p, n + p) ndarray
    E : ndarray of complex
        Closed-loop eigenvalues of the augmented system.
    """
    return _core.lqi(
        _matrix("A", A),
        _matrix("B", B),
        _matrix("C", C),
        _matrix("Q", Q),
        _matrix("R", R),
        _optional("N", N),
        None if dt is None else float(dt),
    )


def c2d(A, B, dt):
    """Zero-order-hold discretisation: ``(Ad, Bd) = (e^{A dt}, int_0^dt e^{A s} ds B)``.

    ``dt`` in seconds.
    """
    return _core.c2d(_matrix("A", A), _matrix("B", B), float(dt))


def c2d_noise(A, W, dt):
    """Van Loan's discretisation of a continuous white-noise intensity ``W``.

    Returns ``Wd = int_0^dt e^{A s} W e^{A' s} ds``, the covariance of the sampled process noise.
    """
    return _core.c2d_noise(_matrix("A", A), _matrix("W", W), float(dt))


def bryson(max_x, max_u):
    """Bryson's rule: ``Q = diag(1 / max_x**2)``, ``R = diag(1 / max_u**2)``.

    Parameters
    ----------
    max_x, max_u : array_like
        Largest acceptable magnitude of each state and each input (positive).
    """
    max_x = np.atleast_1d(np.asarray(max_x, dtype=np.float64))
    max_u = np.atleast_1d(np.asarray(max_u, dtype=np.float64))
    for name, values in (("max_x", max_x), ("max_u", max_u)):
        if values.ndim != 1 or not np.all(np.isfinite(values)) or np.any(values <= 0):
            raise ValueError(f"{name} must be a 1-D array of finite positive numbers")
    return np.diag(1.0 / max_x**2), np.diag(1.0 / max_u**2)


class KalmanFilter:
    """Discrete Kalman filter for ``x[k+1] = A x + B u + w``, ``y = C x + v``.

    ``E[ww'] = W``, ``E[vv'] = V``. :meth:`predict` is the time update, :meth:`update` the
    measurement update (Joseph's form).

    Parameters
    ----------
    A, B, C, W, V : array_like
    x0 : (n,) array_like, optional
        Initial estimate; zero if omitted.
    P0 : (n, n) array_like, optional
        Initial covariance; the steady-state prior covariance if omitted (which requires a
        detectable ``(C, A)``).
    """

    def __init__(self, A, B, C, W, V, x0=None, P0=None):
        self._inner = _core.KalmanFilter(
            _matrix("A", A),
            _matrix("B", B),
            _matrix("C", C),
            _matrix("W", W),
            _matrix("V", V),
            None if x0 is None else _vector("x0", x0),
            _optional("P0", P0),
        )

    def predict(self, u) -> None:
        """Time update: ``x <- A x + B u``, ``P <- A P A' + W``."""
        self._inner.predict(_vector("u", u))

    def update(self, y) -> Array:
        """Measurement update with ``y``; returns the innovation ``y - C x`` (prior)."""
        return self._inner.update(_vector("y", y))

    @property
    def x(self) -> Array:
        """Current state estimate."""
        return self._inner.x

    @property
    def P(self) -> Array:  # noqa: N802 - the conventional name
        """Current error covariance."""
        return self._inner.P


# --- delay-aware discrete design and loop margins ----------------------------------------------
# (in their own module, lqg_delay, which builds on this one; part of this module's interface)
_DELAY_AWARE = ("c2d_delayed", "dlqi_delayed", "loop_margins")


def __getattr__(name: str):
    if name in _DELAY_AWARE:
        from . import lqg_delay

        return getattr(lqg_delay, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
