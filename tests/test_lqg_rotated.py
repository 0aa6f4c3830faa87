"""The paper's regulator in rotated coordinates: x = T z with a random orthogonal T turns
(A, B, Q) into (T'AT, T'B, T'QT), whose gain is K T. Diagonal balancing cannot undo a rotation,
so this measures the solvers' accuracy on a dense, badly scaled problem; the oracle is the
60-digit solution of the unrotated problem (``mp_riccati.py``), rotated."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import mp_riccati as mpr  # noqa: E402
import test_paper_gains as paper  # noqa: E402
from excavator import lqg  # noqa: E402

TARGET = 1e-9


@pytest.fixture(scope="module")
def reference():
    A, B, _ = paper.paper_model()
    Q, R, _, _ = paper.weights()
    return mpr.lqr_mp(A, B, Q, R)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_rotated_paper_lqr_matches_extended_precision(seed, reference):
    A, B, _ = paper.paper_model()
    Q, R, _, _ = paper.weights()
    rng = np.random.default_rng(seed)
    T, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    At, Bt, Qt = T.T @ A @ T, T.T @ B, T.T @ Q @ T
    Qt = (Qt + Qt.T) / 2
    K, S, E = lqg.lqr(At, Bt, Qt, R)
    K_ref = reference.K @ T
    err = np.linalg.norm(K - K_ref) / np.linalg.norm(K_ref)
    assert err <= TARGET, f"seed {seed}: |K - K_ref| / |K_ref| = {err:.2e}"
    assert np.all(np.real(E) < 0)
