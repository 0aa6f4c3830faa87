"""Reference trajectories: the paper's levelling pass.

The tooth tip moves along the grade line ``z = grade_z`` from ``x_start`` to ``x_end`` with the
bucket angle ``phi`` held, on a quintic (minimum-jerk) time law from rest to rest; the inverse
kinematics (Rust, :mod:`excavator._core`) gives joint angles, rates (by the tip Jacobian) and
accelerations, and the cylinder lengths. A path that leaves the workspace or the joint limits
raises ``ValueError`` saying where.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import _core
from .config import Config, load

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Trajectory:
    """A joint-space reference sampled at ``t`` (s): ``q``, ``qd``, ``qdd`` are (N, 3) in rad,
    rad/s, rad/s^2 (boom, stick, bucket); ``tip`` is the (N, 2) tooth tip (x, z) in m."""

    t: Array
    q: Array
    qd: Array
    qdd: Array
    tip: Array

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    def arrays(self) -> tuple[Array, Array, Array, Array]:
        """``(t, q, qd, qdd)`` as contiguous float64 arrays: the closed-loop bindings' reference."""
        arrays = (self.t, self.q, self.qd, self.qdd)
        return tuple(np.ascontiguousarray(a, dtype=float) for a in arrays)


def levelling(config: Config | str = "paper", dt: float = 1e-3) -> Trajectory:
    """The levelling pass of the configuration's ``[levelling]`` section, sampled every ``dt`` s."""
    cfg = load(config)
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt}")
    t, q, qd, qdd = _core.levelling_reference(cfg._rust, float(dt))
    tip, _ = _core.path_points(cfg._rust, q, lengths=False)
    return Trajectory(t=t, q=q, qd=qd, qdd=qdd, tip=tip)


def cylinder_lengths(config: Config | str, q: Array) -> Array:
    """Cylinder pin-to-pin lengths (N, 3) in m for joint angles (N, 3) in rad."""
    _, lengths = _core.path_points(load(config)._rust, np.ascontiguousarray(q, dtype=float))
    return lengths


def arm_pose(config: Config | str, q) -> dict:
    """Every point of the arm at joint angles ``q`` (rad): boom foot ``o``, stick pin ``a``,
    bucket pin ``l``, ``tip``, rocker pivot ``j``, link pin ``k`` as (x, z) in m,
    ``cylinder_pins`` (three (base, rod) pairs; the bucket's is G-H), ``phi`` and
    ``cylinder_lengths``."""
    cfg = load(config)
    return _core.arm_pose(cfg._rust, [float(v) for v in q])
