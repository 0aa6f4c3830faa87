//! The paper's model (Table 1) and section 4's weights, shared by the integration tests and the
//! benches (`#[path]`-included; not every user needs every item).

#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};

/// Table 1 of the paper: (m, b, c) per joint (boom, stick, bucket).
pub const TABLE1: [(f64, f64, f64); 3] = [
    (1.1285e-4, 0.020057, 1.0),
    (1.0065e-4, 0.020011, 1.0),
    (1.0001e-4, 0.020000, 1.0),
];

/// The paper's continuous model (A, B, C): states [th1, w1, th2, w2, th3, w3].
pub fn paper_model() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::zeros(6, 6);
    let mut b = DMatrix::zeros(6, 3);
    let mut c = DMatrix::zeros(3, 6);
    for (j, (m, damping, stiffness)) in TABLE1.iter().enumerate() {
        a[(2 * j, 2 * j + 1)] = 1.0;
        a[(2 * j + 1, 2 * j)] = -stiffness / m;
        a[(2 * j + 1, 2 * j + 1)] = -damping / m;
        b[(2 * j + 1, j)] = 1.0 / m;
        c[(j, 2 * j)] = 1.0;
    }
    (a, b, c)
}

pub fn diag(values: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(values))
}

/// Section 4 of the paper: Q, R (regulator) and W, V (estimator).
pub fn paper_q() -> DMatrix<f64> {
    diag(&[1.5, 5e-4, 1.5, 5e-4, 2.0, 2e-4])
}
pub fn paper_r() -> DMatrix<f64> {
    diag(&[1e-5; 3])
}
pub fn paper_w() -> DMatrix<f64> {
    diag(&[0.1; 6])
}
pub fn paper_v() -> DMatrix<f64> {
    diag(&[0.02; 3])
}
