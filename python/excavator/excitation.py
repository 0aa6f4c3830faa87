"""Excitation plans: desired joint angles for an identification test on the machine.

A plan excites one or more joints about a pose (the start of the configuration's levelling
pass unless given) with steps, a chirp or a PRBS, and holds the other joints at the pose. It
stays inside the configuration's joint limits and below a joint-rate limit: the rate at which the
pump's flow extends the cylinder at the pose (``pump_flow`` over the piston area, through the
linkage's ``dL/dq``), halved because one pump feeds every cylinder. Commands are ramped at that
rate rather than stepped, so a plan the machine can follow is also one it does follow.

:func:`replay` runs a plan on the simulator (open loop: the plan's angles are the commands) and
returns the log a machine would have written: the command held between stamps, the angle
measured with the simulator's sensor noise, optionally jittered stamps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import paper, sim, trajectory
from .config import Config, load
from .logs import Log

Array = NDArray[np.float64]

__all__ = ["Plan", "plan", "rate_limits", "replay"]

KINDS = ("steps", "chirp", "prbs")
#: The fraction of the pump-flow rate a plan may command (one pump, three cylinders).
RATE_FRACTION = 0.5


@dataclass(frozen=True)
class Plan:
    """Desired joint angles ``q`` (N, 3) rad at times ``t`` (s), uniform at ``rate`` Hz."""

    t: Array
    q: Array
    rate: float
    joints: tuple[str, ...]

    def commands(self) -> dict[str, Array]:
        return {j: self.q[:, i] for i, j in enumerate(paper.JOINTS)}


def rate_limits(config: Config | str, q: ArrayLike) -> Array:
    """Joint-rate limits (rad/s) at the pose ``q``: :data:`RATE_FRACTION` of the rate at which
    ``pump_flow`` extends each cylinder alone.

    Examples
    --------
    >>> from excavator import trajectory
    >>> q0 = trajectory.levelling("realistic", dt=1.0).q[0]
    >>> bool(np.all(rate_limits("realistic", q0) > 0))
    True
    """
    cfg = load(config)
    q = np.asarray(q, dtype=float)
    flow = cfg["hydraulics"]["pump_flow"]
    h = 1e-6
    limits = np.empty(3)
    for i, j in enumerate(paper.JOINTS):
        dq = np.zeros(3)
        dq[i] = h
        lengths = trajectory.cylinder_lengths(cfg, np.stack([q - dq, q + dq]))
        dl_dq = abs(lengths[1, i] - lengths[0, i]) / (2 * h)
        area = math.pi / 4 * cfg["cylinders"][j]["bore"] ** 2
        limits[i] = RATE_FRACTION * flow / area / dl_dq
    return limits


def _signal(kind: str, t: Array, duration: float, seed: int) -> Array:
    """A unit-amplitude excitation in [-1, 1]."""
    rng = np.random.default_rng(seed)
    if kind == "steps":
        # Up, back, down, back: steps both ways from the pose, each held for an eighth.
        levels = np.array([0.0, 1.0, 0.0, -1.0, 0.0, 0.5, 0.0, -0.5])
        return levels[np.minimum((8 * t / duration).astype(int), 7)]
    if kind == "chirp":
        f0, f1 = 0.05, 2.0
        return np.sin(2 * np.pi * (f0 * t + (f1 - f0) * t**2 / (2 * duration)))
    # PRBS: random levels +-1, each held for a random whole number of 0.25-1 s.
    levels, k = [], 0.0
    while k < duration:
        levels.append((k, rng.choice((-1.0, 1.0))))
        k += rng.uniform(0.25, 1.0)
    starts = np.array([s for s, _ in levels])
    values = np.array([v for _, v in levels])
    return values[np.searchsorted(starts, t, side="right") - 1]


def _rate_limited(x: Array, dt: float, limit: float) -> Array:
    out = np.empty_like(x)
    out[0] = x[0]
    step = limit * dt
    for k in range(1, x.size):
        out[k] = out[k - 1] + np.clip(x[k] - out[k - 1], -step, step)
    return out


def plan(
    config: Config | str,
    joints: tuple[str, ...] | str,
    kind: str,
    duration: float,
    *,
    amplitude_deg: float = 3.0,
    rate: float = 100.0,
    q0: ArrayLike | None = None,
    seed: int = 0,
) -> Plan:
    """An excitation plan for ``joints`` about the pose ``q0``.

    Parameters
    ----------
    config : Config or str
        Joint limits, cylinders and pump flow.
    joints : str or tuple of str
        The joints excited at once (independent signals); the rest are held.
    kind : {"steps", "chirp", "prbs"}
    duration : float
        Seconds (the plan starts and ends at the pose).
    amplitude_deg : float
        Peak deviation from the pose, degrees.
    rate : float
        Plan sample rate, Hz.

    Raises
    ------
    ValueError
        A plan that would leave the joint limits, with the joint and by how much.

    Examples
    --------
    >>> p = plan("realistic", "boom", "prbs", 20.0, amplitude_deg=2.0)
    >>> p.q.shape, round(float(np.degrees(np.ptp(p.q[:, 0]))), 3)
    ((2001, 3), 4.0)
    """
    cfg = load(config)
    if isinstance(joints, str):
        joints = tuple(j.strip() for j in joints.split(","))
    for j in joints:
        if j not in paper.JOINTS:
            raise ValueError(f"--joint: unknown joint {j!r}; allowed: {', '.join(paper.JOINTS)}")
    if kind not in KINDS:
        raise ValueError(f"--kind must be one of {', '.join(KINDS)}, got {kind!r}")
    for flag, value in (("--duration", duration), ("--rate", rate)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{flag} must be a positive number, got {value}")
    if not (math.isfinite(amplitude_deg) and amplitude_deg > 0):
        raise ValueError(f"--amplitude-deg must be a positive angle, got {amplitude_deg}")
    if q0 is None:
        q0 = trajectory.levelling(cfg, dt=cfg["levelling"]["duration"]).q[0]
    q0 = np.asarray(q0, dtype=float)
    dt = 1.0 / rate
    n = int(round(duration * rate)) + 1
    t = np.arange(n) * dt
    q = np.tile(q0, (n, 1))
    limits = rate_limits(cfg, q0)
    amplitude = math.radians(amplitude_deg)
    bounds = np.radians(np.array(list(cfg["joint_limits_deg"].values()), dtype=float))
    for i, j in enumerate(paper.JOINTS):
        if j not in joints:
            continue
        x = amplitude * _signal(kind, t, duration, seed + i)
        # At the pose at the start and back there at the end: a plan leaves the machine where it
        # found it.
        x[0] = 0.0
        x[-max(1, int(0.1 * n)) :] = 0.0
        q[:, i] = _rate_limited(q0[i] + x, dt, limits[i])
        low, high = bounds[i]
        if q[:, i].min() < low or q[:, i].max() > high:
            raise ValueError(
                f"{j}: the plan spans {np.degrees(q[:, i].min()):.2f} to "
                f"{np.degrees(q[:, i].max()):.2f} deg, outside the joint limits "
                f"[{np.degrees(low):.2f}, {np.degrees(high):.2f}] deg; lower --amplitude-deg"
            )
    return Plan(t=t, q=q, rate=rate, joints=tuple(joints))


def replay(
    config: Config | str,
    p: Plan,
    *,
    log_rate: float | None = None,
    jitter: float = 0.0,
    seed: int = 0,
) -> Log:
    """Run a plan on the simulator and return the log a machine would have written.

    The stamps are at ``log_rate`` Hz (default the plan's), each moved by up to ``jitter`` of a
    period (uniform) and rounded to the physics step; the command sent at a stamp is the plan's
    angle there, held until the next stamp; the measured angle is the simulator's noisy
    measurement at the stamp (before the command sent there acts).

    Examples
    --------
    >>> p = plan("paper", "bucket", "steps", 1.0, amplitude_deg=1.0, rate=200.0)
    >>> log = replay("paper", p, jitter=0.1)
    >>> log.joints
    ('bucket',)
    """
    cfg = load(config)
    dt = cfg["simulation"]["dt"]
    rate = p.rate if log_rate is None else float(log_rate)
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"log rate must be a positive number of Hz, got {rate}")
    if not 0.0 <= jitter < 0.5:
        raise ValueError(f"jitter must be in [0, 0.5) of a period, got {jitter}")
    rng = np.random.default_rng(seed)
    nominal = np.arange(p.t[0], p.t[-1], 1.0 / rate)
    moved = nominal + jitter / rate * rng.uniform(-1.0, 1.0, nominal.size)
    moved[0] = p.t[0]
    steps = np.unique(np.round((moved - p.t[0]) / dt).astype(np.int64))
    stamps = p.t[0] + steps * dt
    # The command at each stamp, held until the next: sample the plan at the stamps.
    held = np.column_stack([np.interp(stamps, p.t, p.q[:, i]) for i in range(3)])
    # The open-loop run commands the reference at every physics step: a reference that is the
    # held command, sampled at the physics step.
    fine = np.arange(steps[-1] + 1)
    ref_q = held[np.searchsorted(steps, fine, side="right") - 1]
    zeros = np.zeros_like(ref_q)
    ref = trajectory.Trajectory(
        t=p.t[0] + fine * dt, q=ref_q, qd=zeros, qdd=zeros, tip=np.zeros((fine.size, 2))
    )
    result = sim.run(cfg, ref, sim.feedforward(period=dt), seeds=(seed,))[0]
    measured = result.q_measured[steps]
    joints = [j for j in paper.JOINTS if j in p.joints]
    index = {j: i for i, j in enumerate(paper.JOINTS)}
    return Log(
        t=stamps,
        commands={j: held[:, index[j]] for j in joints},
        measured={j: measured[:, index[j]] for j in joints},
        source="<replay>",
    )
