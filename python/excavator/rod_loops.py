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
pump's flow limit, so they are slower — the load-dependent part of the response.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import config as _config
from . import sim, trajectory
from .errors import SimulationError
from .identification import fit_second_order
from .metrics import final_value

Array = NDArray[np.float64]

_SAMPLE = 1e-3  # s, the response is recorded at 1 kHz
_SETTLE = 0.2  # s held before the step, so the pressures start at rest
_DURATION = 1.5  # s recorded after the step by default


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
    duration: float = _DURATION,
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
    cfg: _config.Config | str, cylinder: int, step: float, q: ArrayLike | None = None, **options
) -> RodLoop:
    """All figures of one step (see the module docstring), of the response
    :func:`step_response` gives for the same arguments (``options``: its ``duration``)."""
    t, y = step_response(cfg, cylinder, step, q, **options)
    return _figures(cylinder, step, t, y, fit=True)


def _figures(cylinder: int, step: float, t: Array, y: Array, *, fit: bool) -> RodLoop:
    """The figures of a normalised step response; ``fit=False`` leaves out the second-order fit
    (``omega_n``, ``zeta``, ``fit_percent`` NaN), the slow part, for a tuner's inner loop."""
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
    omega_n = zeta = fit_pct = float("nan")
    if fit:
        t0, y0 = np.concatenate([[0.0], t]), np.concatenate([[0.0], y])
        f = fit_second_order(t0, np.ones(len(t0)), y0, u_rest=0.0)
        omega_n = float(np.sqrt(f.c / f.m))
        zeta = float(f.b / (2.0 * np.sqrt(f.m * f.c)))
        fit_pct = f.fit_percent
    return RodLoop(
        cylinder=cylinder,
        step=step,
        bandwidth=bandwidth,
        omega_t63=float(1.0 / t63),
        overshoot=float(max(0.0, y.max() / final - 1.0)),
        peak=float(mag.max()),
        final=final,
        omega_n=omega_n,
        zeta=zeta,
        fit_percent=fit_pct,
    )


def pass_poses(cfg: _config.Config | str, fractions: Sequence[float] = (0.0, 0.5, 1.0)) -> Array:
    """Joint angles (rad) at the given fractions of the levelling pass, one row per fraction."""
    cfg = _config.load(cfg)
    path = trajectory.levelling(cfg.replace({"noise": {"enabled": False}}), dt=0.01).q
    return np.array([path[round(f * (len(path) - 1))] for f in fractions])


# --- tuning ------------------------------------------------------------------------------------

#: The valve keys a tuning sets, per cylinder, and the floor of each in the log-space search.
GAINS = ("kp", "velocity_feedback", "pressure_feedback")
_FLOORS = (1.0, 1e-3, 1e-10)


@dataclass(frozen=True)
class Tuning:
    """Gains found by :func:`tune` for one cylinder, and its loops measured at them: one per pose
    (rad, rows of ``poses``) and step, steps varying fastest."""

    cylinder: int
    kp: float
    velocity_feedback: float
    pressure_feedback: float
    loops: tuple[RodLoop, ...]
    evaluations: int
    poses: Array = field(repr=False)

    @property
    def bandwidth(self) -> float:
        """The smallest -3 dB bandwidth over the tuned poses and steps (rad/s)."""
        return min(r.bandwidth for r in self.loops)

    def overrides(self, cfg: _config.Config | str) -> dict:
        """``Config.replace`` overrides that put these gains into ``cfg``'s valve section."""
        gains = [getattr(self, key) for key in GAINS]
        return _gain_overrides(_config.load(cfg), self.cylinder, gains)


def _gain_overrides(cfg: _config.Config, cylinder: int, gains: Sequence[float]) -> dict:
    """Overrides setting ``cylinder``'s entries of the ``GAINS`` keys to ``gains``."""
    valve = cfg["hydraulics"]["valve"]
    out = {}
    for key, gain in zip(GAINS, gains, strict=True):
        values = list(valve[key])
        values[cylinder] = float(gain)
        out[key] = values
    return {"hydraulics": {"valve": out}}


def _gains(cfg: _config.Config, cylinder: int) -> np.ndarray:
    valve = cfg["hydraulics"]["valve"]
    return np.array([max(valve[k][cylinder], f) for k, f in zip(GAINS, _FLOORS, strict=True)])


def tune(
    cfg: _config.Config | str,
    cylinder: int,
    *,
    poses: ArrayLike | None = None,
    steps: Sequence[float] = (1e-3, -1e-3),
    max_bandwidth: float = 30.0,
    max_overshoot: float = 0.08,
    max_peak: float = 1.05,
    max_final_error: float = 0.03,
    max_evaluations: int = 80,
    duration: float = _DURATION,
    progress: Callable[[int], None] | None = None,
) -> Tuning:
    """Tune one cylinder's rod-position loop (``kp`` [1/m], ``velocity_feedback`` [s/m],
    ``pressure_feedback`` [1/Pa]) on the nonlinear plant.

    Nelder-Mead (SciPy) in the logarithms of the three gains, from the configuration's own,
    maximises the smallest -3 dB bandwidth over ``poses`` (rad, one row per pose; default the
    start, middle and end of the levelling pass) and rod steps ``steps`` (m), each capped at
    ``max_bandwidth``, so that the search does not trade damping for speed beyond the target.
    A loop faster than ``max_bandwidth``, or whose overshoot, resonance peak ``|H|`` or
    final-value error exceeds its bound, is penalised in proportion to the excess; a run that
    diverges is rejected. The figures of the result are measured again with the second-order
    fit. The ``realistic`` preset's boom gains came from a search of this kind
    (docs/results.md); ``excavator tune-rod-loop`` runs it. ``progress`` is called with the
    number of plant evaluations so far after each one (at most ``max_evaluations``, then once
    more for the final measurement).
    """
    from scipy.optimize import minimize

    base = _config.load(cfg)
    if base["hydraulics"]["model"] != "valve":
        raise ValueError("tune needs the valve hydraulics (hydraulics.model = 'valve')")
    if cylinder not in (0, 1, 2):
        raise ValueError(f"cylinder must be 0, 1 or 2, got {cylinder!r}")
    if not (np.isfinite(max_bandwidth) and max_bandwidth > 0):
        raise ValueError(f"max_bandwidth must be a positive frequency (rad/s), got {max_bandwidth}")
    if not isinstance(max_evaluations, int) or max_evaluations < 1:
        raise ValueError(f"max_evaluations must be a positive integer, got {max_evaluations!r}")
    q_all = pass_poses(base) if poses is None else np.atleast_2d(np.asarray(poses, dtype=float))
    if q_all.ndim != 2 or q_all.shape[1] != 3:
        raise ValueError(f"poses must have shape (n, 3) in rad, got {q_all.shape}")
    steps = tuple(float(s) for s in steps)
    evaluations = 0

    def candidate(x: np.ndarray) -> _config.Config:
        return base.replace(_gain_overrides(base, cylinder, np.exp(x)))

    def loops_at(c: _config.Config, fit: bool) -> list[RodLoop]:
        out = []
        for q in q_all:
            for step in steps:
                t, y = step_response(c, cylinder, step, q, duration)
                out.append(_figures(cylinder, step, t, y, fit=fit))
        return out

    def cost(x: np.ndarray) -> float:
        nonlocal evaluations
        evaluations += 1
        try:
            loops = loops_at(candidate(x), fit=False)
        except (SimulationError, ValueError):
            return 1e3
        finally:
            if progress is not None:
                progress(evaluations)
        worst = min(min(r.bandwidth, max_bandwidth) for r in loops)
        penalty = sum(
            max(0.0, r.bandwidth - max_bandwidth) / max_bandwidth
            + max(0.0, r.overshoot - max_overshoot) / max_overshoot
            + max(0.0, r.peak - max_peak) / (max_peak - 1.0 + 1e-3)
            + max(0.0, abs(r.final - 1.0) - max_final_error) / max_final_error
            for r in loops
        )
        if not np.isfinite(worst):
            return 1e3
        return -worst + max_bandwidth * penalty

    x0 = np.log(_gains(base, cylinder))
    simplex = np.vstack([x0] + [x0 + np.log(1.5) * np.eye(3)[k] for k in range(3)])
    res = minimize(
        cost,
        x0,
        method="Nelder-Mead",
        options={"maxfev": max_evaluations, "initial_simplex": simplex, "xatol": 1e-3},
    )
    # x0 is a vertex of the first simplex and Nelder-Mead keeps its best vertex: res.x is never
    # worse than the start.
    kp, velocity_feedback, pressure_feedback = map(float, np.exp(res.x))
    return Tuning(
        cylinder,
        kp,
        velocity_feedback,
        pressure_feedback,
        loops=tuple(loops_at(candidate(res.x), fit=True)),
        evaluations=evaluations,
        poses=q_all,
    )
