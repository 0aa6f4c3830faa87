"""Identification of the paper's joint model ``1/(m s^2 + b s + c)`` from step responses: the
fit (:func:`fit_second_order`) and the step-test experiment on the nonlinear plant
(:func:`identify`).

The response of the model to the measured input is computed exactly at the sampling instants
(zero-order hold of the sampled input), and ``m, b, c`` are fitted by SciPy's nonlinear least
squares in logarithmic coordinates (they are positive and span four decades). Standard errors
come from the Gauss–Newton covariance ``s^2 (J'J)^-1`` at the optimum, ``s^2 = RSS / (N - 3)``.
The fit is MATLAB ``compare``'s (:func:`excavator.metrics.fit_percent`).

Absolute angles from any operating point are fitted as deviations from it: the input from the
one the joint rested under (``u[0]`` unless given), the output from its resting value (the mean
before the input moves); with ``initial="free"`` the equilibrium output, the initial deviation
from it and the initial rate are unknowns of the fit instead. A fit below
:data:`FIT_WARNING_PERCENT` warns.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize, signal

from . import lqg, paper, sim, trajectory
from .config import Config, load
from .design import joint_model
from .metrics import fit_percent, settling_time

Array = NDArray[np.float64]

#: A fit (MATLAB ``compare``'s, per cent) below this warns. 80 % leaves a fifth of the response's
#: spread unexplained, more than any joint of the shipped presets (the valve plant's boom, the
#: worst, fits at 88 %): below it a design on the model is not to be trusted without a look.
FIT_WARNING_PERCENT = 80.0


@dataclass(frozen=True, kw_only=True)
class ModelFit:
    """A joint model ``1/(m s^2 + b s + c)`` with dead time ``tau`` fitted to a response: the
    input ``u``, the measured ``y`` and the model's ``y_model`` at the times ``t``. Shared by the
    step-test fit (:class:`JointFit`) and the fit to a log (:class:`excavator.logfit.LogFit`)."""

    m: float
    b: float
    c: float
    #: Dead time (s): zero for a step test without the loop's delays (the model has none).
    tau: float = 0.0
    fit_percent: float
    t: Array = field(repr=False)
    u: Array = field(repr=False)
    y: Array = field(repr=False)
    y_model: Array = field(repr=False)
    #: The operating point: the input and the equilibrium output the deviations are taken from
    #: (rad), and the initial deviation from that equilibrium and initial rate (rad, rad/s).
    u_offset: float = 0.0
    y_offset: float = 0.0
    initial_state: tuple[float, float] = (0.0, 0.0)

    @property
    def natural_frequency(self) -> float:
        """omega_n = sqrt(c / m) in rad/s."""
        return float(np.sqrt(self.c / self.m))

    @property
    def damping_ratio(self) -> float:
        """zeta = b / (2 sqrt(m c))."""
        return float(self.b / (2.0 * np.sqrt(self.m * self.c)))

    def summary(self) -> dict[str, float]:
        """The model and its fit as JSON values; a kind of fit adds its own statistics."""
        return {
            "m": self.m,
            "b": self.b,
            "c": self.c,
            "tau": self.tau,
            "fit_percent": self.fit_percent,
            "natural_frequency_rad_s": self.natural_frequency,
            "damping_ratio": self.damping_ratio,
        }


@dataclass(frozen=True, kw_only=True)
class JointFit(ModelFit):
    """A step-test fit of the joint model with the standard errors of ``m``, ``b``, ``c``."""

    m_se: float
    b_se: float
    c_se: float

    def summary(self) -> dict[str, float]:
        return {**super().summary(), "m_se": self.m_se, "b_se": self.b_se, "c_se": self.c_se}


def simulate_joint_model(
    m: float,
    b: float,
    c: float,
    t: ArrayLike,
    u: ArrayLike,
    x0: tuple[float, float] = (0.0, 0.0),
) -> Array:
    """Response of ``1/(m s^2 + b s + c)`` to the input ``u`` held between samples (uniform
    sample times ``t``), from the initial angle and rate ``x0`` (rad, rad/s; default rest)."""
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    dt = _uniform_step(t)
    A, B, C = joint_model(m, b, c)
    Ad, Bd = lqg.c2d(A, B, dt)
    num, den = signal.ss2tf(Ad, Bd, C, np.zeros((1, 1)))
    y = signal.lfilter(num[0], den, u)
    if x0[0] != 0.0 or x0[1] != 0.0:
        # The free response C Ad^k x0 obeys the recursion of the denominator (Cayley-Hamilton);
        # an input of [y0, y1 + a1 y0, 0, ...] through 1/den starts it at y0 = C x0, y1 = C Ad x0.
        x = np.asarray(x0, dtype=float)
        y0, y1 = float((C @ x)[0]), float((C @ Ad @ x)[0])
        kick = np.zeros_like(u)
        kick[0] = y0
        if kick.size > 1:
            kick[1] = y1 + den[1] * y0
        y = y + signal.lfilter([1.0], den, kick)
    return y


def _uniform_step(t: Array) -> float:
    if t.ndim != 1 or t.size < 3:
        raise ValueError("t must be a 1-D array of at least 3 sample times")
    steps = np.diff(t)
    dt = float(steps.mean())
    if not (dt > 0 and np.allclose(steps, dt, rtol=1e-6, atol=0)):
        raise ValueError("t must be uniformly spaced and increasing")
    return dt


def _initial_guess(t: Array, u: Array, y: Array) -> tuple[float, float, float]:
    """c from the static gain, omega_n from the 63 % time of a critically damped response."""
    du = u[-1] - u[0] if u[-1] != u[0] else np.max(np.abs(u))
    dy = y[-1] - y[0] if y[-1] != y[0] else np.max(np.abs(y))
    c = abs(du / dy) if dy != 0 else 1.0
    start = np.argmax(np.abs(u - u[0]) > 0.5 * abs(du)) if du != 0 else 0
    reached = np.nonzero(np.abs(y - y[0]) >= 0.63 * abs(dy))[0]
    t63 = t[reached[0]] - t[start] if reached.size else (t[-1] - t[0]) / 3
    omega = 2.15 / max(t63, t[1] - t[0])
    m = c / omega**2
    return m, 2.0 * np.sqrt(m * c), c


def fit_second_order(
    t: ArrayLike,
    u: ArrayLike,
    y: ArrayLike,
    *,
    initial: str = "rest",
    u_rest: float | None = None,
) -> JointFit:
    """Fit ``1/(m s^2 + b s + c)`` to the response ``y`` of the input ``u``.

    Parameters
    ----------
    t : (N,) array_like
        Uniform sample times (s).
    u, y : (N,) array_like
        Input (desired joint angle) and output (actual joint angle), rad, absolute or as
        deviations: the fit is of the deviations from the operating point.
    initial : {"rest", "free"}
        ``"rest"`` (default): the joint rests at ``t[0]`` at the equilibrium of the input
        ``u_rest``, whose output is the mean of ``y`` before the input first moves (so the noise
        of one sample does not bias the fit). ``"free"``: that equilibrium output, the initial
        deviation from it and the initial rate are unknowns of the fit (a log that starts in
        motion).
    u_rest : float, optional
        The input the joint rested under before ``t[0]`` (rad; default ``u[0]``): give it when
        the input steps at the first sample.

    Returns
    -------
    JointFit
        ``y_model`` is in the units of ``y`` (offsets added back).

    Warns
    -----
    RuntimeWarning
        When the fit is below :data:`FIT_WARNING_PERCENT`.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(300) * 1e-3
    >>> u = 0.3 + np.where(t >= 0.01, np.radians(1.0), 0.0)
    >>> y = 0.3 + simulate_joint_model(1e-4, 0.02, 1.0, t, u - 0.3)
    >>> f = fit_second_order(t, u, y)
    >>> round(f.m / 1e-4, 6), round(f.b / 0.02, 6), round(f.c, 6)
    (1.0, 1.0, 1.0)
    """
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if not (t.shape == u.shape == y.shape):
        raise ValueError(f"t, u and y must have one shape, got {t.shape}, {u.shape}, {y.shape}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ValueError("u and y must be finite")
    if initial not in ("rest", "free"):
        raise ValueError(f"initial must be 'rest' or 'free', got {initial!r}")
    _uniform_step(t)
    u_offset = float(u[0]) if u_rest is None else float(u_rest)
    if not np.isfinite(u_offset):
        raise ValueError(f"u_rest must be finite, got {u_rest!r}")
    du = u - u_offset
    if not np.any(du != 0.0):
        raise ValueError("u never moves from its resting value: nothing to identify")
    # The resting output: the mean of the samples before the input first moves (noise averages
    # out), the first sample if it moves at once.
    moved = int(np.argmax(du != 0.0))
    y_first = float(np.mean(y[: max(moved, 1)]))
    dy = y - y_first
    free = initial == "free"

    def parts(p: Array) -> tuple[float, float, float, float, tuple[float, float]]:
        m, b, c = np.exp(p[:3])
        if not free:
            return m, b, c, 0.0, (0.0, 0.0)
        return m, b, c, float(p[3]), (float(p[4]), float(p[5]))

    # Where the search wanders to parameters whose model cannot be evaluated (exp under- or
    # overflows), a large constant residual turns it back instead of aborting the fit.
    wall = np.full(y.size, 1e6 * (1.0 + float(np.max(np.abs(dy)))))

    def residual(p: Array) -> Array:
        m, b, c, offset, x0 = parts(p)
        try:
            r = offset + simulate_joint_model(m, b, c, t, du, x0) - dy
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            return wall
        return r if np.all(np.isfinite(r)) else wall

    x0 = np.log(_initial_guess(t, du, dy))
    if free:
        x0 = np.concatenate([x0, np.zeros(3)])
    result = optimize.least_squares(residual, x0, method="lm", xtol=1e-12, ftol=1e-12)
    m, b, c, offset, state = parts(result.x)
    y_model = y + result.fun
    dof = max(y.size - result.x.size, 1)
    s2 = float(result.fun @ result.fun) / dof
    jtj = result.jac.T @ result.jac
    try:
        cov = s2 * np.linalg.inv(jtj)
        se = np.exp(result.x[:3]) * np.sqrt(np.maximum(np.diag(cov)[:3], 0.0))
    except np.linalg.LinAlgError:
        se = np.full(3, np.inf)
    fit = fit_percent(y, y_model)
    if fit < FIT_WARNING_PERCENT:
        warnings.warn(
            f"fit_second_order: the model explains the response poorly (fit {fit:.1f} % < "
            f"{FIT_WARNING_PERCENT:.0f} %); check the data (units, alignment of u and y, a start "
            "in motion: initial='free')",
            RuntimeWarning,
            stacklevel=2,
        )
    return JointFit(
        m=float(m),
        b=float(b),
        c=float(c),
        m_se=float(se[0]),
        b_se=float(se[1]),
        c_se=float(se[2]),
        fit_percent=fit,
        t=t,
        u=u,
        y=y,
        y_model=y_model,
        u_offset=u_offset,
        y_offset=y_first + offset,
        initial_state=state,
    )


def fit_log(source, **options):
    """Fit ``1/(m s^2 + b s + c)`` with dead time to each joint of a machine's log: see
    :func:`excavator.logfit.fit_log` (same arguments).

    Examples
    --------
    >>> t = np.arange(1000) * 0.01
    >>> u = 0.3 + 0.02 * np.sign(np.sin(1.3 * t) + np.sin(5.1 * t))
    >>> from excavator.logsim import simulate_at_stamps
    >>> y = 0.3 + simulate_at_stamps(2e-3, 0.08, 1.0, t, u - 0.3, tau=0.02)
    >>> round(fit_log({"t": t, "boom_cmd": u, "boom": y})["boom"].tau, 4)
    0.02
    """
    from .logfit import fit_log as fit

    return fit(source, **options)


def fit_log_coupled(source, **options):
    """A coupled discrete state-space model of a log's joints by subspace identification
    (PO-MOESP), compared with the per-joint models of :func:`fit_log` on the held-out part: see
    :func:`excavator.logcoupled.fit_log_coupled` (same arguments).

    See Also
    --------
    fit_log : The per-joint models.
    excavator.subspace.moesp : The subspace method on uniform data.

    Examples
    --------
    >>> t = np.arange(2000) * 0.01
    >>> from excavator.logsim import simulate_at_stamps
    >>> log = {"t": t}
    >>> for j, m, phase in (("boom", 2e-3, 0.0), ("stick", 1e-3, 1.0)):
    ...     u = 0.3 + 0.05 * np.sign(np.sin(1.7 * t + phase) + np.sin(5.3 * t))
    ...     log[j + "_cmd"], log[j] = u, 0.3 + simulate_at_stamps(m, 0.08, 1.0, t, u - 0.3)
    >>> fit = fit_log_coupled(log)
    >>> fit.order, round(fit.validation_fit_percent["boom"], 6)
    (4, 100.0)
    """
    from .logcoupled import fit_log_coupled as fit

    return fit(source, **options)


# --- the step-test experiment on the plant -----------------------------------------------------


def ideal_conditions(cfg: Config) -> Config:
    """The configuration without noise and without soil, as for a step test on the simulator."""
    return cfg.replace({"noise": {"enabled": False}, "soil": {"model": "none"}})


#: Identification window when ``identify(duration=None)``: at least ``IDENTIFY_MIN_WINDOW`` s, then
#: extended in ``IDENTIFY_CHUNK`` s pieces until the response has stayed within
#: ``IDENTIFY_SETTLE_BAND`` of the step around its final value for as long as it took to get there,
#: at most ``IDENTIFY_MAX_WINDOW`` s. The band is an identification tolerance, not a control
#: spec's 2 %: the LQG's feedforward inverts the fitted static gain, so the window must hold the
#: final value to about 0.1 %. On the valve plant a 2 % band stopped the boom at 0.9 s with a
#: static gain of 0.962 (levelling errors 3.0 / 2.4 cm); 0.1 % takes 3.5 s and 0.981
#: (docs/results.md).
IDENTIFY_MIN_WINDOW = 0.3
IDENTIFY_CHUNK = 0.1
IDENTIFY_MAX_WINDOW = 5.0
IDENTIFY_SETTLE_BAND = 0.001


def timing_is_ideal(cfg: Config) -> bool:
    """No delay and no encoder in ``[timing]``: the loop of the paper."""
    t = cfg["timing"]
    return t["sensor_delay"] == 0 and t["actuator_delay"] == 0 and t["encoder_resolution"] == 0


#: Step tests through the loop's timing: the desired angle alternates between the start pose and
#: the step every ``TIMED_HOLD`` s for ``TIMED_WINDOW`` s. A single step does not do: the fit at
#: the stamps (:func:`excavator.logfit.fit_joint`) takes the initial state and the output offset
#: as unknowns, and from one step from rest they trade off with the static gain (on the valve
#: boom it returned a gain of -10); four steps up and four down pin it (gains 0.99-1.04).
TIMED_HOLD = 1.0
TIMED_WINDOW = 8.0


def _identify_timed(cfg: Config, q0, step, duration, settle, on_joint):
    """Step tests (alternating, :data:`TIMED_HOLD`) as the machine's controller runs them: the
    command changes at the controller's samples (``timing.controller_rate_hz``) and reaches the
    valves ``actuator_delay`` later, the angle is read through the encoder and arrives
    ``sensor_delay`` late; the model fitted at those stamps is ``e^{-s tau} / (m s^2 + b s +
    c)`` (:func:`excavator.logfit.fit_joint`), so tau holds the loop's delays and the valve's own
    lag."""
    from .logfit import fit_joint

    period = 1.0 / cfg["timing"]["controller_rate_hz"]
    cfg = sim_at_period(cfg, period)
    window = TIMED_WINDOW if duration is None else duration
    t = np.arange(int(round(window / period)) + 1) * period
    on = (t >= settle) & (np.floor((t - settle) / TIMED_HOLD + 1e-9) % 2 == 0)
    fits = {}
    for i, joint in enumerate(paper.JOINTS):
        q = np.tile(q0, (len(t), 1))
        q[on, i] += step
        zeros = np.zeros_like(q)
        ref = trajectory.Trajectory(t, q, zeros, zeros, np.zeros((len(t), 2)))
        run = sim.run(cfg, ref, sim.feedforward(period=period), seeds=[0], q0=q0)[0]
        fits[joint] = fit_joint(run.t, run.u[:, i], run.q_measured[:, i], name=joint)
        if on_joint is not None:
            on_joint(joint)
    return fits


def sim_at_period(cfg: Config, period: float) -> Config:
    """``cfg`` with ``simulation.dt`` refined, if needed, to ``period / k`` (the smallest integer
    ``k`` that does not lengthen the step), so a controller of that period holds its output for a
    whole number of physics steps."""
    dt = cfg["simulation"]["dt"]
    k = max(1, math.ceil(period / dt - 1e-9))
    refined = period / k
    if abs(refined - dt) <= 1e-12 * dt:
        return cfg
    return cfg.replace({"simulation": {"dt": refined}})


def _settled(t: np.ndarray, y: np.ndarray, t_step: float, band: float) -> bool:
    """Within the band for at least as long as it took to get into it."""
    return t[-1] - t_step >= 2.0 * settling_time(t, y, t_step, band)


def identify(
    config: Config | str = "paper",
    *,
    step_deg: float = 1.0,
    duration: float | None = None,
    settle: float = 0.01,
    on_joint: Callable[[str], None] | None = None,
) -> dict[str, JointFit]:
    """Step-test identification of ``1/(m s^2 + b s + c)`` per joint on the nonlinear plant.

    From the start pose of the levelling pass, at rest and held, the desired angle of one joint
    steps by ``step_deg`` after ``settle`` s while the others are held; the actual angle is
    sampled at the physics step for ``duration`` s. Noise and soil are switched off.

    ``duration=None`` (default) lets each joint's response choose its window: at least 0.3 s,
    then longer until the angle has stayed within 0.1 % of the step around its final value for
    as long as it took to get there (at most 5 s; a joint that has not settled by then warns).
    The idealised servo (Table 1's 94-100 rad/s joints settle in about 0.05 s) keeps 0.3 s; on
    the valve hydraulics the boom takes 3.5 s, the stick 0.9 s and the bucket 1.6 s (slow modes
    of the pressure feedback's high-pass and the leakage): in 0.3 s the boom is still rising and
    the fit returned a static gain of 0.65 for it, with 3.5 s 0.981. ``JointFit.t`` holds the
    window used.
    """
    if not (math.isfinite(step_deg) and step_deg != 0.0):
        raise ValueError(f"step_deg must be a finite non-zero angle in degrees, got {step_deg!r}")
    if not (math.isfinite(settle) and settle >= 0.0):
        raise ValueError(f"settle must be a finite time >= 0 in s, got {settle!r}")
    if duration is not None and not (math.isfinite(duration) and duration > settle):
        raise ValueError(f"duration must be a finite time (s) above settle, got {duration!r}")
    cfg = ideal_conditions(load(config))
    q0 = trajectory.levelling(cfg, dt=cfg["levelling"]["duration"] / 10).q[0]
    step = np.radians(step_deg)
    if not timing_is_ideal(cfg):
        return _identify_timed(cfg, q0, step, duration, settle, on_joint)
    fits: dict[str, JointFit] = {}
    for i, joint in enumerate(paper.JOINTS):
        plant = sim.Simulator(cfg, seed=0)
        plant.reset(q0)
        plant.set_joint_command(q0)
        dt = plant.dt
        fixed = duration is not None
        n = int(round((duration if fixed else IDENTIFY_MIN_WINDOW) / dt))
        chunk = max(1, int(round(IDENTIFY_CHUNK / dt)))
        limit = int(round(IDENTIFY_MAX_WINDOW / dt))
        band = IDENTIFY_SETTLE_BAND * abs(step)
        y: list[float] = []
        command = q0.copy()
        while True:
            for k in range(len(y), n):
                y.append(plant.q[i] - q0[i])
                if k * dt >= settle and command[i] == q0[i]:
                    command[i] = q0[i] + step
                    plant.set_joint_command(command)
                plant.step()
            t = np.arange(n) * dt
            if fixed or _settled(t, np.asarray(y), settle, band):
                break
            if n >= limit:
                warnings.warn(
                    f"identify: {joint} has not settled within {IDENTIFY_MAX_WINDOW} s "
                    f"(band {IDENTIFY_SETTLE_BAND:.1%} of the step); fitted on {n * dt:.2f} s",
                    RuntimeWarning,
                    stacklevel=2,
                )
                break
            n = min(n + chunk, limit)
        u = np.where(t >= settle, step, 0.0)
        # y[k] is the angle at t[k]; u[k] is held over [t[k], t[k+1]]: the ZOH model's alignment.
        fits[joint] = fit_second_order(t, u, np.asarray(y))
        if on_joint is not None:
            on_joint(joint)
    return fits
