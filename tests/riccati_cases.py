"""CAREX / DAREX benchmark examples for the algebraic Riccati equations (plain data module).

Not collected by pytest (no ``test_`` prefix). Ported verbatim from SciPy 1.17's own test-suite,
``scipy/linalg/tests/test_solvers.py`` (``TestSolveContinuousAre``, ``TestSolveDiscreteAre``,
``test_solve_generalized_continuous_are``, ``test_solve_generalized_discrete_are``), with its
``min_decimal`` / ``max_tol`` tolerances (including the relaxations of gh-18012 and gh-20335) and
its knownfailure markers (CAREX 7, 12, 17, 19, 20). The larger examples are in
``tests/data/*.npz``, copied unchanged from ``scipy/linalg/tests/data/`` (SciPy is BSD-3-Clause
licensed, Copyright (c) 2001-2002 Enthought, Inc. 2003, SciPy Developers).

References (the examples use the collections' default parameters):
  [1] P. Benner, A. J. Laub, V. Mehrmann: "A Collection of Benchmark Examples for the Numerical
      Solution of Algebraic Riccati Equations I: Continuous-Time Case", Tech. Report SPC 95_22,
      Fak. f. Mathematik, TU Chemnitz-Zwickau (Germany), 1995. (SciPy's comment cites it as
      "II ... Continuous-Time Case, SPC 95_23"; CAREX is part I.)
  [2] P. Benner, A. J. Laub, V. Mehrmann: "A Collection of Benchmark Examples for the Numerical
      Solution of Algebraic Riccati Equations II: Discrete-Time Case", Tech. Report SPC 95_23,
      Fak. f. Mathematik, TU Chemnitz-Zwickau (Germany), 1995.
  [3] T. Gudmundsson, C. Kenney, A. J. Laub: "Scaling of the Discrete-Time Algebraic Riccati
      Equation to Enhance Stability of the Schur Solution Method", IEEE Trans. Aut. Cont. 37(4),
      1992.
  SLICOT routines BB01AD (CAREX) and BB02AD (DAREX) generate the same collections.

Equations (SciPy's conventions):
  CARE  A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S') + Q = 0
  DARE  A'XA - E'XE - (A'XB + S) (R + B'XB)^-1 (B'XA + S') + Q = 0

Tolerances, exactly as SciPy applies them:
  CARE: ``assert_array_almost_equal(res, 0, decimal=min_decimal)``, i.e.
        ``max|res| < 1.5 * 10**-min_decimal``.
  DARE: ``assert_allclose(res, 0, atol=max_tol)``.
The arrays keep SciPy's dtypes (some are integer; CAREX 18-20 store R and Q as uint8) and SciPy's
scalar R where it passes one: the solver under test must coerce them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.linalg import block_diag

DATA = Path(__file__).resolve().parent / "data"


def _load_data(name: str) -> dict[str, np.ndarray]:
    with np.load(DATA / name) as f:
        return dict(f.items())


@dataclass(frozen=True)
class AreCase:
    """One benchmark example. ``tol`` is SciPy's ``min_decimal`` (CARE) or ``max_tol`` (DARE)."""

    name: str
    A: object
    B: object
    Q: object
    R: object
    E: object = None
    S: object = None
    tol: float | int | None = None
    knownfailure: str | None = None

    @property
    def is_complex(self) -> bool:
        return any(
            np.iscomplexobj(np.asarray(m))
            for m in (self.A, self.B, self.Q, self.R)
            if m is not None
        )


_mat6 = _load_data("carex_6_data.npz")
_mat15 = _load_data("carex_15_data.npz")
_mat18 = _load_data("carex_18_data.npz")
_mat19 = _load_data("carex_19_data.npz")
_mat20 = _load_data("carex_20_data.npz")
_gendare = _load_data("gendare_20170120_data.npz")

# --------------------------------------------------------------------------------------------------
# CAREX 1-20: (a, b, q, r, knownfailure), SciPy's TestSolveContinuousAre.cases
# --------------------------------------------------------------------------------------------------
_carex = [
    # carex #1
    (np.diag([1.0], 1), np.array([[0], [1]]), block_diag(1.0, 2.0), 1, None),
    # carex #2
    (
        np.array([[4, 3], [-4.5, -3.5]]),
        np.array([[1], [-1]]),
        np.array([[9, 6], [6, 4.0]]),
        1,
        None,
    ),
    # carex #3
    (
        np.array(
            [
                [0, 1, 0, 0],
                [0, -1.89, 0.39, -5.53],
                [0, -0.034, -2.98, 2.43],
                [0.034, -0.0011, -0.99, -0.21],
            ]
        ),
        np.array([[0, 0], [0.36, -1.6], [-0.95, -0.032], [0.03, 0]]),
        np.array(
            [
                [2.313, 2.727, 0.688, 0.023],
                [2.727, 4.271, 1.148, 0.323],
                [0.688, 1.148, 0.313, 0.102],
                [0.023, 0.323, 0.102, 0.083],
            ]
        ),
        np.eye(2),
        None,
    ),
    # carex #4
    (
        np.array(
            [
                [-0.991, 0.529, 0, 0, 0, 0, 0, 0],
                [0.522, -1.051, 0.596, 0, 0, 0, 0, 0],
                [0, 0.522, -1.118, 0.596, 0, 0, 0, 0],
                [0, 0, 0.522, -1.548, 0.718, 0, 0, 0],
                [0, 0, 0, 0.922, -1.64, 0.799, 0, 0],
                [0, 0, 0, 0, 0.922, -1.721, 0.901, 0],
                [0, 0, 0, 0, 0, 0.922, -1.823, 1.021],
                [0, 0, 0, 0, 0, 0, 0.922, -1.943],
            ]
        ),
        np.array(
            [
                [3.84, 4.00, 37.60, 3.08, 2.36, 2.88, 3.08, 3.00],
                [-2.88, -3.04, -2.80, -2.32, -3.32, -3.82, -4.12, -3.96],
            ]
        ).T
        * 0.001,
        np.array(
            [
                [1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.1],
                [0.0, 1.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
                [0.0, 0.0, 1.0, 0.0, 0.0, 0.5, 0.0, 0.0],
                [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
                [0.5, 0.1, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
                [0.0, 0.0, 0.5, 0.0, 0.0, 0.1, 0.0, 0.0],
                [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0],
                [0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1],
            ]
        ),
        np.eye(2),
        None,
    ),
    # carex #5
    (
        np.array(
            [
                [-4.019, 5.120, 0.0, 0.0, -2.082, 0.0, 0.0, 0.0, 0.870],
                [-0.346, 0.986, 0.0, 0.0, -2.340, 0.0, 0.0, 0.0, 0.970],
                [-7.909, 15.407, -4.069, 0.0, -6.450, 0.0, 0.0, 0.0, 2.680],
                [-21.816, 35.606, -0.339, -3.870, -17.800, 0.0, 0.0, 0.0, 7.390],
                [-60.196, 98.188, -7.907, 0.340, -53.008, 0.0, 0.0, 0.0, 20.400],
                [0, 0, 0, 0, 94.000, -147.200, 0.0, 53.200, 0.0],
                [0, 0, 0, 0, 0, 94.000, -147.200, 0, 0],
                [0, 0, 0, 0, 0, 12.800, 0.000, -31.600, 0],
                [0, 0, 0, 0, 12.800, 0.000, 0.000, 18.800, -31.600],
            ]
        ),
        np.array(
            [
                [0.010, -0.011, -0.151],
                [0.003, -0.021, 0.000],
                [0.009, -0.059, 0.000],
                [0.024, -0.162, 0.000],
                [0.068, -0.445, 0.000],
                [0.000, 0.000, 0.000],
                [0.000, 0.000, 0.000],
                [0.000, 0.000, 0.000],
                [0.000, 0.000, 0.000],
            ]
        ),
        np.eye(9),
        np.eye(3),
        None,
    ),
    # carex #6
    (_mat6["A"], _mat6["B"], _mat6["Q"], _mat6["R"], None),
    # carex #7
    (
        np.array([[1, 0], [0, -2.0]]),
        np.array([[1e-6], [0]]),
        np.ones((2, 2)),
        1.0,
        "Bad residual accuracy",
    ),
    # carex #8
    (
        block_diag(-0.1, -0.02),
        np.array([[0.100, 0.000], [0.001, 0.010]]),
        np.array([[100, 1000], [1000, 10000]]),
        np.ones((2, 2)) + block_diag(1e-6, 0),
        None,
    ),
    # carex #9
    (np.array([[0, 1e6], [0, 0]]), np.array([[0], [1.0]]), np.eye(2), 1.0, None),
    # carex #10
    (
        np.array([[1.0000001, 1], [1.0, 1.0000001]]),
        np.eye(2),
        np.eye(2),
        np.eye(2),
        None,
    ),
    # carex #11
    (
        np.array([[3, 1.0], [4, 2]]),
        np.array([[1], [1]]),
        np.array([[-11, -5], [-5, -2.0]]),
        1.0,
        None,
    ),
    # carex #12
    (
        np.array(
            [
                [7000000.0, 2000000.0, -0.0],
                [2000000.0, 6000000.0, -2000000.0],
                [0.0, -2000000.0, 5000000.0],
            ]
        )
        / 3,
        np.eye(3),
        np.array([[1.0, -2.0, -2.0], [-2.0, 1.0, -2.0], [-2.0, -2.0, 1.0]])
        .dot(np.diag([1e-6, 1, 1e6]))
        .dot(np.array([[1.0, -2.0, -2.0], [-2.0, 1.0, -2.0], [-2.0, -2.0, 1.0]]))
        / 9,
        np.eye(3) * 1e6,
        "Bad Residual Accuracy",
    ),
    # carex #13
    (
        np.array(
            [
                [0, 0.4, 0, 0],
                [0, 0, 0.345, 0],
                [0, -0.524e6, -0.465e6, 0.262e6],
                [0, 0, 0, -1e6],
            ]
        ),
        np.array([[0, 0, 0, 1e6]]).T,
        np.diag([1, 0, 1, 0]),
        1.0,
        None,
    ),
    # carex #14
    (
        np.array([[-1e-6, 1, 0, 0], [-1, -1e-6, 0, 0], [0, 0, 1e-6, 1], [0, 0, -1, 1e-6]]),
        np.ones((4, 1)),
        np.ones((4, 4)),
        1.0,
        None,
    ),
    # carex #15
    (_mat15["A"], _mat15["B"], _mat15["Q"], _mat15["R"], None),
    # carex #16
    (
        np.eye(64, 64, k=-1)
        + np.eye(64, 64) * (-2.0)
        + np.rot90(block_diag(1, np.zeros((62, 62)), 1))
        + np.eye(64, 64, k=1),
        np.eye(64),
        np.eye(64),
        np.eye(64),
        None,
    ),
    # carex #17
    (
        np.diag(np.ones((20,)), 1),
        np.flipud(np.eye(21, 1)),
        np.eye(21, 1) * np.eye(21, 1).T,
        1,
        "Bad Residual Accuracy",
    ),
    # carex #18
    (_mat18["A"], _mat18["B"], _mat18["Q"], _mat18["R"], None),
    # carex #19
    (_mat19["A"], _mat19["B"], _mat19["Q"], _mat19["R"], "Bad Residual Accuracy"),
    # carex #20
    (_mat20["A"], _mat20["B"], _mat20["Q"], _mat20["R"], "Bad Residual Accuracy"),
]

# SciPy: "the number of decimals that agrees with zero matrix when the solution x is plugged in to
# the equation"; None for the known failures.
CAREX_MIN_DECIMAL = (
    14,
    12,
    13,
    14,
    11,
    6,
    None,
    5,
    7,
    14,
    14,
    None,
    9,
    14,
    13,
    14,
    None,
    12,
    None,
    None,
)

CAREX = [
    AreCase(f"CAREX {j + 1}", a, b, q, r, tol=dec, knownfailure=kf)
    for j, ((a, b, q, r, kf), dec) in enumerate(zip(_carex, CAREX_MIN_DECIMAL, strict=True))
]

# The five examples SciPy marks as known failures ("Bad residual accuracy").
CAREX_KNOWN_FAILURES = [c for c in CAREX if c.knownfailure]
assert [c.name for c in CAREX_KNOWN_FAILURES] == [
    "CAREX 7",
    "CAREX 12",
    "CAREX 17",
    "CAREX 19",
    "CAREX 20",
]

# --------------------------------------------------------------------------------------------------
# DARE: SciPy's TestSolveDiscreteAre.cases. Test cases 0-3 are SciPy's own (three complex, gh-2251);
# test cases 4-18 are DAREX 1-15.
# --------------------------------------------------------------------------------------------------
_dare = [
    # TEST CASE 0 : Complex a; real b, q, r
    (
        np.array([[2, 1 - 2j], [0, -3j]]),
        np.array([[0], [1]]),
        np.array([[1, 0], [0, 2]]),
        np.array([[1]]),
        None,
    ),
    # TEST CASE 1 : Real a, q, r; complex b
    (
        np.array([[2, 1], [0, -1]]),
        np.array([[-2j], [1j]]),
        np.array([[1, 0], [0, 2]]),
        np.array([[1]]),
        None,
    ),
    # TEST CASE 2 : Real a, b; complex q, r
    (
        np.array([[3, 1], [0, -1]]),
        np.array([[1, 2], [1, 3]]),
        np.array([[1, 1 + 1j], [1 - 1j, 2]]),
        np.array([[2, -2j], [2j, 3]]),
        None,
    ),
    # TEST CASE 3 : User-reported gh-2251 (Trac #1732)
    (
        np.array(
            [
                [0.63399379, 0.54906824, 0.76253406],
                [0.5404729, 0.53745766, 0.08731853],
                [0.27524045, 0.84922129, 0.4681622],
            ]
        ),
        np.array([[0.96861695], [0.05532739], [0.78934047]]),
        np.eye(3),
        np.eye(1),
        None,
    ),
    # TEST CASE 4 : darex #1
    (
        np.array([[4, 3], [-4.5, -3.5]]),
        np.array([[1], [-1]]),
        np.array([[9, 6], [6, 4]]),
        np.array([[1]]),
        None,
    ),
    # TEST CASE 5 : darex #2
    (
        np.array([[0.9512, 0], [0, 0.9048]]),
        np.array([[4.877, 4.877], [-1.1895, 3.569]]),
        np.array([[0.005, 0], [0, 0.02]]),
        np.array([[1 / 3, 0], [0, 3]]),
        None,
    ),
    # TEST CASE 6 : darex #3
    (
        np.array([[2, -1], [1, 0]]),
        np.array([[1], [0]]),
        np.array([[0, 0], [0, 1]]),
        np.array([[0]]),
        None,
    ),
    # TEST CASE 7 : darex #4 (skipped the gen. Ric. term S)
    (
        np.array([[0, 1], [0, -1]]),
        np.array([[1, 0], [2, 1]]),
        np.array([[-4, -4], [-4, 7]]) * (1 / 11),
        np.array([[9, 3], [3, 1]]),
        None,
    ),
    # TEST CASE 8 : darex #5
    (
        np.array([[0, 1], [0, 0]]),
        np.array([[0], [1]]),
        np.array([[1, 2], [2, 4]]),
        np.array([[1]]),
        None,
    ),
    # TEST CASE 9 : darex #6
    (
        np.array(
            [
                [0.998, 0.067, 0, 0],
                [-0.067, 0.998, 0, 0],
                [0, 0, 0.998, 0.153],
                [0, 0, -0.153, 0.998],
            ]
        ),
        np.array([[0.0033, 0.0200], [0.1000, -0.0007], [0.0400, 0.0073], [-0.0028, 0.1000]]),
        np.array(
            [
                [1.87, 0, 0, -0.244],
                [0, 0.744, 0.205, 0],
                [0, 0.205, 0.589, 0],
                [-0.244, 0, 0, 1.048],
            ]
        ),
        np.eye(2),
        None,
    ),
    # TEST CASE 10 : darex #7
    (
        np.array(
            [
                [0.984750, -0.079903, 0.0009054, -0.0010765],
                [0.041588, 0.998990, -0.0358550, 0.0126840],
                [-0.546620, 0.044916, -0.3299100, 0.1931800],
                [2.662400, -0.100450, -0.9245500, -0.2632500],
            ]
        ),
        np.array(
            [
                [0.0037112, 0.0007361],
                [-0.0870510, 9.3411e-6],
                [-1.198440, -4.1378e-4],
                [-3.192700, 9.2535e-4],
            ]
        ),
        np.eye(4) * 1e-2,
        np.eye(2),
        None,
    ),
    # TEST CASE 11 : darex #8
    (
        np.array(
            [
                [-0.6000000, -2.2000000, -3.6000000, -5.4000180],
                [1.0000000, 0.6000000, 0.8000000, 3.3999820],
                [0.0000000, 1.0000000, 1.8000000, 3.7999820],
                [0.0000000, 0.0000000, 0.0000000, -0.9999820],
            ]
        ),
        np.array(
            [
                [1.0, -1.0, -1.0, -1.0],
                [0.0, 1.0, -1.0, -1.0],
                [0.0, 0.0, 1.0, -1.0],
                [0.0, 0.0, 0.0, 1.0],
            ]
        ),
        np.array([[2, 1, 3, 6], [1, 2, 2, 5], [3, 2, 6, 11], [6, 5, 11, 22]]),
        np.eye(4),
        None,
    ),
    # TEST CASE 12 : darex #9
    (
        np.array(
            [
                [95.4070, 1.9643, 0.3597, 0.0673, 0.0190],
                [40.8490, 41.3170, 16.0840, 4.4679, 1.1971],
                [12.2170, 26.3260, 36.1490, 15.9300, 12.3830],
                [4.1118, 12.8580, 27.2090, 21.4420, 40.9760],
                [0.1305, 0.5808, 1.8750, 3.6162, 94.2800],
            ]
        )
        * 0.01,
        np.array(
            [
                [0.0434, -0.0122],
                [2.6606, -1.0453],
                [3.7530, -5.5100],
                [3.6076, -6.6000],
                [0.4617, -0.9148],
            ]
        )
        * 0.01,
        np.eye(5),
        np.eye(2),
        None,
    ),
    # TEST CASE 13 : darex #10
    (
        np.kron(np.eye(2), np.diag([1, 1], k=1)),
        np.kron(np.eye(2), np.array([[0], [0], [1]])),
        np.array(
            [
                [1, 1, 0, 0, 0, 0],
                [1, 1, 0, 0, 0, 0],
                [0, 0, 0, 0, 0, 0],
                [0, 0, 0, 1, -1, 0],
                [0, 0, 0, -1, 1, 0],
                [0, 0, 0, 0, 0, 0],
            ]
        ),
        np.array([[3, 0], [0, 1]]),
        None,
    ),
    # TEST CASE 14 : darex #11
    (
        0.001
        * np.array(
            [
                [870.1, 135.0, 11.59, 0.5014, -37.22, 0.3484, 0, 4.242, 7.249],
                [76.55, 897.4, 12.72, 0.5504, -40.16, 0.3743, 0, 4.53, 7.499],
                [-127.2, 357.5, 817, 1.455, -102.8, 0.987, 0, 11.85, 18.72],
                [-363.5, 633.9, 74.91, 796.6, -273.5, 2.653, 0, 31.72, 48.82],
                [-960, 1645.9, -128.9, -5.597, 71.42, 7.108, 0, 84.52, 125.9],
                [-664.4, 112.96, -88.89, -3.854, 84.47, 13.6, 0, 144.3, 101.6],
                [-410.2, 693, -54.71, -2.371, 66.49, 12.49, 0.1063, 99.97, 69.67],
                [-179.9, 301.7, -23.93, -1.035, 60.59, 22.16, 0, 213.9, 35.54],
                [-345.1, 580.4, -45.96, -1.989, 105.6, 19.86, 0, 219.1, 215.2],
            ]
        ),
        np.array(
            [
                [4.7600, -0.5701, -83.6800],
                [0.8790, -4.7730, -2.7300],
                [1.4820, -13.1200, 8.8760],
                [3.8920, -35.1300, 24.8000],
                [10.3400, -92.7500, 66.8000],
                [7.2030, -61.5900, 38.3400],
                [4.4540, -36.8300, 20.2900],
                [1.9710, -15.5400, 6.9370],
                [3.7730, -30.2800, 14.6900],
            ]
        )
        * 0.001,
        np.diag([50, 0, 0, 0, 50, 0, 0, 0, 0]),
        np.eye(3),
        None,
    ),
    # TEST CASE 15 : darex #12 - numerically least accurate example
    (
        np.array([[0, 1e6], [0, 0]]),
        np.array([[0], [1]]),
        np.eye(2),
        np.array([[1]]),
        None,
    ),
    # TEST CASE 16 : darex #13
    (
        np.array([[16, 10, -2], [10, 13, -8], [-2, -8, 7]]) * (1 / 9),
        np.eye(3),
        1e6 * np.eye(3),
        1e6 * np.eye(3),
        None,
    ),
    # TEST CASE 17 : darex #14
    (
        np.array([[1 - 1 / 1e8, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]),
        np.array([[1e-08], [0], [0], [0]]),
        np.diag([0, 0, 0, 1]),
        np.array([[0.25]]),
        None,
    ),
    # TEST CASE 18 : darex #15
    (np.eye(100, k=1), np.flipud(np.eye(100, 1)), np.eye(100), np.array([[1]]), None),
]

_DARE_NAMES = [
    "SciPy complex A",
    "SciPy complex B",
    "SciPy complex Q, R",
    "SciPy gh-2251",
] + [f"DAREX {k}" for k in range(1, 16)]

DAREX_MIN_DECIMAL = (
    12,
    14,
    13,
    14,
    13,
    16,
    18,
    14,
    14,
    13,
    14,
    13,
    13,
    14,
    12,
    2,
    4,
    6,
    10,
)
_max_tol = [1.5 * 10**-ind for ind in DAREX_MIN_DECIMAL]
_max_tol[11] = 2.5e-13  # relaxed in gh-18012 after bump to OpenBLAS
_max_tol[15] = 2.0e-2  # relaxed in gh-20335 (linux-aarch64, OpenBLAS from ubuntu jammy)
_max_tol[16] = 2.0e-4  # relaxed in gh-20335 (OpenBLAS 3.20 on ubuntu jammy)
DAREX_MAX_TOL = tuple(_max_tol)

DARE_CASES = [
    AreCase(name, a, b, q, r, tol=tol, knownfailure=kf)
    for name, (a, b, q, r, kf), tol in zip(_DARE_NAMES, _dare, DAREX_MAX_TOL, strict=True)
]
DAREX = [c for c in DARE_CASES if c.name.startswith("DAREX")]
DARE_REAL = [c for c in DARE_CASES if not c.is_complex]
DARE_COMPLEX = [c for c in DARE_CASES if c.is_complex]
assert len(DAREX) == 15 and len(DARE_COMPLEX) == 3

# --------------------------------------------------------------------------------------------------
# Generalized equations (descriptor E and cross term S): test_solve_generalized_continuous_are /
# test_solve_generalized_discrete_are. "Two random examples differ by s term in the absence of any
# literature for demanding examples", plus a user-reported DARE (SciPy PR-6616, 20-Jan-2017) with
# E None and S given.
# --------------------------------------------------------------------------------------------------
_gA = np.array(
    [
        [2.769230e-01, 8.234578e-01, 9.502220e-01],
        [4.617139e-02, 6.948286e-01, 3.444608e-02],
        [9.713178e-02, 3.170995e-01, 4.387444e-01],
    ]
)
_gB = np.array(
    [
        [3.815585e-01, 1.868726e-01],
        [7.655168e-01, 4.897644e-01],
        [7.951999e-01, 4.455862e-01],
    ]
)
_gE = np.array(
    [
        [6.463130e-01, 2.760251e-01, 1.626117e-01],
        [7.093648e-01, 6.797027e-01, 1.189977e-01],
        [7.546867e-01, 6.550980e-01, 4.983641e-01],
    ]
)

# CARE: min_decimal = (10, 10)
GENERALIZED_CARE = [
    AreCase(
        "GCARE 1 (S = 0)",
        _gA,
        _gB,
        np.eye(3),
        np.eye(2),
        E=_gE,
        S=np.zeros((3, 2)),
        tol=10,
    ),
    AreCase(
        "GCARE 2 (S = 1)",
        _gA,
        _gB,
        np.eye(3),
        np.eye(2),
        E=_gE,
        S=np.ones((3, 2)),
        tol=10,
    ),
]

# DARE: max_atol = (1.5e-11, 1.5e-11, 3.5e-16)
GENERALIZED_DARE = [
    AreCase(
        "GDARE 1 (S = 0)",
        _gA,
        _gB,
        np.eye(3),
        np.eye(2),
        E=_gE,
        S=np.zeros((3, 2)),
        tol=1.5e-11,
    ),
    AreCase(
        "GDARE 2 (S = 1)",
        _gA,
        _gB,
        np.eye(3),
        np.eye(2),
        E=_gE,
        S=np.ones((3, 2)),
        tol=1.5e-11,
    ),
    AreCase(
        "GDARE 20170120 (E None, S given)",
        _gendare["A"],
        _gendare["B"],
        _gendare["Q"],
        _gendare["R"],
        E=None,
        S=_gendare["S"],
        tol=3.5e-16,
    ),
]
