"""Levelling error definition."""

from __future__ import annotations

import numpy as np
import pytest
from excavator.metrics import levelling_error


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
