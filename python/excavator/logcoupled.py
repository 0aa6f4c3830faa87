"""A coupled model of the three joints from a machine's log: one discrete state-space model from
all the commands to all the measured angles (:func:`excavator.subspace.moesp`), compared with the
per-joint models of :func:`excavator.logfit.fit_log` on the same held-out part.

A discrete model needs a uniform step, and a log's stamps need not be uniform. Rather than refuse
such logs (a bus logger's jitter is the usual case), the log is resampled onto the uniform grid
``t[0] + k dt`` at its median period ``dt``: the command held over each grid step (zero-order
hold) at the mean, over that step, of the log's own held command, and the angle interpolated
linearly between stamps; a uniform log is used as it is. The mean, rather than the command at
the grid instant, keeps the area of every command step and so its switching instant to first
order: taking the command at the grid instant moves a switch by up to a period wherever the
stamps drift against the grid, and on a two-joint PRBS log of known models with stamps jittered
by 10 % (noise-free) that alone held the held-out fit to 97.6 %, the mean to 99.9 %. The model's
output on the grid is interpolated back to the log's stamps, so every fit is scored on the
measured samples themselves, the ones the per-joint fits are scored on.

The fitting part is the grid up to the last stamp of the log's fitting part (the split of
``fit_log``'s ``validation``); the operating point (the means of the fitting part, and an output
offset fitted with ``B`` and the initial state) is removed before the fit. On the held-out part
each model is simulated from the held-out part's own initial state: the state at its first stamp,
estimated by least squares from its first :data:`INITIAL_STATE_SAMPLES` samples given the
commands (for the per-joint models the angle and rate of each joint, for the coupled model its
``order`` states: as many unknowns for both at the default order), and the MATLAB ``compare`` fit
of each joint is taken over the whole held-out part, as ``compare`` does with an estimated initial
condition.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .identification import FIT_WARNING_PERCENT
from .logfit import LogFit, fit_log
from .logs import Log, LogError, read_log
from .logsim import response_basis
from .metrics import fit_percent
from .subspace import DEFAULT_HORIZON, SubspaceModel, moesp, sample_limit, simulate

Array = NDArray[np.float64]

__all__ = ["CoupledFit", "check_options", "fit_log_coupled", "resample"]

#: The held-out part's initial state is estimated from this many of its first samples: about
#: eight per unknown of a 6-state model, to average the sensor noise, and at 100 Hz half a second
#: of a held-out part that is usually tens of seconds long (fewer if the part is shorter).
INITIAL_STATE_SAMPLES = 50


@dataclass(frozen=True)
class CoupledFit:
    """A coupled model of a log's joints, with its fits per joint (per cent)."""

    joints: tuple[str, ...]
    model: SubspaceModel
    fit_percent: dict[str, float]
    validation_fit_percent: dict[str, float] | None
    #: The per-joint models' held-out fit, from the held-out part's initial state estimated as
    #: for the coupled model (their own ``validation_fit_percent`` carries the state from the
    #: log's start).
    per_joint_validation_fit_percent: dict[str, float] | None
    #: Whether the log's stamps were resampled onto a uniform grid.
    resampled: bool
    t: Array = field(repr=False)
    y: Array = field(repr=False)
    #: The model's angles at the stamps (N, joints): carried from the fitted initial state on the
    #: fitting part, from the re-estimated state on the held-out part.
    y_model: Array = field(repr=False)
    split: int = 0
    warnings: tuple[str, ...] = ()

    @property
    def order(self) -> int:
        return self.model.order

    def summary(self) -> dict[str, Any]:
        """The ``"coupled"`` entry of ``excavator identify --data LOG --coupled --json``."""
        m = self.model
        return {
            "order": m.order,
            "joints": list(self.joints),
            "A": m.A.tolist(),
            "B": m.B.tolist(),
            "C": m.C.tolist(),
            "D": m.D.tolist(),
            "dt": m.dt,
            "u_offset": m.u_offset.tolist(),
            "y_offset": m.y_offset.tolist(),
            "x0": m.x0.tolist(),
            "poles": {"real": m.poles.real.tolist(), "imag": m.poles.imag.tolist()},
            "singular_values": m.singular_values.tolist(),
            "resampled": self.resampled,
            "fit_percent": dict(self.fit_percent),
            "validation_fit_percent": _copy(self.validation_fit_percent),
            "per_joint_validation_fit_percent": _copy(self.per_joint_validation_fit_percent),
            "initial_state_samples": min(INITIAL_STATE_SAMPLES, int(self.t.size - self.split)),
        }


def _copy(d: dict | None) -> dict | None:
    return None if d is None else dict(d)


def resample(log: Log) -> tuple[Array, Array, Array, bool]:
    """The log on a uniform grid at its median period: ``(grid, U, Y, resampled)`` with ``U``
    (grid, joints) the command held over each grid step at its mean over that step and ``Y`` the
    angles interpolated linearly; a uniform log (steps equal to 1e-6 of a period) is returned on
    its own stamps.

    See Also
    --------
    fit_log_coupled : Fits the coupled model on this grid.

    Examples
    --------
    >>> log = Log(t=np.array([0.0, 0.011, 0.019, 0.030]),
    ...           commands={"boom": np.array([0.0, 1.0, 2.0, 3.0])},
    ...           measured={"boom": np.array([0.0, 0.11, 0.19, 0.30])})
    >>> grid, U, Y, resampled = resample(log)
    >>> grid.round(4).tolist(), U[:, 0].round(4).tolist(), Y[:, 0].round(4).tolist(), resampled
    ([0.0, 0.011, 0.022, 0.033], [0.0, 1.2727, 2.2727, 3.0], [0.0, 0.11, 0.22, 0.3], True)
    """
    t, dt = log.t, log.period
    steps = np.diff(t)
    if np.all(np.abs(steps - dt) <= 1e-6 * dt):
        U = np.column_stack([log.commands[j] for j in log.joints])
        Y = np.column_stack([log.measured[j] for j in log.joints])
        return t, U, Y, False
    # Up to the first grid instant at or after the last stamp, so the model's output covers
    # every stamp.
    count = math.ceil((t[-1] - t[0]) / dt - 1e-9) + 1
    grid = t[0] + dt * np.arange(count)
    edges = np.append(grid, grid[-1] + dt)
    last = np.clip(np.searchsorted(t, edges, side="right") - 1, 0, t.size - 1)
    columns = []
    for j in log.joints:
        # The held command's integral from t[0], exact at every grid edge (taken about the
        # first command, so the differences of a long log's integral keep their digits).
        v = log.commands[j] - log.commands[j][0]
        integral = np.concatenate([[0.0], np.cumsum(v[:-1] * steps)])
        at_edges = integral[last] + v[last] * (edges - t[last])
        columns.append(log.commands[j][0] + np.diff(at_edges) / dt)
    U = np.column_stack(columns)
    Y = np.column_stack([np.interp(grid, t, log.measured[j]) for j in log.joints])
    return grid, U, Y, True


def _at_stamps(grid: Array, values: Array, t: Array) -> Array:
    """Columns of ``values`` (on ``grid``) interpolated linearly to the stamps ``t``."""
    flat = values.reshape(values.shape[0], -1)
    out = np.column_stack([np.interp(t, grid, flat[:, i]) for i in range(flat.shape[1])])
    return out.reshape((t.size, *values.shape[1:]))


def _by_joint(joints: tuple[str, ...], y: Array, y_model: Array) -> dict[str, float]:
    fits = np.atleast_1d(fit_percent(y, y_model))
    return {j: float(v) for j, v in zip(joints, fits, strict=True)}


def _restart(free: Array, residual: Array, weights: Array, count: int) -> Array:
    """The correction ``free @ dx`` whose ``dx`` best fits ``residual`` over the first ``count``
    samples (weighted per joint): ``free`` is (N, joints, unknowns), ``residual`` (N, joints)."""
    F = (free[:count] * weights[None, :, None]).reshape(-1, free.shape[2])
    r = (residual[:count] * weights).reshape(-1)
    dx = np.linalg.lstsq(F, r, rcond=None)[0]
    return free @ dx


def _split(n: int, validation: float) -> int:
    """The first held-out sample: :func:`excavator.logfit.fit_joint`'s split."""
    return n - int(round(validation * n)) if validation > 0 else n


def _fitting_part(log: Log, grid: Array, split: int) -> int:
    """The grid's fitting part: every instant up to the last stamp of the log's fitting part,
    so no held-out sample enters the fit (the angles interpolated there use fitting samples)."""
    return int(np.searchsorted(grid, log.t[split - 1] + 1e-9 * log.period, side="right"))


def check_options(
    log: Log, order: int | None = None, horizon: int = DEFAULT_HORIZON, validation: float = 0.3
) -> tuple[int, int]:
    """The order and horizon :func:`fit_log_coupled` would use on ``log``, or a
    :class:`~excavator.logs.LogError` naming the option out of range (without fitting).

    See Also
    --------
    fit_log_coupled : Checks the same and fits.

    Examples
    --------
    >>> log = Log(t=np.arange(1000) * 0.01, commands={"boom": np.sin(np.arange(1000.0))},
    ...           measured={"boom": np.zeros(1000)})
    >>> check_options(log)
    (2, 20)
    >>> check_options(log, order=20)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    excavator.logs.LogError: --order must be an integer in 1..19 (...), got 20
    """
    if not 0.0 <= validation < 1.0:
        raise LogError(f"--validation must be in [0, 1), got {validation}")
    outputs = len(log.joints)
    if isinstance(horizon, bool) or int(horizon) != horizon or horizon < 2:
        raise LogError(f"--horizon must be an integer >= 2, got {horizon!r}")
    limit = (int(horizon) - 1) * outputs
    order = 2 * outputs if order is None else order
    if isinstance(order, bool) or int(order) != order or not 1 <= order <= limit:
        raise LogError(
            f"--order must be an integer in 1..{limit} ((horizon - 1) x {outputs} joints at "
            f"horizon {horizon}), got {order!r}"
        )
    order, horizon = int(order), int(horizon)
    n = log.t.size
    split = _split(n, validation)
    fitted = _fitting_part(log, resample(log)[0], split)
    need = sample_limit(order, outputs, outputs, horizon)
    if fitted < need:
        raise LogError(
            f"{log.source}: {fitted} samples in the fitting part; the coupled order-{order} "
            f"model with horizon {horizon} needs at least {need} (a longer log or --horizon)"
        )
    if validation > 0 and n - split < 2:
        raise LogError(f"{log.source}: the held-out part has {n - split} samples; it needs 2")
    return order, horizon


def fit_log_coupled(
    source: Any,
    *,
    order: int | None = None,
    horizon: int = DEFAULT_HORIZON,
    validation: float = 0.3,
    per_joint: dict[str, LogFit] | None = None,
    columns: dict[str, str] | None = None,
    degrees: bool = False,
    joints: tuple[str, ...] | None = None,
    max_gap: float | None = None,
) -> CoupledFit:
    """A coupled discrete state-space model of a log's joints by subspace identification
    (PO-MOESP), compared with the per-joint models on the held-out part.

    Parameters
    ----------
    source : str, Path, mapping, DataFrame or Log
        The log (:func:`excavator.logs.read_log`; format in ``docs/logs.md``).
    order : int, optional
        The state dimension; default two per joint (6 for boom, stick and bucket).
    horizon : int
        Block rows of the subspace method's Hankel matrices (:func:`excavator.subspace.moesp`).
    validation : float
        The final fraction of the log held out, as :func:`excavator.logfit.fit_log`'s.
    per_joint : dict of str to LogFit, optional
        The per-joint fits to compare with (fitted with the same ``validation``); by default
        :func:`excavator.logfit.fit_log` with its defaults.
    columns, degrees, joints, max_gap
        As :func:`excavator.logs.read_log`.

    Returns
    -------
    CoupledFit

    Raises
    ------
    LogError
        (a ``ValueError``) Naming the option: ``--order`` out of range, too few samples in the
        fitting part for the subspace method's horizon, ``--validation`` out of range.

    Warns
    -----
    RuntimeWarning
        A held-out fit below :data:`excavator.identification.FIT_WARNING_PERCENT`, an unstable
        identified model.

    See Also
    --------
    excavator.logfit.fit_log : The per-joint models.
    excavator.subspace.moesp : The subspace method on uniform data.

    Examples
    --------
    >>> from excavator.logsim import simulate_at_stamps
    >>> rng = np.random.default_rng(0)
    >>> t = np.cumsum(np.r_[0.0, 0.01 * (1 + rng.uniform(-0.1, 0.1, 1999))])
    >>> log = {"t": t}
    >>> for j, m, phase in (("boom", 2e-3, 0.0), ("stick", 1e-3, 1.0)):
    ...     u = 0.3 + 0.05 * np.sign(np.sin(1.7 * t + phase) + np.sin(5.3 * t))
    ...     log[j + "_cmd"], log[j] = u, 0.3 + simulate_at_stamps(m, 0.08, 1.0, t, u - 0.3)
    >>> fit = fit_log_coupled(log)
    >>> fit.order, {j: bool(v > 99.0) for j, v in fit.validation_fit_percent.items()}
    (4, {'boom': True, 'stick': True})
    """
    log = source if isinstance(source, Log) else read_log(
        source, columns=columns, degrees=degrees, joints=joints, max_gap=max_gap
    )  # fmt: skip
    order, horizon = check_options(log, order, horizon, validation)
    outputs = len(log.joints)
    n = log.t.size
    split = _split(n, validation)
    grid, U, Y, resampled = resample(log)
    fitted = _fitting_part(log, grid, split)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        model = moesp(U[:fitted], Y[:fitted], order, dt=log.period, horizon=horizon)
    notes = [str(w.message) for w in caught]
    y = np.column_stack([log.measured[j] for j in log.joints])
    with np.errstate(over="ignore", invalid="ignore"):
        y_model = _at_stamps(grid, simulate(model, U), log.t)
    if not np.all(np.isfinite(y_model)):
        raise LogError(
            f"{log.source}: the coupled order-{order} model read from the log is unstable and "
            "its simulation diverges over the log; choose another --order"
        )
    fit = _by_joint(log.joints, y[:split], y_model[:split])
    val = pj_val = None
    if split < n:
        count = min(INITIAL_STATE_SAMPLES, n - split)
        weights = 1.0 / np.maximum(np.std(y[:split], axis=0), 1e-12)
        # The coupled model's free response from the grid instant at or before the first
        # held-out stamp, interpolated to the held-out stamps.
        start = int(np.searchsorted(grid, log.t[split] + 1e-9 * log.period, side="right")) - 1
        free = np.zeros((grid.size, outputs, order))
        power = np.eye(order)
        for k in range(start, grid.size):
            free[k] = model.C @ power
            power = model.A @ power
        held_out = _at_stamps(grid, free, log.t[split:])
        y_model[split:] += _restart(held_out, y[split:] - y_model[split:], weights, count)
        val = _by_joint(log.joints, y[split:], y_model[split:])
        pj_val = _per_joint(log, per_joint, validation, split, count)
        for j, v in val.items():
            if v < FIT_WARNING_PERCENT:
                notes.append(
                    f"coupled model: poor fit of {j} on the held-out part ({v:.1f} % < "
                    f"{FIT_WARNING_PERCENT:.0f} %); try another --order"
                )
    for note in notes:
        warnings.warn(note, RuntimeWarning, stacklevel=2)
    return CoupledFit(
        joints=log.joints, model=model, fit_percent=fit, validation_fit_percent=val,
        per_joint_validation_fit_percent=pj_val, resampled=resampled, t=log.t, y=y,
        y_model=y_model, split=split, warnings=tuple(notes),
    )  # fmt: skip


def _per_joint(
    log: Log, fits: dict[str, LogFit] | None, validation: float, split: int, count: int
) -> dict[str, float]:
    """The per-joint models' held-out fits from the held-out part's re-estimated angle and rate."""
    if fits is None:
        with warnings.catch_warnings():
            # Their warnings are the per-joint fit's to give, when it is asked for.
            warnings.simplefilter("ignore", RuntimeWarning)
            fits = fit_log(log, validation=validation)
    out = {}
    for j in log.joints:
        f = fits.get(j)
        if f is None or f.split != split or f.t.size != log.t.size:
            raise LogError(
                f"per_joint: no fit of {j} on this log with validation {validation} to compare with"
            )
        t = log.t[split:]
        _, angle, rate = response_basis(f.c / f.m, f.b / f.m, t, np.zeros(t.size))
        free = np.column_stack([angle, rate])[:, None, :]
        residual = (f.y - f.y_model)[split:, None]
        model = f.y_model[split:] + _restart(free, residual, np.ones(1), count)[:, 0]
        out[j] = float(fit_percent(f.y[split:], model))
    return out
