"""The nonlinear backhoe (Rust, :mod:`excavator._core`), stepped from Python or run in closed
loop entirely in Rust.

:class:`Simulator` steps the plant: its input is the desired cylinder rod lengths (m), held for
``n`` physics steps, as in the paper. :func:`run` runs a whole manoeuvre under a controller
inside Rust (no Python per step, the GIL released), one run per seed in parallel; the same seed
gives bit-identical results whatever the thread count.

Controllers (``dict`` specifications built by the functions below): :func:`pid`,
:func:`feedforward`, :func:`continuous_lqg`, :func:`discrete_lqg`. Each outputs desired joint
angles (rad), which the plant turns into cylinder commands through its kinematics.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import make_dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .config import Config, load
from .trajectory import Trajectory

Array = NDArray[np.float64]

__all__ = [
    "RunResult",
    "Simulator",
    "continuous_lqg",
    "discrete_lqg",
    "feedforward",
    "lqi",
    "pid",
    "replay",
    "run",
]


def _seed(seed) -> int:
    if not isinstance(seed, numbers.Integral) or isinstance(seed, bool) or not 0 <= seed < 2**64:
        raise ValueError(f"seed must be an integer in [0, 2**64), got {seed!r}")
    return int(seed)


def _three(name: str, value: ArrayLike) -> list[float]:
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be 3 finite numbers (boom, stick, bucket), got {value!r}")
    return [float(v) for v in array]


#: Most physics steps one :meth:`Simulator.step` may take (``excavator_py``'s ``MAX_STEPS``).
MAX_STEPS: int = _core.MAX_STEPS


def _plant_attribute(name: str, doc: str) -> property:
    """A read-only attribute of :class:`Simulator`: the compiled plant's ``name``."""
    return property(lambda self: getattr(self._plant, name), doc=doc)


def _plant_method(name: str, doc: str):
    """A method of :class:`Simulator` without arguments: the compiled plant's ``name()``."""

    def method(self):
        return getattr(self._plant, name)()

    method.__name__ = method.__qualname__ = name
    method.__doc__ = doc
    return method


class Simulator:
    """The nonlinear backhoe: multibody arm, hydraulic cylinders, soil, noise.

    Parameters
    ----------
    config : Config or str
        A configuration or a preset name / TOML path (default ``"paper"``).
    seed : int
        Seed of the noise generators.
    passive : bool
        The cylinders exert no force and there is no soil: the free arm under gravity.

    Notes
    -----
    One simulator may be shared by threads: its calls take turns (a call waits, without the GIL,
    while another thread steps), so that each sees the plant between whole calls. A long
    :meth:`step` looks at Python's signals every few thousand physics steps: Ctrl-C or an alarm
    stops it there with the handler's exception (``KeyboardInterrupt``), the plant at that step.
    """

    def __init__(self, config: Config | str = "paper", *, seed: int = 0, passive: bool = False):
        self.config = load(config)
        self._plant = _core.Simulator(self.config._rust, _seed(seed), bool(passive))

    dt = _plant_attribute("dt", "Physics step (s).")
    t = _plant_attribute("t", "Simulated time (s).")
    q = _plant_attribute("q", "True joint angles (rad): boom (absolute), stick, bucket (relative).")
    qd = _plant_attribute("qd", "True joint rates (rad/s).")

    def reset(self, q: ArrayLike, qd: ArrayLike | None = None) -> None:
        """Put the arm at ``q`` (rad) with rates ``qd`` (default rest); the hydraulic pressures are
        initialised to hold that pose."""
        self._plant.reset(_three("q", q), None if qd is None else _three("qd", qd))

    def step(self, u: ArrayLike | None = None, n: int = 1) -> None:
        """Advance ``n`` physics steps with the desired cylinder lengths ``u`` (m) held (``None``
        keeps the last command)."""
        if not isinstance(n, numbers.Integral) or isinstance(n, bool) or not 1 <= n <= MAX_STEPS:
            raise ValueError(f"n must be a whole number of steps in [1, {MAX_STEPS}], got {n!r}")
        self._plant.step(None if u is None else _three("u", u), int(n))

    def set_joint_command(self, q_desired: ArrayLike) -> None:
        """Command the cylinder lengths that correspond to the desired joint angles (rad)."""
        self._plant.set_joint_command(_three("q_desired", q_desired))

    measure = _plant_method("measure", "Noisy joint angles (rad), from the seeded sensor noise.")
    tip = _plant_method("tip", "Tooth tip (x, z) in m.")
    cylinder_lengths = _plant_method("cylinder_lengths", "Cylinder pin-to-pin lengths (m).")
    pressures = _plant_method("pressures", "Chamber pressures (3, 2): (p_A, p_B) per cylinder, Pa.")
    rod_forces = _plant_method("rod_forces", "Cylinder forces along the rods (N).")
    soil_force = _plant_method("soil_force", "Soil force on the tooth tip (x, z) in N.")
    energy = _plant_method("energy", "Kinetic plus potential energy of the arm (J).")

    def inverse_kinematics(self, x: float, z: float, phi: float) -> Array:
        """Joint angles (rad) putting the tooth tip at (x, z) m with bucket angle ``phi`` (rad)."""
        return self._plant.inverse_kinematics(float(x), float(z), float(phi))

    def cylinder_lengths_of(self, q: ArrayLike) -> Array:
        """Cylinder lengths (m) at joint angles ``q`` (rad)."""
        return np.asarray(self._plant.lengths_of(_three("q", q)))

    def joint_angles_of(self, lengths: ArrayLike) -> Array:
        """Joint angles (rad) at cylinder lengths (m)."""
        return np.asarray(self._plant.angles_of(_three("lengths", lengths)))

    def to_urdf(self) -> str:
        """The arm as URDF (links with masses, centres of mass and inertias; revolute joints with
        limits), whose joint positions equal this simulator's joint angles.

        Tested loading in MuJoCo, Drake (weld ``base_link`` to the world) and pybullet (with
        ``useFixedBase=True`` and ``flags=pybullet.URDF_USE_INERTIA_FROM_FILE``: without that
        flag pybullet takes the inertias from the collision shapes, which this arm has none of).
        """
        return self._plant.to_urdf()


# --- controllers -------------------------------------------------------------------------------


#: The PID's default gains, from the core (``excavator_sim::controller::PID_DEFAULTS``).
PID_DEFAULTS: dict = _core.pid_defaults()


def pid(
    period: float | None = None,
    kp: ArrayLike | None = None,
    ki: ArrayLike | None = None,
    kd: ArrayLike | None = None,
    tau_d: float | None = None,
    models=None,
) -> dict:
    """Per-joint PID on the joint-angle error, output added to the reference angle (or to the
    model-inverse feedforward if ``models`` = three (m, b, c) tuples is given). A gain left out
    takes its default from :data:`PID_DEFAULTS` (``PID_DEFAULTS["rationale"]`` says why)."""
    d = PID_DEFAULTS
    return {
        "kind": "pid",
        "period": float(d["period"] if period is None else period),
        "kp": _three("kp", d["kp"] if kp is None else kp),
        "ki": _three("ki", d["ki"] if ki is None else ki),
        "kd": _three("kd", d["kd"] if kd is None else kd),
        "tau_d": float(d["tau_d"] if tau_d is None else tau_d),
        "models": None if models is None else [tuple(map(float, m)) for m in models],
    }


def lqi(models, tau, period: float, sensor_delay: float | None = None) -> dict:
    """The delay-aware discrete LQI (``lqi-discrete``, Rust ``excavator_sim::lqi``): one per
    joint, designed from ``models`` (three (m, b, c)), their dead times ``tau`` (s) and the
    configuration's ``[timing]`` and ``[lqi]`` at ``period`` s; integral action with clamping
    anti-windup, bumpless start, model feedforward one input delay ahead. ``sensor_delay`` (s)
    is the one the design assumes (default: the configuration's), so one design can be run on a
    plant whose delays differ from it."""
    return {
        "kind": "lqi",
        "sensor_delay": None if sensor_delay is None else float(sensor_delay),
        "period": float(period),
        "models": [tuple(map(float, m)) for m in models],
        "tau": _three("tau", tau),
    }


def feedforward(period: float = 1e-3, models=None) -> dict:
    """Open loop: the reference angle, or the model inverse ``m q'' + b q' + c q`` per joint."""
    return {
        "kind": "feedforward",
        "period": float(period),
        "models": None if models is None else [tuple(map(float, m)) for m in models],
    }


def continuous_lqg(A, B, C, K, L, period: float) -> dict:
    """The paper's continuous LQG (``lqg_core::ContinuousLqg``) advanced every ``period`` s:
    ``u = u_ff - K (x_hat - x_ref)`` with the exact ZOH step of its estimator."""
    arrays = {
        k: np.ascontiguousarray(v, dtype=float)
        for k, v in zip("abckl", (A, B, C, K, L), strict=True)
    }
    return {"kind": "continuous_lqg", "period": float(period), **arrays}


def discrete_lqg(Ad, Bd, C, K, M, period: float) -> dict:
    """The discrete LQG (``lqg_core::DiscreteLqg``): current-estimate Kalman filter with gain
    ``M`` and regulator ``K`` designed on the ZOH model ``(Ad, Bd)`` at ``period`` s."""
    arrays = {
        k: np.ascontiguousarray(v, dtype=float)
        for k, v in zip(("ad", "bd", "c", "k", "m"), (Ad, Bd, C, K, M), strict=True)
    }
    return {"kind": "discrete_lqg", "period": float(period), **arrays}


# --- closed-loop runs --------------------------------------------------------------------------


def _to_npz(self, path) -> None:
    """Write every field to a compressed ``.npz`` file."""
    np.savez_compressed(path, **{k: getattr(self, k) for k in self.__dataclass_fields__})


#: The recorded signals of a run as the core lists them: (name, columns (0: an (N,) series),
#: documentation).
SIGNALS: tuple[tuple[str, int, str], ...] = tuple(_core.signals())


def _run_result_doc() -> str:
    lines = [
        "The time series of one closed-loop run, one row per controller sample.",
        "",
        "Attributes",
        "----------",
        "seed : int",
        "    The run's seed.",
    ]
    for name, columns, doc in SIGNALS:
        shape = "(N,)" if columns == 0 else f"(N, {columns})"
        lines += [f"{name} : ndarray {shape}", f"    {doc.strip()}"]
    return "\n".join(lines)


# The fields follow the core's signal table, so a signal added in Rust appears here.
RunResult = make_dataclass(
    "RunResult",
    [("seed", int)] + [(name, Array) for name, _, _ in SIGNALS],
    frozen=True,
    namespace={"to_npz": _to_npz, "__doc__": _run_result_doc(), "__module__": __name__},
)


def run(
    config: Config | str,
    reference: Trajectory,
    controller: dict,
    *,
    seeds: Sequence[int] = (0,),
    q0: ArrayLike | None = None,
    passive: bool = False,
) -> list[RunResult]:
    """Run the manoeuvre ``reference`` under ``controller`` once per seed, in parallel in Rust.

    Raises :class:`excavator.SimulationError` (when and in which state) if a run diverges, and
    ``ValueError`` if the controller's period is not a whole number of physics steps
    (``simulation.dt``; :func:`excavator.study.at_controller_period` refines the step).
    """
    cfg = load(config)
    raw = _core.run_closed_loop(
        cfg._rust,
        reference.arrays(),
        controller,
        [_seed(s) for s in seeds],
        None if q0 is None else _three("q0", q0),
        bool(passive),
    )
    fields = RunResult.__dataclass_fields__
    return [RunResult(**{k: d[k] for k in fields}) for d in raw]


def replay(config: Config | str, plan, **options):
    """Run an excitation plan (:func:`excavator.excitation.plan`) open loop on the simulator and
    return the machine's log of it: see :func:`excavator.excitation.replay` (same options).

    Examples
    --------
    >>> from excavator import excitation
    >>> p = excitation.plan("paper", "stick", "steps", 0.5, amplitude_deg=1.0, rate=200.0)
    >>> replay("paper", p).joints
    ('stick',)
    """
    from .excitation import replay as run_plan

    return run_plan(config, plan, **options)
