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
        "main": "79b76cece4e17b7c3cfb173e616c15dccf6106895f96343f22dfadc93f360a9d",
        "pid_ideal": "7b96597597da9cedda46bdd8cb8b1275e1d0e675b0619ad89a0d52f154bd8fc2",
        "pid": "2784f69ccf477aa9827463da449e49b6605a6ecfe9b1d2cda9289c47eda7fc71",
    },
    ("realistic", "lqi-discrete"): {
        "main": "0270a91d75397c1783bc41bc41a399b35c31848d9de9a2e7d6443cfa5b26e18d",
        "pid_ideal": "7b96597597da9cedda46bdd8cb8b1275e1d0e675b0619ad89a0d52f154bd8fc2",
        "pid": "2784f69ccf477aa9827463da449e49b6605a6ecfe9b1d2cda9289c47eda7fc71",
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
