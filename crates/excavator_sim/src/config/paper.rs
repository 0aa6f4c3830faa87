//! Owns `[paper]`: the paper's identified model (Table 1), design weights and printed gains. Data for the
//! controller design and the reports; the plant does not read it.

use super::machine::{joint_keys, Joints};
use super::schema::{section, Bound, Key};

/// Coefficients of a joint model: positive (a model with a zero coefficient is not the paper's second-order
/// joint), and up to 1e6, ten orders above Table 1's m of 1e-4.
const COEFFICIENT: Bound = Bound::Positive(1e-12, 1e6);
/// Diagonal weights and covariances: non-negative (the Riccati solvers check definiteness), up to 1e12.
const WEIGHT: Bound = Bound::Range(0.0, 1e12);
/// The gains as printed: data for comparison, any finite number.
const PRINTED: Bound = Bound::Finite;

section! {
    /// The paper's identified model, design weights and printed gains (optional; the controller design and the
    /// reports read it, the plant does not).
    pub struct Paper {
        /// Table 1: each joint's identified model 1 / (m s^2 + b s + c), desired to actual angle.
        pub table1: Table1 = table(Table1::KEYS),
        /// The LQG design of section 4: diagonal weights and covariances, and the gains the paper prints.
        pub design: Design = table(Design::KEYS),
    }
}

section! {
    /// One joint's linear model 1 / (m s^2 + b s + c).
    #[derive(Copy)]
    pub struct JointModel {
        /// the s^2 coefficient
        pub m: f64 = number("", COEFFICIENT),
        /// the s coefficient
        pub b: f64 = number("", COEFFICIENT),
        /// the constant coefficient (the inverse DC gain)
        pub c: f64 = number("", COEFFICIENT),
    }
}

/// Table 1 of the paper, one model per joint.
pub type Table1 = Joints<JointModel>;

impl Table1 {
    pub const KEYS: &'static [Key] = &joint_keys(
        ["The boom joint.", "The stick joint.", "The bucket joint."],
        JointModel::KEYS,
        JointModel::KEYS,
    );
}

section! {
    /// The paper's LQG design data: weights, covariances and the printed gains.
    #[allow(non_snake_case)]
    pub struct Design {
        /// state weights of the regulator, order (q1, qd1, q2, qd2, q3, qd3)
        pub Q_diag: [f64; 6] = number("", WEIGHT),
        /// input weights of the regulator
        pub R_diag: [f64; 3] = number("", WEIGHT),
        /// process noise covariance of the Kalman design
        pub W_diag: [f64; 6] = number("", WEIGHT),
        /// measurement noise covariance of the Kalman design
        pub V_diag: [f64; 3] = number("", WEIGHT),
        /// the regulator gain as printed (3 x 6)
        pub K_printed: [[f64; 6]; 3] = number("", PRINTED),
        /// the nonzero entries of each column of the printed Kalman gain (angle row, rate row)
        pub L_printed_column_entries: [[f64; 2]; 3] = number("", PRINTED),
    }
}
