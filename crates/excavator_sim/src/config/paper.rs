//! Owns `[paper]`: the paper's identified model (Table 1), design weights and printed gains. Data for the
//! controller design and the reports; the plant does not read it.

use serde::{Deserialize, Serialize};

use super::schema::{number, table, Bound, Key};

/// The paper's identified model, design weights and printed gains (data for Python; the plant ignores it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Paper {
    pub table1: Table1,
    pub design: Design,
}

/// One joint's linear model 1 / (m s^2 + b s + c).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointModel {
    pub m: f64,
    pub b: f64,
    pub c: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table1 {
    pub boom: JointModel,
    pub stick: JointModel,
    pub bucket: JointModel,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Design {
    pub Q_diag: [f64; 6],
    pub R_diag: [f64; 3],
    pub W_diag: [f64; 6],
    pub V_diag: [f64; 3],
    pub K_printed: [[f64; 6]; 3],
    pub L_printed_column_entries: [[f64; 2]; 3],
}

/// Coefficients of a joint model: positive (a model with a zero coefficient is not the paper's second-order
/// joint), and up to 1e6, ten orders above Table 1's m of 1e-4.
const COEFFICIENT: Bound = Bound::Positive(1e-12, 1e6);
/// Diagonal weights and covariances: non-negative (the Riccati solvers check definiteness), up to 1e12.
const WEIGHT: Bound = Bound::Range(0.0, 1e12);

#[rustfmt::skip]
const JOINT_MODEL: &[Key] = &[
    number("m", "", COEFFICIENT, "the s^2 coefficient"),
    number("b", "", COEFFICIENT, "the s coefficient"),
    number("c", "", COEFFICIENT, "the constant coefficient (the inverse DC gain)"),
];

#[rustfmt::skip]
pub const PAPER: Key = table(
    "paper",
    "The paper's identified model, design weights and printed gains (optional; the controller design and the \
     reports read it, the plant does not).",
    &[
        table(
            "table1",
            "Table 1: each joint's identified model 1 / (m s^2 + b s + c), desired to actual angle.",
            &[
                table("boom", "The boom joint.", JOINT_MODEL),
                table("stick", "The stick joint.", JOINT_MODEL),
                table("bucket", "The bucket joint.", JOINT_MODEL),
            ],
        ),
        table(
            "design",
            "The LQG design of section 4: diagonal weights and covariances, and the gains the paper prints.",
            &[
                number("Q_diag", "", WEIGHT, "state weights of the regulator, order (q1, qd1, q2, qd2, q3, qd3)"),
                number("R_diag", "", WEIGHT, "input weights of the regulator"),
                number("W_diag", "", WEIGHT, "process noise covariance of the Kalman design"),
                number("V_diag", "", WEIGHT, "measurement noise covariance of the Kalman design"),
                number("K_printed", "", Bound::Finite, "the regulator gain as printed (3 x 6)"),
                number(
                    "L_printed_column_entries",
                    "",
                    Bound::Finite,
                    "the nonzero entries of each column of the printed Kalman gain (angle row, rate row)",
                ),
            ],
        ),
    ],
);
