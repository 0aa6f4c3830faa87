"""Delay-aware discrete design and loop margins, part of :mod:`excavator.lqg`: the ZOH model
augmented with the loop's delays, the delay-aware LQI with its Kalman filter and the margins of
a discrete loop (Rust ``lqg_core::delay`` and ``lqg_core::margins``)."""

from __future__ import annotations

from . import _core
from .lqg import _matrix


def _plant(A, B, C, dt, input_delay, output_delay) -> tuple:
    """The continuous plant and the loop's delays as the binding takes them."""
    return (
        _matrix("A", A),
        _matrix("B", B),
        _matrix("C", C),
        float(dt),
        float(input_delay),
        float(output_delay),
    )


def c2d_delayed(A, B, C, dt, input_delay=0.0, output_delay=0.0):
    """Zero-order-hold model with an input and an output delay as extra states.

    ``dx/dt = A x + B u(t - input_delay)``, ``y(t) = C x(t - output_delay)``, sampled every
    ``dt``. The state is ``[x; u[k-1]; ...; u[k-d]; w_1; ...; w_s]``: the held inputs of the
    input delay (exact for any delay by the modified z-transform: with ``d = ceil(input_delay /
    dt)`` and ``tau' = d dt - input_delay``, ``x[k+1] = Phi x + Gamma_a u[k-d] + Gamma_b
    u[k+1-d]``) and the delayed outputs of the output delay (rounded up to whole samples, so the
    model never credits a measurement as newer than it is).

    Parameters
    ----------
    A, B, C : array_like
        Continuous model, (n, n), (n, m), (p, n).
    dt : float
        Sample period (s).
    input_delay, output_delay : float
        Delays (s), >= 0.

    Returns
    -------
    Ad, Bd, Cd : ndarray
        The augmented discrete model.
    d, s : int
        Samples of input delay (rounded up) and of output delay (rounded up).

    See Also
    --------
    c2d : the model without delays.
    dlqi_delayed : the LQI and Kalman filter on this model.

    Examples
    --------
    >>> import numpy as np
    >>> Ad, Bd, Cd, d, s = c2d_delayed([[-1.0]], [[1.0]], [[1.0]], 0.1, 0.2, 0.1)
    >>> Ad.shape, d, s
    ((4, 4), 2, 1)
    """
    m = _core.c2d_delayed(_plant(A, B, C, dt, input_delay, output_delay))
    return m["A"], m["B"], m["C"], int(m["input_samples"]), int(m["output_samples"])


def dlqi_delayed(A, B, C, dt, Q, Qi, R, W, V, *, input_delay=0.0, output_delay=0.0, Wd=None):
    """Delay-aware discrete LQI with its Kalman filter, on the model of :func:`c2d_delayed`.

    The integrators ``z[k+1] = z[k] + dt (r - y[k])`` act on the (delayed) measured outputs;
    the regulator minimises the sum of ``x' Q x + z' Qi z + u' R u`` with ``Q`` on the plant
    states only (the delay line holds the controller's own past commands and old outputs), so
    ``u = -K_x x_a - K_i z``. The current-estimate Kalman filter runs on the same augmented
    model with the continuous process-noise intensity ``W`` on the plant states (discretised by
    Van Loan's method) and ``V`` the covariance of one measurement, so its estimate is of the
    present state.

    With ``Wd`` the filter also estimates one input-equivalent disturbance per input, a random
    walk of covariance ``Wd dt`` per sample entering the plant states by the plant's own ZOH input
    matrix without the input delay (``x[k+1] = ... + Gamma d[k]``, ``d`` appended to the state);
    the law cancels it, ``u = -K_x x_a - K_i z - d``: the disturbance-observer (offset-free) form.

    Parameters
    ----------
    A, B, C : array_like
        Continuous model (n, n), (n, m), (p, n).
    dt : float
        Sample period (s).
    Q : (n, n) array_like
        Weight on the plant states.
    Qi : (p, p) array_like
        Weight on the integrators.
    R : (m, m) array_like
        Weight on the inputs.
    W : (n, n) array_like
        Continuous process-noise intensity.
    V : (p, p) array_like
        Measurement-noise covariance per sample.
    input_delay, output_delay : float
        Delays (s).
    Wd : (m, m) array_like, optional
        Intensity of the input-equivalent disturbances' random walk (per second); ``None``: the
        filter estimates none.

    Returns
    -------
    Kx : (m, n_a) ndarray
        Gain on the augmented state.
    Ki : (m, p) ndarray
        Gain on the integrators.
    M : (n_a, p) ndarray
        Filter gain: ``x[k|k] = x[k|k-1] + M (y - C_a x[k|k-1])`` (``(n_a + m, p)`` with ``Wd``:
        the disturbance estimates last).
    loop : tuple of ndarray
        ``(A_L, B_L, C_L)``: the loop broken at the plant input (plant then controller, sign
        reversed: closing it is ``1 + L``), for :func:`loop_margins`.

    See Also
    --------
    c2d_delayed, lqi, dlqe, loop_margins

    Examples
    --------
    >>> import numpy as np
    >>> A, B, C = np.array([[0.0, 1.0], [-1e4, -200.0]]), np.array([[0.0], [1e4]]), np.eye(1, 2)
    >>> Kx, Ki, M, loop = dlqi_delayed(A, B, C, 0.01, np.diag([1e5, 1.0]), [[1e5]], [[1.0]],
    ...                                np.diag([0.0, 1e-2]), [[1e-6]], input_delay=0.02)
    >>> Kx.shape, M.shape
    ((1, 4), (4, 1))
    """
    Kx, Ki, M, AL, BL, CL = _core.dlqi_delayed(
        _plant(A, B, C, dt, input_delay, output_delay),
        _matrix("Q", Q),
        _matrix("Qi", Qi),
        _matrix("R", R),
        _matrix("W", W),
        _matrix("V", V),
        None if Wd is None else _matrix("Wd", Wd),
    )
    return Kx, Ki, M, (AL, BL, CL)


def loop_margins(A, B, C, dt) -> dict[str, float]:
    """Gain, phase and delay margin of the single discrete loop ``L(z) = C (zI - A)^-1 B``.

    Closed as ``1 + L``. The frequency response is evaluated up to the Nyquist frequency and each
    crossing refined by bisection.

    Parameters
    ----------
    A, B, C : array_like
        Discrete state space of the loop, one input and one output.
    dt : float
        Sample period (s).

    Returns
    -------
    dict
        ``gain_margin`` (factor; ``inf`` without a phase crossover), ``phase_crossover``
        (rad/s), ``phase_margin_deg``, ``gain_crossover`` (rad/s), ``delay_margin`` (s: the
        extra delay the loop tolerates, phase margin over crossover frequency, the smallest over
        the gain crossovers).

    See Also
    --------
    dlqi_delayed : returns the loop of a delay-aware LQI.
    control.stability_margins : python-control's margins of the same loop.

    Examples
    --------
    >>> m = loop_margins([[1.0]], [[1.0]], [[0.5]], 0.01)   # L(z) = 0.5 / (z - 1)
    >>> round(m["phase_margin_deg"], 1)
    75.5
    """
    return _core.loop_margins(_matrix("A", A), _matrix("B", B), _matrix("C", C), float(dt))
