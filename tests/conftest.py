"""Fixtures shared by the test files: the presets and the paper's levelling reference, loaded once
per test run (they are immutable)."""

from __future__ import annotations

import pytest
from excavator import config, trajectory


@pytest.fixture(scope="session")
def paper() -> config.Config:
    """The ``paper`` preset."""
    return config.load("paper")


@pytest.fixture(scope="session")
def realistic() -> config.Config:
    """The ``realistic`` preset."""
    return config.load("realistic")


@pytest.fixture(scope="session")
def paper_reference(paper) -> trajectory.Trajectory:
    """The ``paper`` preset's levelling pass sampled at 1 kHz."""
    return trajectory.levelling(paper, dt=1e-3)
