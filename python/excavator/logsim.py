"""Exact response of the joint model ``1/(m s^2 + b s + c)`` at a log's own, non-uniform time
stamps, with the command held between stamps and an optional dead time.

The delayed command ``u(t - tau)`` is piecewise constant with breaks at ``t_k + tau``; on the
merged grid of stamps and breaks every interval is an exact zero-order-hold step
``x <- Phi(h) x + Gamma(h) v``. ``Phi(h) = e^{A h}`` comes in closed form for all intervals at
once (the 2 x 2 exponential by the Cayley-Hamilton split ``e^{sigma h} (C I + S (A - sigma I))``,
written without overflow or cancellation for any damping), and the time-varying affine recursion
is solved by a parallel prefix scan (log2 N vectorised compositions), so no Python loop runs per
sample. Before the first stamp the command is taken as held at its first value.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

__all__ = ["response_basis", "simulate_at_stamps"]


def _transition(a0: float, a1: float, h: Array) -> tuple[Array, Array, Array, Array]:
    """Entries (p11, p12, p21, p22) of ``e^{A h}``, ``A = [[0, 1], [-a0, -a1]]``, a0, a1 > 0."""
    sigma = -0.5 * a1
    mu2 = 0.25 * a1 * a1 - a0
    if mu2 < 0.0:
        nu = np.sqrt(-mu2)
        e = np.exp(sigma * h)
        ec = e * np.cos(nu * h)
        es = e * h * np.sinc(nu * h / np.pi)
    else:
        mu = np.sqrt(mu2)
        # e^{sigma h} cosh(mu h) and e^{sigma h} sinh(mu h) / mu from the slow exponential
        # e^{(sigma + mu) h} <= 1 times bounded factors: no overflow for stiff joints or long gaps,
        # no cancellation near critical damping (mu -> 0, where sinh(mu h) / mu -> h).
        ep = np.exp((sigma + mu) * h)
        x = 2.0 * mu * h
        small = x < 1e-8
        safe = np.where(small, 1.0, x)
        ratio = np.where(small, 1.0 - 0.5 * x, -np.expm1(-safe) / safe)
        es = ep * h * ratio
        ec = 0.5 * ep * (1.0 + np.exp(-x))
    half = 0.5 * a1
    return ec + half * es, es, -a0 * es, ec - half * es


def _scan(f11, f12, f21, f22, g1, g2):
    """Prefix compositions of the affine maps ``x -> F_i x + g_i`` (Hillis-Steele), in place:
    afterwards map i is ``M_i o ... o M_0``."""
    n = f11.size
    d = 1
    while d < n:
        a11, a12, a21, a22 = f11[d:], f12[d:], f21[d:], f22[d:]
        b11, b12, b21, b22 = f11[:-d], f12[:-d], f21[:-d], f22[:-d]
        c1 = a11 * g1[:-d] + a12 * g2[:-d] + g1[d:]
        c2 = a21 * g1[:-d] + a22 * g2[:-d] + g2[d:]
        n11 = a11 * b11 + a12 * b21
        n12 = a11 * b12 + a12 * b22
        n21 = a21 * b11 + a22 * b21
        n22 = a21 * b12 + a22 * b22
        f11[d:], f12[d:], f21[d:], f22[d:] = n11, n12, n21, n22
        g1[d:], g2[d:] = c1, c2
        d *= 2


def response_basis(
    a0: float, a1: float, t: ArrayLike, v: ArrayLike, tau: float = 0.0
) -> tuple[Array, Array, Array]:
    """The angle of ``x' = A x + B v(t - tau)``, ``A = [[0, 1], [-a0, -a1]]``, ``B = [0, a0]'``
    (unit static gain) at the stamps ``t``, split into its linear parts: the forced response from
    rest, and the free responses from a unit initial angle and from a unit initial rate.

    ``v[k]`` is held on ``[t[k], t[k+1])`` and at ``v[0]`` before ``t[0]``.

    Examples
    --------
    >>> t = np.array([0.0, 0.5, 0.7, 1.9, 3.0, 20.0])
    >>> forced, _, _ = response_basis(4.0, 4.0, t, np.ones(6))
    >>> round(float(forced[-1]), 6)   # unit static gain, settled
    1.0
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    if not (a0 > 0 and a1 > 0 and np.isfinite(a0) and np.isfinite(a1)):
        raise ValueError(f"a0 and a1 must be finite and positive, got {a0}, {a1}")
    if not (np.isfinite(tau) and tau >= 0):
        raise ValueError(f"tau must be a finite delay >= 0 s, got {tau}")
    if tau > 0.0:
        breaks = t[1:] + tau
        grid = np.union1d(t, breaks[breaks < t[-1]])
        mid = 0.5 * (grid[:-1] + grid[1:]) - tau
        held = v[np.clip(np.searchsorted(t, mid, side="right") - 1, 0, None)]
        at = np.searchsorted(grid, t)
    else:
        grid, held, at = t, v[:-1], np.arange(t.size)
    h = np.diff(grid)
    f11, f12, f21, f22 = _transition(a0, a1, h)
    # Gamma = A^-1 (Phi - I) B = (Phi - I) A^-1 B and A^-1 B = [-1, 0]' for this B.
    g1, g2 = (1.0 - f11) * held, -f21 * held
    _scan(f11, f12, f21, f22, g1, g2)
    forced = np.concatenate([[0.0], g1])[at]
    free_angle = np.concatenate([[1.0], f11])[at]
    free_rate = np.concatenate([[0.0], f12])[at]
    return forced, free_angle, free_rate


def simulate_at_stamps(
    m: float,
    b: float,
    c: float,
    t: ArrayLike,
    u: ArrayLike,
    x0: tuple[float, float] = (0.0, 0.0),
    tau: float = 0.0,
) -> Array:
    """Response of ``1/(m s^2 + b s + c)`` to ``u(t - tau)`` held between the stamps ``t`` (any
    increasing stamps), from the initial angle and rate ``x0`` (rad, rad/s).

    Examples
    --------
    >>> from excavator.identification import simulate_joint_model
    >>> t = np.arange(200) * 1e-3
    >>> u = np.where(t >= 0.01, 0.02, 0.0)
    >>> y = simulate_at_stamps(1e-4, 0.02, 1.0, t, u)
    >>> bool(np.allclose(y, simulate_joint_model(1e-4, 0.02, 1.0, t, u), atol=1e-14))
    True
    """
    for name, value in (("m", m), ("b", b), ("c", c)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite positive number, got {value}")
    forced, free_angle, free_rate = response_basis(c / m, b / m, t, u, tau)
    return forced / c + x0[0] * free_angle + x0[1] * free_rate
