//! The paper's model (Table 1) and section 4's weights, shared by the integration tests and the
//! benches (`#[path]`-included; not every user needs every item).

#![allow(dead_code)]

use lqg_core::{c2d, FixedKalmanFilter};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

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

/// A fixed-size copy of a dynamic matrix of that shape.
pub fn fixed<const R: usize, const C: usize>(m: &DMatrix<f64>) -> SMatrix<f64, R, C> {
    SMatrix::<f64, R, C>::from_column_slice(m.as_slice())
}

/// The paper's filter at 1 kHz: the model sampled by ZOH, W = 0.1 I and V = 0.02 I taken as the
/// discrete covariances, P0 = 0.01 I, x0 = 0; the fixed-size filter and its (Ad, Bd, C, W, V, P0).
pub fn paper_filter() -> (FixedKalmanFilter<6, 3, 3>, [DMatrix<f64>; 6]) {
    let (a, b, c) = paper_model();
    let (ad, bd) = c2d(&a, &b, 1e-3).expect("c2d");
    let (w, v) = (paper_w(), paper_v());
    let p0 = DMatrix::<f64>::identity(6, 6) * 1e-2;
    let filter = FixedKalmanFilter::<6, 3, 3>::new(
        fixed(&ad),
        fixed(&bd),
        fixed(&c),
        fixed(&w),
        fixed(&v),
        SVector::zeros(),
        fixed(&p0),
    )
    .expect("fixed filter");
    (filter, [ad, bd, c, w, v, p0])
}
