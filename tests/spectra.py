"""Comparison of eigenvalue sets for the LQG tests."""

from __future__ import annotations

import numpy as np


def assert_same_spectrum(E, E_ref, rtol=1e-9, atol=1e-12):
    """Equal spectra: each reference eigenvalue is matched to the nearest unused eigenvalue."""
    E = list(np.asarray(E, dtype=complex).ravel())
    E_ref = np.asarray(E_ref, dtype=complex).ravel()
    assert len(E) == len(E_ref)
    for lam in E_ref:
        k = int(np.argmin([abs(mu - lam) for mu in E]))
        assert abs(E[k] - lam) <= atol + rtol * abs(lam), (E[k], lam)
        E.pop(k)
