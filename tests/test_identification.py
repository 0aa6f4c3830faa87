"""Identification on synthetic systems with known m, b, c, and the fit definition."""

from __future__ import annotations

import numpy as np
import pytest
from excavator.identification import fit_second_order, simulate_joint_model
from excavator.metrics import fit_percent
from scipy import signal


def _step(t, amplitude=0.05, at=0.01):
    return np.where(t >= at, amplitude, 0.0)


def test_simulation_matches_scipy_lsim():
    m, b, c = 1.1285e-4, 0.020057, 1.0
    t = np.arange(0, 0.2, 1e-4)
    u = _step(t)
    y = simulate_joint_model(m, b, c, t, u)
    _, y_ref, _ = signal.lsim(signal.lti([1.0], [m, b, c]), u, t, interp=False)
    assert np.max(np.abs(y - y_ref)) < 1e-9


@pytest.mark.parametrize(
    "m, b, c",
    [(1.1285e-4, 0.020057, 1.0), (1.0065e-4, 0.020011, 1.0), (2.5e-3, 0.06, 1.05)],
)
def test_recovers_known_parameters_without_noise(m, b, c):
    t = np.arange(0, 0.3, 1e-4)
    u = _step(t)
    y = simulate_joint_model(m, b, c, t, u)
    fit = fit_second_order(t, u, y)
    assert fit.m == pytest.approx(m, rel=1e-6)
    assert fit.b == pytest.approx(b, rel=1e-6)
    assert fit.c == pytest.approx(c, rel=1e-6)
    assert fit.fit_percent > 99.999


def test_noisy_fit_covers_truth_within_standard_errors():
    m, b, c = 1.0e-4, 0.02, 1.0
    t = np.arange(0, 0.3, 1e-4)
    u = _step(t)
    rng = np.random.default_rng(1)
    y = simulate_joint_model(m, b, c, t, u) + rng.normal(0, 2e-4, t.size)
    fit = fit_second_order(t, u, y)
    for true, est, se in ((m, fit.m, fit.m_se), (b, fit.b, fit.b_se), (c, fit.c, fit.c_se)):
        assert se > 0
        assert abs(est - true) < 5 * se
    assert 90 < fit.fit_percent < 100
    assert fit.natural_frequency == pytest.approx(100.0, rel=0.02)
    assert fit.damping_ratio == pytest.approx(1.0, rel=0.05)


def test_fit_percent_definition():
    y = np.array([0.0, 1.0, 2.0, 3.0])
    assert fit_percent(y, y) == 100.0
    assert fit_percent(y, np.full(4, y.mean())) == pytest.approx(0.0)
    y_hat = y + np.array([0.1, -0.1, 0.1, -0.1])
    expected = 100 * (1 - 0.2 / np.sqrt(5.0))
    assert fit_percent(y, y_hat) == pytest.approx(expected)
    with pytest.raises(ValueError, match="same shape"):
        fit_percent(y, y[:3])
    with pytest.raises(ValueError, match="constant"):
        fit_percent(np.ones(3), np.ones(3))


def test_bad_input_is_rejected():
    t = np.array([0.0, 0.1, 0.3, 0.4])
    with pytest.raises(ValueError, match="uniformly"):
        fit_second_order(t, np.ones(4), np.ones(4))
    with pytest.raises(ValueError, match="one shape"):
        fit_second_order(np.arange(4.0), np.ones(3), np.ones(4))


def test_bryson_rule():
    from excavator.lqg import bryson

    Q, R = bryson([0.1, 2.0], [0.5])
    np.testing.assert_allclose(Q, np.diag([100.0, 0.25]))
    np.testing.assert_allclose(R, [[4.0]])
    with pytest.raises(ValueError, match="max_x"):
        bryson([0.0, 1.0], [1.0])


# --- operating points -------------------------------------------------------------------------


def test_absolute_angles_at_an_operating_point_fit_the_true_model():
    """A joint resting at 0.3 rad, stepped by 1 deg: the fit is of the deviations."""
    m, b, c = 1.0e-4, 0.02, 1.0
    t = np.arange(0, 0.3, 1e-4)
    u = 0.3 + _step(t)
    y = 0.3 + simulate_joint_model(m, b, c, t, u - 0.3)
    fit = fit_second_order(t, u, y)
    assert fit.m == pytest.approx(m, rel=1e-6)
    assert fit.b == pytest.approx(b, rel=1e-6)
    assert fit.c == pytest.approx(c, rel=1e-6)
    assert fit.fit_percent > 99.99
    assert fit.y_offset == pytest.approx(0.3, abs=1e-9)
    np.testing.assert_allclose(fit.y_model, y, atol=1e-9)


def test_a_start_in_motion_is_fitted_with_initial_free():
    m, b, c = 1.0e-4, 0.01, 1.0
    t = np.arange(0, 0.3, 1e-4)
    u = 0.3 + _step(t)
    x0 = (0.002, -0.5)  # 2 mrad off the equilibrium of 0.3 rad, moving at -0.5 rad/s
    y = 0.3 + simulate_joint_model(m, b, c, t, u - 0.3, x0)
    fit = fit_second_order(t, u, y, initial="free")
    assert fit.m == pytest.approx(m, rel=1e-6)
    assert fit.b == pytest.approx(b, rel=1e-6)
    assert fit.c == pytest.approx(c, rel=1e-6)
    assert fit.initial_state == pytest.approx(x0, rel=1e-6)


def test_the_free_response_matches_scipy_lsim_from_an_initial_state():
    from scipy import signal

    m, b, c = 1.0e-4, 0.01, 1.0
    t = np.arange(0, 0.05, 1e-4)
    u = _step(t)
    A = np.array([[0.0, 1.0], [-c / m, -b / m]])
    B = np.array([[0.0], [1.0 / m]])
    system = signal.StateSpace(A, B, np.array([[1.0, 0.0]]), np.zeros((1, 1)))
    _, expected, _ = signal.lsim(system, u, t, X0=[0.002, -0.5], interp=False)
    ours = simulate_joint_model(m, b, c, t, u, (0.002, -0.5))
    np.testing.assert_allclose(ours, expected, atol=1e-9)


def test_a_poor_fit_warns_with_its_value():
    t = np.arange(0, 0.3, 1e-3)
    u = _step(t)
    y = np.sin(200 * t)  # nothing like a second-order step response
    with pytest.warns(RuntimeWarning, match=r"fit -?\d+\.\d %"):
        fit_second_order(t, u, y)


def test_an_input_that_never_moves_is_refused():
    t = np.arange(0, 0.3, 1e-3)
    with pytest.raises(ValueError, match="never moves"):
        fit_second_order(t, np.full(t.size, 0.3), np.full(t.size, 0.3))
