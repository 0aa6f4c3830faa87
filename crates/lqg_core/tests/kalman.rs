//! Kalman filters: the fixed-size filter agrees with the dynamic one, the covariance converges
//! to the steady state of `dlqe`, and a scalar case by hand.

use lqg_core::{dlqe, FixedKalmanFilter, KalmanFilter, SteadyStateKalmanFilter};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

type Model = (
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
);

fn model() -> Model {
    let a = DMatrix::from_row_slice(3, 3, &[0.9, 0.1, 0.0, -0.2, 0.8, 0.1, 0.0, 0.05, 0.95]);
    let b = DMatrix::from_row_slice(3, 2, &[0.0, 1.0, 1.0, 0.0, 0.5, 0.5]);
    let c = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let w = DMatrix::from_diagonal(&DVector::from_vec(vec![0.01, 0.02, 0.01]));
    let v = DMatrix::from_diagonal(&DVector::from_vec(vec![0.1, 0.05]));
    (a, b, c, w, v)
}

#[test]
fn scalar_filter_by_hand() {
    let m = |v: f64| DMatrix::from_element(1, 1, v);
    let mut kf =
        KalmanFilter::new(m(1.0), m(1.0), m(1.0), m(0.5), m(2.0), None, Some(m(1.0))).unwrap();
    kf.predict(&DVector::from_element(1, 1.0)).unwrap();
    // x = 1, P = 1.5; K = 1.5 / 3.5; x = 1 + K (3 - 1); P = (1 - K)^2 1.5 + K^2 2.
    assert!((kf.p()[(0, 0)] - 1.5).abs() < 1e-15);
    kf.update(&DVector::from_element(1, 3.0)).unwrap();
    let k = 1.5 / 3.5;
    assert!((kf.x()[0] - (1.0 + 2.0 * k)).abs() < 1e-15);
    let p = (1.0 - k) * (1.0 - k) * 1.5 + k * k * 2.0;
    assert!((kf.p()[(0, 0)] - p).abs() < 1e-15);
}

#[test]
fn covariance_converges_to_dlqe_prior() {
    let (a, b, c, w, v) = model();
    let identity = DMatrix::identity(3, 3);
    let steady = dlqe(&a, &identity, &c, &w, &v, None).unwrap();
    let mut kf =
        KalmanFilter::new(a, b, c, w, v, None, Some(DMatrix::identity(3, 3) * 10.0)).unwrap();
    for _ in 0..500 {
        kf.update(&DVector::zeros(2)).unwrap();
        kf.predict(&DVector::zeros(2)).unwrap();
    }
    assert!((kf.p() - &steady.prior_covariance).norm() < 1e-12 * steady.prior_covariance.norm());
}

#[test]
fn fixed_size_filter_matches_dynamic_filter() {
    let (a, b, c, w, v) = model();
    let p0 = DMatrix::identity(3, 3);
    let mut dynamic = KalmanFilter::new(
        a.clone(),
        b.clone(),
        c.clone(),
        w.clone(),
        v.clone(),
        None,
        Some(p0),
    )
    .unwrap();
    let mut fixed = FixedKalmanFilter::<3, 2, 2>::new(
        SMatrix::from_column_slice(a.as_slice()),
        SMatrix::from_column_slice(b.as_slice()),
        SMatrix::from_column_slice(c.as_slice()),
        SMatrix::from_column_slice(w.as_slice()),
        SMatrix::from_column_slice(v.as_slice()),
        SVector::zeros(),
        SMatrix::identity(),
    )
    .unwrap();
    for k in 0..50 {
        let u = [(k as f64 * 0.3).sin(), 0.2];
        let y = [(k as f64 * 0.1).cos(), 0.5];
        dynamic.predict(&DVector::from_column_slice(&u)).unwrap();
        fixed.predict(&SVector::from_column_slice(&u));
        dynamic.update(&DVector::from_column_slice(&y)).unwrap();
        assert!(fixed.update(&SVector::from_column_slice(&y)));
    }
    for i in 0..3 {
        assert!((dynamic.x()[i] - fixed.x[i]).abs() < 1e-12);
        for j in 0..3 {
            assert!((dynamic.p()[(i, j)] - fixed.p[(i, j)]).abs() < 1e-12);
        }
    }
}

#[test]
fn steady_state_filter_uses_the_filter_gain() {
    let (a, b, c, w, v) = model();
    let identity = DMatrix::identity(3, 3);
    let m = dlqe(&a, &identity, &c, &w, &v, None).unwrap().filter_gain;
    let mut kf = SteadyStateKalmanFilter::new(a, b, c, w, v, None).unwrap();
    let innovation = kf.update(&DVector::from_vec(vec![1.0, -1.0])).unwrap();
    assert_eq!(innovation, DVector::from_vec(vec![1.0, -1.0]));
    assert!((kf.x() - &m * DVector::from_vec(vec![1.0, -1.0])).norm() < 1e-15);
}

#[test]
fn bad_vectors_are_rejected_with_their_name() {
    let (a, b, c, w, v) = model();
    let mut kf = KalmanFilter::new(a, b, c, w, v, None, None).unwrap();
    let err = kf.predict(&DVector::zeros(3)).unwrap_err();
    assert!(err.to_string().starts_with("u "), "{err}");
    let err = kf
        .update(&DVector::from_vec(vec![f64::NAN, 0.0]))
        .unwrap_err();
    assert!(err.to_string().starts_with("y "), "{err}");
}
