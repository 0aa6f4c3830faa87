//! LQG tracking controllers: exact tracking of a model-consistent reference, and recovery from
//! an initial estimation error.

use lqg_core::{c2d, ContinuousLqg, DiscreteLqg};
use nalgebra::{DMatrix, DVector};

fn joint() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let (m, b, c) = (1.1285e-4, 0.020057, 1.0);
    (
        DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -c / m, -b / m]),
        DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / m]),
        DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
    )
}

fn weights() -> [DMatrix<f64>; 4] {
    [
        DMatrix::from_diagonal(&DVector::from_vec(vec![1.5, 5e-4])),
        DMatrix::from_element(1, 1, 1e-5),
        DMatrix::identity(2, 2) * 0.1,
        DMatrix::from_element(1, 1, 0.02),
    ]
}

#[test]
fn discrete_lqg_tracks_a_model_consistent_reference_exactly() {
    let (a, b, c) = joint();
    let [q, r, w, v] = weights();
    let dt = 1e-3;
    let (mut ctrl, design) = DiscreteLqg::design(&a, &b, &c, &q, &r, &w, &v, dt).unwrap();
    assert!(design.regulator_eigenvalues.iter().all(|l| l.norm() < 1.0));
    // The reference: the model driven by a smooth input.
    let steps = 400;
    let mut x_ref = vec![DVector::zeros(2)];
    for k in 0..steps {
        let v = DVector::from_element(1, 0.1 * (k as f64 * dt * 7.0).sin());
        let next = &design.ad * &x_ref[k] + &design.bd * v;
        x_ref.push(next);
    }
    let mut x = DVector::zeros(2);
    ctrl.reset(&x).unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..steps {
        let y = &c * &x;
        let u_ff = ctrl.feedforward(&x_ref[k], &x_ref[k + 1]);
        let u = ctrl.step(&y, &x_ref[k], &u_ff);
        x = &design.ad * &x + &design.bd * u;
        worst = worst.max((&x - &x_ref[k + 1]).norm());
    }
    assert!(worst < 1e-12, "worst tracking error {worst}");
}

#[test]
fn continuous_lqg_recovers_from_an_estimation_error() {
    let (a, b, c) = joint();
    let [q, r, w, v] = weights();
    // The regulator's fastest pole is near -7e4 rad/s: simulate the plant by its exact ZOH at a
    // step that resolves it.
    let dt = 1e-6;
    let mut ctrl = ContinuousLqg::design(&a, &b, &c, &q, &r, &w, &v, dt).unwrap();
    let (ad, bd) = c2d(&a, &b, dt).unwrap();
    let mut x = DVector::from_vec(vec![0.05, 0.0]);
    ctrl.reset(&DVector::zeros(2)).unwrap();
    let x_ref = DVector::zeros(2);
    let u_ff = ctrl.feedforward(&x_ref, &DVector::zeros(2));
    for _ in 0..200_000 {
        let y = &c * &x;
        let u = ctrl.control(&x_ref, &u_ff);
        ctrl.advance(&u, &y);
        x = &ad * &x + &bd * &u;
    }
    assert!(x.norm() < 1e-6, "state after 0.2 s: {x}");
    assert!((ctrl.x_hat() - &x).norm() < 1e-6);
}

#[test]
fn gains_of_the_wrong_shape_are_named() {
    let (a, b, c) = joint();
    let k = DMatrix::zeros(2, 2);
    let l = DMatrix::zeros(2, 1);
    let err = ContinuousLqg::new(&a, &b, &c, &k, &l, 1e-3).unwrap_err();
    assert!(err.to_string().starts_with("K "), "{err}");
}
