"""Levelling error definition; final value and settling time of a step response."""

from __future__ import annotations

import numpy as np
import pytest
from excavator.metrics import final_value, levelling_error, settling_time


def test_levelling_error_statistics_by_hand():
    desired = np.array([[4.0, -1.2], [3.0, -1.2], [2.2, -1.2]])
    tip = desired + np.array([[0.03, -0.01], [-0.04, 0.0], [0.0, 0.02]])
    e, stats = levelling_error(tip, desired)
    assert np.allclose(e, tip - desired)
    assert stats.x_max_abs == pytest.approx(0.04)
    assert stats.z_max_abs == pytest.approx(0.02)
    assert stats.x_rmse == pytest.approx(np.sqrt((0.03**2 + 0.04**2) / 3))
    assert stats.z_rmse == pytest.approx(np.sqrt((0.01**2 + 0.02**2) / 3))
    assert set(stats.as_dict()) == {"x_max_abs", "z_max_abs", "x_rmse", "z_rmse"}


def test_levelling_error_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="\\(N, 2\\)"):
        levelling_error(np.zeros((3, 2)), np.zeros((3, 3)))


def test_settling_time_of_a_first_order_step_is_tau_ln_of_one_over_band():
    # y = 1 - exp(-(t - t0) / tau) leaves 1 +- band last at t0 + tau ln(1 / band); over 40 tau the
    # final value (mean of the last 10 %) is 1 to 1e-15.
    tau, t0, dt = 0.2, 0.05, 1e-4
    t = np.arange(0.0, t0 + 40 * tau, dt)
    y = np.where(t >= t0, 1.0 - np.exp(-(t - t0) / tau), 0.0)
    assert final_value(y) == pytest.approx(1.0, abs=1e-15)
    for band in (0.02, 0.001):
        assert settling_time(t, y, t0, band) == pytest.approx(tau * np.log(1.0 / band), abs=dt)


def test_settling_time_is_zero_inside_the_band_and_reads_undershoot():
    t = np.linspace(0.0, 1.0, 101)
    assert settling_time(t, np.full(101, 3.0), 0.0, 0.01) == 0.0
    y = np.ones(101)
    y[40] = 0.5  # one excursion below the band at t = 0.4
    assert settling_time(t, y, 0.0, 0.1) == pytest.approx(0.4)
