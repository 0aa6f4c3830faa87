"""The inner rod-position loops of the valve hydraulics, measured on the nonlinear plant.

A rod-length step of one cylinder at a held pose (the other two hold theirs, no soil, no noise)
gives the loop's step response; from it come the usual figures of a closed position loop:

- ``bandwidth``: the -3 dB bandwidth, the first frequency where ``|H(jw)| < 1/sqrt(2)``. ``H`` is
  computed from the step response itself, ``H(jw) = 1 + jw * integral (y(t) - 1) exp(-jwt) dt``
  with ``y`` normalised by its final value (exact for a linear loop that has settled; a direct
  sine test agrees, ``tests/test_rod_loops.py``). For a first-order loop it is the pole, for a
  second-order loop with damping 0.7 it is the natural frequency.
- ``omega_t63 = 1 / t63``: the reciprocal of the time to 63 % of the final value; equals the
  bandwidth for a first-order loop only (a second-order loop with damping 0.7 gives 0.57 omega_n).
- ``overshoot``, ``peak`` (largest ``|H|``, the resonance) and the final value (the loop's static
  accuracy, which Coulomb friction limits for small steps).
- ``omega_n``, ``zeta``: a second-order model ``c / (m s^2 + b s + c)`` fitted to the response
  (:func:`excavator.identification.fit_second_order`) with its fit in per cent.

Small steps (1 mm) measure the small-signal loop; larger ones include the spool's saturation and the
pump's flow limit, so they are slower — part of the load-dependent response issue 3 asks for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import config as _config
from . import sim, trajectory
from .identification import fit_second_order
from .metrics import final_value

Array = NDArray[np.float64]

_SAMPLE = 1e-3  # s, the response is recorded at 1 kHz
_SETTLE = 0.2  # s held before the step, so the pressures start at rest


@dataclass(frozen=True)
class RodLoop:
    """Figures of one rod-position step response (rad/s, fractions of the step)."""

    cylinder: int
    step: float
    bandwidth: float
    omega_t63: float
    overshoot: float
    peak: float
    final: float
    omega_n: float
    zeta: float
    fit_percent: float


def step_response(
    cfg: _config.Config | str,
    cylinder: int,
    step: float,
    q: ArrayLike | None = None,
    duration: float = 1.5,
) -> tuple[Array, Array]:
    """Rod-length step of ``cylinder`` (0 boom, 1 stick, 2 bucket) by ``step`` metres from the pose
    ``q`` (rad; default the levelling start), soil and noise off: the command holds the lengths of
    the reset pose for 0.2 s, then that cylinder's steps by ``step``. Returns ``(t, y)``: time
    since the step (s) and the rod displacement since the step divided by ``step``."""
    if cylinder not in (0, 1, 2):
        raise ValueError(f"cylinder must be 0, 1 or 2, got {cylinder!r}")
    if not np.isfinite(step) or step == 0.0:
        raise ValueError(f"step must be a finite non-zero length in m, got {step!r}")
    if not np.isfinite(duration) or duration <= 0.2:
        raise ValueError(f"duration must be a finite time above 0.2 s, got {duration!r}")
    if isinstance(cfg, str):
        cfg = _config.load(cfg)
    cfg = cfg.replace({"noise": {"enabled": False}, "soil": {"model": "none"}})
    if q is None:
        q = trajectory.levelling(cfg, dt=1.0).q[0]
    s = sim.Simulator(cfg)
    s.reset(q)
    chunk = round(_SAMPLE / s.dt)
    if chunk < 1 or abs(chunk * s.dt - _SAMPLE) > 1e-9 * _SAMPLE:
        raise ValueError(f"simulation.dt = {s.dt} s must divide the 1 ms sampling of the response")
    # The command steps from the lengths held at the reset; the rod is measured from where it
    # settled, which is below them by the loop's static error under load and leakage (about 0.1 mm
    # on the boom). Stepping from the settled rod instead would count that error against the step.
    u = np.array(s.cylinder_lengths())
    s.step(u, n=round(_SETTLE / s.dt))
    y0 = np.array(s.cylinder_lengths())
    u[cylinder] += step
    n = round(duration / _SAMPLE)
    y = np.empty(n)
    for k in range(n):
        s.step(u, n=chunk)
        y[k] = (s.cylinder_lengths()[cylinder] - y0[cylinder]) / step
    return np.arange(1, n + 1) * _SAMPLE, y


def frequency_response(t: ArrayLike, y: ArrayLike, w: ArrayLike) -> NDArray[np.complex128]:
    """``H(jw)`` of a loop from its unit step response ``y(t)`` sampled uniformly from ``t[0] = dt``
    (``y(0) = 0``), normalised by the mean of its last 10 % (the final value)."""
    t, y, w = (np.asarray(a, dtype=float) for a in (t, y, w))
    dt = t[1] - t[0]
    err = np.concatenate([[-1.0], y / final_value(y) - 1.0])
    tt = np.concatenate([[0.0], t])
    # trapezoidal rule on the sampled error
    weights = np.full(len(tt), dt)
    weights[[0, -1]] = dt / 2
    return 1.0 + 1j * w * (np.exp(-1j * np.outer(w, tt)) @ (err * weights))


def measure(
    cfg: _config.Config | str,
    cylinder: int,
    step: float,
    q: ArrayLike | None = None,
    duration: float = 1.5,
) -> RodLoop:
    """All figures of one step (see the module docstring)."""
    t, y = step_response(cfg, cylinder, step, q, duration)
    final = final_value(y)
    w = np.linspace(0.25, 300.0, 1200)
    mag = np.abs(frequency_response(t, y, w))
    below = np.nonzero(mag < 1.0 / np.sqrt(2.0))[0]
    if len(below) == 0:
        bandwidth = float("inf")
    else:
        k = below[0]
        # linear interpolation of the crossing between the two grid points around it
        m0, m1 = mag[k - 1], mag[k]
        bandwidth = float(w[k - 1] + (w[k] - w[k - 1]) * (m0 - 1 / np.sqrt(2)) / (m0 - m1))
    t63 = t[np.argmax(y >= 0.632 * final)]
    t0, y0 = np.concatenate([[0.0], t]), np.concatenate([[0.0], y])
    fit = fit_second_order(t0, np.ones(len(t0)), y0)
    return RodLoop(
        cylinder=cylinder,
        step=step,
        bandwidth=bandwidth,
        omega_t63=float(1.0 / t63),
        overshoot=float(max(0.0, y.max() / final - 1.0)),
        peak=float(mag.max()),
        final=final,
        omega_n=float(np.sqrt(fit.c / fit.m)),
        zeta=float(fit.b / (2.0 * np.sqrt(fit.m * fit.c))),
        fit_percent=fit.fit_percent,
    )
