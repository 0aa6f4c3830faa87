"""Subspace identification of a discrete state-space model from uniformly sampled input-output
data: PO-MOESP for ``A`` and ``C``, linear least squares for ``B``, ``D`` and the initial state.

The method is past-output MOESP (Verhaegen 1994; Verhaegen & Verdult, *Filtering and System
Identification*, 2007, sec. 9.6), not N4SID. Both find the same column space of the extended
observability matrix from one LQ factorisation of the block-Hankel data matrices; they differ in
what they do next. MOESP reads ``A`` and ``C`` from that column space (shift invariance) and then,
with ``A`` and ``C`` fixed, the simulated output is linear in ``B``, ``D``, the initial state and
an output offset, so those are the exact minimiser of the output (simulation) error, by one
linear least-squares problem. That is the criterion the model is judged by here (MATLAB
``compare``'s fit of the simulation, not of one-step predictions) and the criterion the per-joint
models are fitted by; N4SID regresses ``A, B, C, D`` together on estimated state sequences, a
one-step equation error, and its ``B`` and ``D`` then depend on how those states were weighted.
The past inputs and outputs as instruments make the ``A, C`` estimate consistent under coloured
output noise (a plain MOESP would be biased by it).

The numerics are numpy/SciPy rather than Rust: a one-shot fit of a few thousand samples, whose
cost is one QR and one SVD of a few hundred columns and one least squares, all of which numpy
already hands to LAPACK, and a state recursion of a few thousand small matrix products.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import linalg

Array = NDArray[np.float64]

__all__ = ["SubspaceModel", "moesp", "sample_limit", "simulate"]

#: The default block-row count (past and future horizon) of the Hankel matrices, as SIPPY's
#: default ``f = 20``: long enough to hold a few time constants of the slow joints at 100 Hz and
#: an input delay of several samples, short enough that a log of a few hundred samples fits.
DEFAULT_HORIZON = 20


@dataclass(frozen=True)
class SubspaceModel:
    """``x[k+1] = A x[k] + B (u[k] - u_offset)``,
    ``y[k] = C x[k] + D (u[k] - u_offset) + y_offset``, from ``x[0] = x0``; step ``dt``."""

    A: Array
    B: Array
    C: Array
    D: Array
    x0: Array
    u_offset: Array
    y_offset: Array
    dt: float
    #: The singular values of the projected data (a gap after the first ``order`` of them is the
    #: data's evidence for that order).
    singular_values: Array = field(repr=False)

    @property
    def order(self) -> int:
        return int(self.A.shape[0])

    @property
    def poles(self) -> Array:
        """The eigenvalues of ``A`` (discrete poles)."""
        return np.linalg.eigvals(self.A)


def sample_limit(order: int, inputs: int, outputs: int, horizon: int = DEFAULT_HORIZON) -> int:
    """The fewest samples :func:`moesp` accepts: the block-Hankel data matrix of ``2 horizon``
    block rows needs at least as many columns as rows, and the least squares for ``B``, ``D``,
    ``x0`` and the offset more equations than unknowns.

    See Also
    --------
    moesp : Refuses fewer samples, saying how many it needs.

    Examples
    --------
    >>> sample_limit(6, 3, 3)   # three joints at the default horizon of 20
    280
    >>> sample_limit(6, 3, 3, horizon=5)
    70
    """
    hankel = 2 * horizon * (inputs + outputs + 1)
    unknowns = order * inputs + outputs * inputs + order + outputs
    return max(hankel, math.ceil(unknowns / outputs) + 1)


def _as_columns(name: str, value: ArrayLike) -> Array:
    a = np.asarray(value, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ValueError(f"{name} must be a (N,) or (N, channels) array, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        row = int(np.nonzero(~np.all(np.isfinite(a), axis=1))[0][0])
        raise ValueError(f"{name} must be finite; row {row} is not")
    return a


def _hankel(w: Array, start: int, rows: int, columns: int) -> Array:
    """Block-Hankel matrix of ``rows`` block rows of the samples ``w`` (N, channels) from
    ``start``: block row ``i`` holds ``w[start + i : start + i + columns].T``."""
    return np.concatenate([w[start + i : start + i + columns].T for i in range(rows)])


def _state_regressors(A: Array, C: Array, u: Array) -> tuple[Array, Array]:
    """The output's linear dependence on ``vec(B)`` (column-major) and on ``x0``:
    ``y[k] = Phi_B[k] vec(B) + Phi_x[k] x0`` for ``x[k+1] = A x[k] + B u[k]``, ``y = C x``.

    Returns arrays of shape (N, outputs, order * inputs) and (N, outputs, order)."""
    n, (N, m) = A.shape[0], u.shape
    # Z[k] = d x[k] / d vec(B): Z[k+1] = A Z[k] + (u[k]' kron I).
    forcing = np.einsum("kp,ij->kipj", u, np.eye(n)).reshape(N, n, m * n)
    Z = np.zeros((n, n * m))
    phi_b = np.empty((N, C.shape[0], n * m))
    phi_x = np.empty((N, C.shape[0], n))
    power = np.eye(n)
    for k in range(N):
        phi_b[k] = C @ Z
        phi_x[k] = C @ power
        Z = A @ Z + forcing[k]
        power = A @ power
    return phi_b, phi_x


def moesp(
    u: ArrayLike,
    y: ArrayLike,
    order: int,
    *,
    dt: float = 1.0,
    horizon: int = DEFAULT_HORIZON,
    feedthrough: bool = False,
) -> SubspaceModel:
    """Identify a discrete state-space model of order ``order`` by PO-MOESP.

    Parameters
    ----------
    u : (N, inputs) array_like
        Inputs at uniform steps (``u[k]`` held over step ``k``).
    y : (N, outputs) array_like
        Outputs at the same instants.
    order : int
        The state dimension, ``1 <= order <= (horizon - 1) * outputs``.
    dt : float
        The sampling step (s), carried into the model.
    horizon : int
        Block rows of the past and of the future Hankel matrices (>= 2).
    feedthrough : bool
        Estimate ``D``; by default ``D = 0`` (as MATLAB ``n4sid``'s ``'Feedthrough'`` default):
        a measurement taken before the command sent at the same instant acts.

    Returns
    -------
    SubspaceModel
        The operating point is removed first: ``u_offset`` is the inputs' mean; ``y_offset``, the
        output's mean plus a constant offset fitted with ``B``, ``D`` and ``x0``. Each channel is
        scaled to unit spread for the subspace step and the least squares (so every output
        weighs the same whatever its units); the model is returned unscaled.

    Raises
    ------
    ValueError
        Naming the argument: ``order`` or ``horizon`` out of range, too few ``samples``, an
        input that never moves, shapes that do not agree.

    Warns
    -----
    RuntimeWarning
        When the identified ``A`` is not stable (spectral radius >= 1): its simulation diverges.

    See Also
    --------
    simulate : The model's response to an input.
    excavator.logcoupled.fit_log_coupled : The coupled model of a machine's log.

    Examples
    --------
    >>> from scipy import signal
    >>> A = np.array([[0.9, 0.2], [-0.2, 0.9]]); B = np.array([[1.0], [0.5]])
    >>> C = np.array([[1.0, 0.0]]); D = np.zeros((1, 1))
    >>> u = np.random.default_rng(0).normal(size=(800, 1))
    >>> _, y, _ = signal.dlsim((A, B, C, D, 1.0), u)
    >>> model = moesp(u, y, 2)
    >>> np.round(np.sort_complex(model.poles), 6)
    array([0.9-0.2j, 0.9+0.2j])
    """
    u = _as_columns("u", u)
    y = _as_columns("y", y)
    if u.shape[0] != y.shape[0]:
        raise ValueError(f"u and y must have as many samples, got {u.shape[0]} and {y.shape[0]}")
    if isinstance(horizon, bool) or int(horizon) != horizon or horizon < 2:
        raise ValueError(f"horizon must be an integer >= 2, got {horizon!r}")
    horizon = int(horizon)
    N, m = u.shape
    l = y.shape[1]  # noqa: E741 (the outputs' count, as in the literature)
    limit = (horizon - 1) * l
    if isinstance(order, bool) or int(order) != order or not 1 <= order <= limit:
        raise ValueError(
            f"order must be an integer in 1..{limit} ((horizon - 1) x outputs, horizon "
            f"{horizon}, {l} outputs), got {order!r}"
        )
    order = int(order)
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive step in s, got {dt!r}")
    need = sample_limit(order, m, l, horizon)
    if N < need:
        raise ValueError(
            f"samples: {N}; order {order} with horizon {horizon}, {m} inputs and {l} outputs "
            f"needs at least {need} (a shorter horizon needs fewer)"
        )
    u_offset, y_mean = u.mean(axis=0), y.mean(axis=0)
    u_scale = u.std(axis=0)
    still = np.nonzero(np.ptp(u, axis=0) == 0)[0]
    if still.size:
        raise ValueError(f"u: input {int(still[0])} never moves: its B column has no data")
    y_scale = y.std(axis=0)
    y_scale[y_scale == 0] = 1.0
    us = (u - u_offset) / u_scale
    ys = (y - y_mean) / y_scale

    # LQ factorisation of [1; U_f; U_p; Y_p; Y_f] (past inputs and outputs as instruments): the
    # future outputs' part orthogonal to the future inputs and explained by the past is L32 Q2,
    # whose column space is that of the extended observability matrix.
    s, j = horizon, N - 2 * horizon + 1
    # A row of ones with the future inputs projects out what is left of the operating point
    # (the means of a finite record are not an equilibrium pair), which would otherwise pass
    # for a mode.
    data = np.concatenate(
        [
            np.ones((1, j)),
            _hankel(us, s, s, j),
            _hankel(us, 0, s, j),
            _hankel(ys, 0, s, j),
            _hankel(ys, s, s, j),
        ]
    )
    L = linalg.qr(data.T, mode="r", check_finite=False)[0].T
    a, b = 1 + s * m, 1 + s * (2 * m + l)
    L32 = L[b:, a:b]
    U, sv, _ = np.linalg.svd(L32, full_matrices=False)
    Ob = U[:, :order] * sv[:order]
    Cs = Ob[:l]
    As = np.linalg.lstsq(Ob[:-l], Ob[l:], rcond=None)[0]

    # With A and C fixed the simulated output is linear in vec(B), vec(D), x0 and the offset.
    phi_b, phi_x = _state_regressors(As, Cs, us)
    blocks = [phi_b, phi_x]
    if feedthrough:
        blocks.append(np.einsum("kp,ij->kijp", us, np.eye(l)).reshape(N, l, l * m))
    blocks.append(np.broadcast_to(np.eye(l), (N, l, l)))
    design = np.concatenate(blocks, axis=2).reshape(N * l, -1)
    if not np.all(np.isfinite(design)):
        raise ValueError(
            f"order: the order-{order} model read from the data grows without bound over "
            f"{N} samples; choose another order"
        )
    scale = np.linalg.norm(design, axis=0)
    scale[scale == 0] = 1.0
    theta = np.linalg.lstsq(design / scale, ys.reshape(-1), rcond=None)[0] / scale
    nb = order * m
    Bs = theta[:nb].reshape(m, order).T
    x0s = theta[nb : nb + order]
    Ds = theta[nb + order : nb + order + l * m].reshape(l, m) if feedthrough else None
    offset = theta[-l:]

    A = As
    B = Bs / u_scale
    C = Cs * y_scale[:, None]
    D = Ds * y_scale[:, None] / u_scale if feedthrough else np.zeros((l, m))
    radius = float(np.max(np.abs(np.linalg.eigvals(A))))
    if radius >= 1.0:
        warnings.warn(
            f"moesp: the identified model is not stable (spectral radius {radius:.6f} >= 1); "
            "its simulation diverges (try another order or a longer record)",
            RuntimeWarning,
            stacklevel=2,
        )
    return SubspaceModel(
        A=A, B=B, C=C, D=D, x0=x0s, u_offset=u_offset, y_offset=y_mean + y_scale * offset,
        dt=float(dt), singular_values=sv,
    )  # fmt: skip


def simulate(model: SubspaceModel, u: ArrayLike, x0: ArrayLike | None = None) -> Array:
    """The model's output (N, outputs) for the inputs ``u`` (N, inputs), from ``x0`` (default
    the model's own ``x0``).

    See Also
    --------
    moesp : Identifies the model.
    scipy.signal.dlsim : The same recursion on deviations from the operating point.

    Examples
    --------
    >>> m = SubspaceModel(A=np.array([[0.5]]), B=np.array([[1.0]]), C=np.array([[1.0]]),
    ...                   D=np.zeros((1, 1)), x0=np.zeros(1), u_offset=np.zeros(1),
    ...                   y_offset=np.zeros(1), dt=1.0, singular_values=np.ones(1))
    >>> simulate(m, np.ones(4))[:, 0]
    array([0.  , 1.  , 1.5 , 1.75])
    """
    v = _as_columns("u", u) - model.u_offset
    x = np.array(model.x0 if x0 is None else x0, dtype=float)
    out = np.empty((v.shape[0], model.C.shape[0]))
    for k in range(v.shape[0]):
        out[k] = model.C @ x + model.D @ v[k]
        x = model.A @ x + model.B @ v[k]
    return out + model.y_offset
