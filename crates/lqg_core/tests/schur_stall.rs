//! A delay-augmented filter whose error dynamics stall nalgebra's Schur iteration at every deflation tolerance:
//! the boom of the `realistic` machine identified without loop delays (its valve's own lag, 29.5 ms, is almost
//! three samples at 100 Hz, so the augmented model ends in a shift register). The design must come back with a
//! stable filter, checked here without eigenvalues: a stable filter's error dynamics drive any error to zero.

use lqg_core::delay::{c2d_delayed, dlqi_delayed};
use nalgebra::DMatrix;

#[test]
fn a_filter_whose_error_dynamics_stall_the_schur_iteration_is_still_designed_and_checked() {
    let (m, b, c, tau) = (
        0.0022463829284508157,
        0.07628552730696157,
        1.038113812569649,
        0.029538815429236143,
    );
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -c / m, -b / m]);
    let bm = DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / m]);
    let cm = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    let model = c2d_delayed(&a, &bm, &cm, 0.01, tau, 0.0).unwrap();
    let q = model
        .plant_weight(&DMatrix::from_diagonal(
            &nalgebra::DVector::from_column_slice(&[0.002f64.powi(-2), 0.1f64.powi(-2)]),
        ))
        .unwrap();
    let q_i = DMatrix::from_element(1, 1, 0.000335f64.powi(-2));
    let r = DMatrix::from_element(1, 1, 0.010705f64.powi(-2));
    let w = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 0.0603]);
    let v = DMatrix::from_element(1, 1, 1e-6);
    let design = dlqi_delayed(&model, &q, &q_i, &r, &a, &w, &v, None).expect("a design");
    // The filter's error e[k+1] = (I - M C) A e[k] dies out from any start.
    let e = &design.estimator;
    let n = e.a.nrows();
    let f = (DMatrix::identity(n, n) - &design.filter_gain * &e.c) * &e.a;
    let mut power = DMatrix::identity(n, n);
    for _ in 0..2000 {
        power = &f * power;
    }
    assert!(power.norm() < 1e-6, "{}", power.norm());
    assert!(design.estimator_radius < 1.0, "{}", design.estimator_radius);
}
