"""Identification of ``1/(m s^2 + b s + c)`` with dead time from a machine's log.

Output error on whatever excitation the log holds, simulated exactly at the log's stamps
(:mod:`excavator.logsim`). For given ``a0 = c/m``, ``a1 = b/m`` and delay ``tau`` the model is
linear in the rest (the static gain ``1/c``, the output offset, the initial angle and rate), so
those are solved by linear least squares inside the residual (variable projection) and the
nonlinear search runs over ``(log a0, log a1)`` and ``tau`` only. ``delay="auto"`` profiles the
cost over ``tau`` on a grid of the median sample period, warm-started from one grid point to the
next, then refines ``tau`` continuously. Standard errors are the Gauss-Newton
``s^2 (J'J)^-1`` of the full parameter vector (log m, log b, log c, tau, offset, initial angle
and rate) at the optimum, ``s^2 = RSS / (N - p)``; the fit on the held-out final part of the log
is of the model's simulation carried from the log's start (no re-estimation on that part).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from .identification import FIT_WARNING_PERCENT, ModelFit
from .logs import Log, LogError, read_log
from .logsim import response_basis, simulate_at_stamps
from .metrics import fit_percent

Array = NDArray[np.float64]

__all__ = ["LogFit", "fit_log", "fit_joint"]

#: A relative standard error of m, b or c above this warns that the log does not excite the
#: joint enough to determine that parameter (10 %: a design on it would be a guess).
WEAK_RELATIVE_SE = 0.10
#: The longest dead time ``delay="auto"`` searches (s), unless given.
DEFAULT_MAX_DELAY = 0.2
#: At most this many delays on the profile's grid before the continuous refinement.
DELAY_GRID_POINTS = 20
#: The fitting part needs at least this many samples (4 nonlinear and 4 linear unknowns, with
#: room for the noise).
MIN_FIT_SAMPLES = 40
#: And the validation part this many.
MIN_VALIDATION_SAMPLES = 10


@dataclass(frozen=True, kw_only=True)
class LogFit(ModelFit):
    """A joint model fitted to a log, with its statistics; SI units, rad."""

    std_err: dict[str, float]
    validation_fit_percent: float | None
    #: Samples before this index are fitted, the rest held out.
    split: int = 0
    warnings: tuple[str, ...] = ()

    def summary(self) -> dict[str, Any]:
        """The JSON of ``excavator identify --data``, per joint."""
        return {
            **super().summary(),
            "validation_fit_percent": self.validation_fit_percent,
            "std_err": dict(self.std_err),
            "u_offset": self.u_offset,
            "y_offset": self.y_offset,
            "initial_state": list(self.initial_state),
            "samples": int(self.t.size),
            "validation_samples": int(self.t.size - self.split),
        }


def _design(a0: float, a1: float, tau: float, t: Array, v: Array) -> Array:
    """Columns of the linear part: forced (unit gain), offset, initial angle, initial rate."""
    forced, free_angle, free_rate = response_basis(a0, a1, t, v, tau)
    return np.column_stack([forced, np.ones_like(t), free_angle, free_rate])


def _project(columns: Array, y: Array) -> tuple[Array, Array]:
    """Linear least squares with scaled columns; returns (coefficients, residual)."""
    scale = np.linalg.norm(columns, axis=0)
    scale[scale == 0] = 1.0
    coef = np.linalg.lstsq(columns / scale, y, rcond=None)[0] / scale
    return coef, columns @ coef - y


class _Problem:
    """The fitting part of one joint's log and its variable-projection residual."""

    def __init__(self, t: Array, v: Array, y: Array):
        self.t, self.v, self.y = t, v, y
        self.wall = np.full(y.size, 1e3 * (1.0 + float(np.ptp(y))))
        # Dynamics faster than the log's Nyquist frequency cannot be told apart from a dead time
        # or a gain: the natural frequency and the damping term are bounded there (a pole at
        # that bound is reported, and warned about, rather than one at 1e9 rad/s that no design
        # can use).
        nyquist = math.pi / float(np.median(np.diff(t)))
        self.upper = np.log([nyquist**2, 2.0 * nyquist])

    def residual(self, log_a: Array, tau: float) -> Array:
        # Where the search wanders to parameters whose model cannot be evaluated (exp under- or
        # overflows), a large constant residual turns it back instead of aborting the fit.
        with np.errstate(all="ignore"):
            a0, a1 = np.exp(log_a)
            try:
                columns = _design(a0, a1, tau, self.t, self.v)
            except ValueError:
                return self.wall
            if not np.all(np.isfinite(columns)):
                return self.wall
            r = _project(columns, self.y)[1]
        return r if np.all(np.isfinite(r)) else self.wall

    def cost(self, log_a: Array, tau: float) -> float:
        r = self.residual(log_a, tau)
        return float(r @ r)

    def fit(self, log_a: Array, tau: float, tol: float = 1e-10) -> tuple[Array, float]:
        """Best (log a0, log a1) at a fixed delay, from ``log_a``."""
        res = optimize.least_squares(
            lambda p: self.residual(p, tau),
            np.minimum(log_a, self.upper - 1e-9),
            bounds=(-np.inf, self.upper),
            method="trf",
            xtol=tol,
            ftol=tol,
        )
        return res.x, float(res.fun @ res.fun)


def _start(problem: _Problem, tau: float) -> Array:
    """The best of a coarse grid of natural frequencies and damping ratios."""
    best, best_cost = None, math.inf
    span = problem.t[-1] - problem.t[0]
    period = float(np.median(np.diff(problem.t)))
    for wn in np.geomspace(2.0 / span, 2.0 / period, 24):
        for zeta in (0.2, 0.5, 1.0, 2.0, 5.0):
            p = np.log([wn * wn, 2.0 * zeta * wn])
            cost = problem.cost(p, tau)
            if cost < best_cost:
                best, best_cost = p, cost
    return best


def fit_joint(
    t: Array,
    u: Array,
    y: Array,
    *,
    delay: str | float = "auto",
    validation: float = 0.3,
    max_delay: float = DEFAULT_MAX_DELAY,
    name: str = "joint",
) -> LogFit:
    """Fit one joint: ``y = y_offset + G(u - u[0])`` delayed by ``tau``, from any initial state.

    Parameters
    ----------
    t, u, y : (N,) arrays
        Stamps (s, increasing), command and measured angle (rad).
    delay : "auto" or float
        ``"auto"``: fit the dead time in ``[0, max_delay]``; a number: that delay (s).
    validation : float
        The final fraction of the log held out (0 <= validation < 1).
    name : str
        The joint's name in messages.

    Examples
    --------
    >>> t = np.arange(1500) * 0.01
    >>> u = 0.3 + 0.05 * np.sign(np.sin(2 * np.pi * 0.37 * t * (1 + t / 5)))
    >>> y = 0.3 + simulate_at_stamps(2e-3, 0.06, 1.0, t, u - 0.3, tau=0.03)
    >>> f = fit_joint(t, u, y)
    >>> round(f.m / 2e-3, 4), round(f.b / 0.06, 4), round(f.c, 4), round(f.tau, 4)
    (1.0, 1.0, 1.0, 0.03)
    """
    if not 0.0 <= validation < 1.0:
        raise LogError(f"--validation must be in [0, 1), got {validation}")
    n = t.size
    split = n - int(round(validation * n)) if validation > 0 else n
    if split < MIN_FIT_SAMPLES or (validation > 0 and n - split < MIN_VALIDATION_SAMPLES):
        raise LogError(
            f"{name}: {n} samples; the fit needs at least {MIN_FIT_SAMPLES} in the fitting part "
            f"and {MIN_VALIDATION_SAMPLES} in the held-out {validation:.0%}"
        )
    u_offset = float(u[0])
    v = u - u_offset
    if np.all(v[:split] == 0.0):
        raise LogError(f"{name}: the command never moves in the fitting part of the log")
    problem = _Problem(t[:split], v[:split], y[:split])
    period = float(np.median(np.diff(t)))
    if delay == "auto":
        # The profile's grid: the sample period, coarser when that would take more than
        # DELAY_GRID_POINTS (the cost is smooth in tau over the joint's time constant).
        spacing = max(period, max_delay / DELAY_GRID_POINTS)
        grid = np.arange(0.0, max_delay + 0.5 * spacing, spacing)
        log_a = _start(problem, 0.0)
        profile = []
        for tau in grid:
            log_a, cost = problem.fit(log_a, tau, tol=1e-6)
            profile.append((cost, tau, log_a))
        _, tau0, log_a = min(profile, key=lambda item: item[0])
        # Refine tau continuously within a grid step either side of the best grid point.
        lo, hi = max(0.0, tau0 - spacing), min(max_delay, tau0 + spacing)
        res = optimize.least_squares(
            lambda p: problem.residual(p[:2], p[2]),
            np.concatenate([np.minimum(log_a, problem.upper - 1e-9), [tau0]]),
            bounds=([-np.inf, -np.inf, lo], [*problem.upper, hi + 1e-12]),
            method="trf",
            x_scale=np.array([1.0, 1.0, period]),
            xtol=1e-12,
            ftol=1e-12,
        )
        log_a, tau = res.x[:2], float(res.x[2])
    else:
        tau = float(delay)
        if not (math.isfinite(tau) and tau >= 0):
            raise LogError(f"--delay must be auto or a delay >= 0 in seconds, got {delay!r}")
        log_a, _ = problem.fit(_start(problem, tau), tau)
    a0, a1 = np.exp(log_a)
    coef, _ = _project(_design(a0, a1, tau, problem.t, problem.v), problem.y)
    gain, offset, angle0, rate0 = (float(x) for x in coef)
    if not gain > 0:
        raise LogError(
            f"{name}: the measured angle does not follow the command (fitted static gain "
            f"{gain:.3g}); check the sign and the pairing of the columns"
        )
    c = 1.0 / gain
    m, b = float(c / a0), float(c * a1 / a0)
    std_err = _standard_errors(problem, (m, b, c, tau, offset, angle0, rate0), delay == "auto")
    x0 = (angle0, rate0)
    y_model = offset + simulate_at_stamps(m, b, c, t, v, x0, tau)
    fit = fit_percent(y[:split], y_model[:split])
    val = fit_percent(y[split:], y_model[split:]) if split < n else None
    notes = []
    if val is not None and val < FIT_WARNING_PERCENT:
        notes.append(
            f"{name}: poor fit on the held-out part ({val:.1f} % < {FIT_WARNING_PERCENT:.0f} %)"
        )
    for key, value in (("m", m), ("b", b), ("c", c)):
        if not std_err[key] <= WEAK_RELATIVE_SE * value:
            notes.append(
                f"{name}: the excitation is too weak to determine {key} (standard error "
                f"{std_err[key] / value:.0%} of the value)"
            )
    if np.any(np.log([a0, a1]) > problem.upper - 1e-3):
        notes.append(
            f"{name}: the joint is faster than the log resolves (a pole at the log's Nyquist "
            "frequency bound); log at a higher rate to identify m"
        )
    if delay == "auto" and not std_err["tau"] <= period:
        notes.append(f"{name}: the delay is poorly determined (standard error > one period)")
    for note in notes:
        warnings.warn(note, RuntimeWarning, stacklevel=3)
    return LogFit(
        m=m, b=b, c=c, tau=tau, std_err=std_err, fit_percent=fit,
        validation_fit_percent=val, t=t, u=u, y=y, y_model=y_model, split=split,
        u_offset=u_offset, y_offset=offset, initial_state=x0, warnings=tuple(notes),
    )  # fmt: skip


def _standard_errors(problem: _Problem, p: tuple, with_tau: bool) -> dict[str, float]:
    """Gauss-Newton standard errors of m, b, c (and tau) with every unknown free."""
    m, b, c, tau, offset, angle0, rate0 = p
    t, v, y = problem.t, problem.v, problem.y

    def model(q: Array) -> Array:
        mm, bb, cc = np.exp(q[:3])
        return q[4] + simulate_at_stamps(mm, bb, cc, t, v, (q[5], q[6]), max(q[3], 0.0))

    q = np.array([math.log(m), math.log(b), math.log(c), tau, offset, angle0, rate0])
    period = float(np.median(np.diff(t)))
    steps = np.array([1e-6, 1e-6, 1e-6, 1e-3 * period, 1e-7, 1e-7, 1e-5])
    free = [i for i in range(7) if with_tau or i != 3]
    r = model(q) - y
    jac = []
    for i in free:
        dq = np.zeros(7)
        dq[i] = steps[i]
        # One-sided at tau = 0 (the delay is bounded there), central elsewhere.
        if i == 3 and tau < steps[i]:
            jac.append((model(q + dq) - model(q)) / steps[i])
        else:
            jac.append((model(q + dq) - model(q - dq)) / (2 * steps[i]))
    J = np.column_stack(jac)
    s2 = float(r @ r) / max(y.size - len(free), 1)
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        se = np.full(len(free), math.inf)
    out = {"m": m * se[0], "b": b * se[1], "c": c * se[2]}
    out["tau"] = float(se[3]) if with_tau else 0.0
    return {k: float(v) for k, v in out.items()}


def fit_log(
    source: Any,
    *,
    columns: dict[str, str] | None = None,
    degrees: bool = False,
    joints: tuple[str, ...] | None = None,
    delay: str | float = "auto",
    validation: float = 0.3,
    max_gap: float | None = None,
    max_delay: float = DEFAULT_MAX_DELAY,
) -> dict[str, LogFit]:
    """Fit ``1/(m s^2 + b s + c)`` with dead time to every joint of a log.

    Parameters
    ----------
    source : str, Path, mapping or DataFrame
        The log (:func:`excavator.logs.read_log`; format in ``docs/logs.md``).
    columns, degrees, joints, max_gap
        As :func:`excavator.logs.read_log`.
    delay : "auto", 0 or float
        The dead time: fitted in ``[0, max_delay]`` s, none, or given (s).
    validation : float
        Final fraction of the log held out for the validation fit (default 0.3).

    Returns
    -------
    dict of str to LogFit
        By joint, boom, stick, bucket order.

    Warns
    -----
    RuntimeWarning
        A poor validation fit, or excitation too weak to determine a parameter.

    Examples
    --------
    >>> t = np.arange(1200) * 0.01
    >>> u = 0.2 + 0.05 * np.sign(np.sin(2.1 * t) + np.sin(7.3 * t))
    >>> y = 0.2 + simulate_at_stamps(1e-3, 0.05, 1.0, t, u - 0.2, tau=0.02)
    >>> fits = fit_log({"t": t, "boom_cmd": u, "boom": y})
    >>> round(fits["boom"].c, 5), round(fits["boom"].tau, 5)
    (1.0, 0.02)
    """
    log = source if isinstance(source, Log) else read_log(
        source, columns=columns, degrees=degrees, joints=joints, max_gap=max_gap
    )  # fmt: skip
    if not (isinstance(delay, str) and delay == "auto"):
        try:
            delay = float(delay)
        except (TypeError, ValueError):
            raise LogError(f"--delay must be auto or a delay in seconds, got {delay!r}") from None
    return {
        j: fit_joint(
            log.t,
            log.commands[j],
            log.measured[j],
            delay=delay,
            validation=validation,
            max_delay=max_delay,
            name=j,
        )
        for j in log.joints
    }
