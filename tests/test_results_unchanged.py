"""The levelling study's time series of both presets, hashed: a refactoring must not change a bit.

The expected digests are those of the code as it is; a change of the physics or of a preset that is
meant to change the results updates them. Regenerate with

    python -c "from tests.test_results_unchanged import *; print(regenerate())"

(from the repository root, in the environment the tests run in). The digests hold on the machine and
toolchain the project is built with: floating point is deterministic there (the same seed gives the
same run whatever the thread count), but another libm may differ in the last bit.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from excavator import study

# Every recorded signal, in a fixed order (a new signal does not change the digest of the others).
FIELDS = (
    "t",
    "q",
    "q_measured",
    "q_desired",
    "qd",
    "u",
    "tip",
    "tip_desired",
    "cylinder_command",
    "cylinder_length",
    "pressures",
    "rod_force",
    "soil_force",
    "cut_depth",
)

# (preset, controller) -> {run: sha256 of its series}: the CLI's `excavator levelling` study.
EXPECTED = {
    ("paper", "lqg"): {
        "main": "7f3600062f451cc77d2d4d2063a1121429e789a8d908e4728296933a3b7aa378",
        "pid_ideal": "326134abf1c190a36f2b683a092faa72c178edb899a339632907dd3e2ff8fef9",
        "pid": "63869abc51409a88fa7a46b502f31703c3203a14654d2278ea1d7503e0d1643d",
    },
    ("realistic", "lqg-discrete"): {
        "main": "a45904048579a1ea55527761072967b897595738adcd8341c1a1b5da0b108f82",
        "pid_ideal": "7912e15fb37c6ebf428e088503cdf9fa540417b772b8cabf5027b92366d208c1",
        "pid": "6ae9c374d22d23ae29ed7b04af76d401defe8de6590eac7306f527fc0df8c536",
    },
    ("realistic", "lqi-discrete"): {
        "main": "4d02011ad0892a2671a87928e6195de596228bfc3a726135741c854f432bfa69",
        "pid_ideal": "7912e15fb37c6ebf428e088503cdf9fa540417b772b8cabf5027b92366d208c1",
        "pid": "6ae9c374d22d23ae29ed7b04af76d401defe8de6590eac7306f527fc0df8c536",
    },
}


def digest(run) -> str:
    h = hashlib.sha256()
    for name in FIELDS:
        a = np.ascontiguousarray(getattr(run, name), dtype=np.float64)
        h.update(name.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def digests(preset: str, controller: str) -> dict[str, str]:
    result = study.levelling_study(preset, controller=controller)
    return {name: digest(run) for name, run in result.runs.items()}


def regenerate() -> dict:
    return {key: digests(*key) for key in EXPECTED}


@pytest.mark.parametrize(("preset", "controller"), list(EXPECTED), ids=[p for p, _ in EXPECTED])
def test_levelling_series_are_bit_identical(preset, controller):
    assert digests(preset, controller) == EXPECTED[(preset, controller)]
