//! The delay-aware design's input-disturbance estimate against closed forms: how the disturbance enters a
//! first-order plant, why a held command offset of -d cancels it (Gamma_a + Gamma_b = Gamma under any fractional
//! input delay), that the filter recovers a constant load exactly, and that the loop it forms closes on the
//! regulator's and the estimator's eigenvalues (the separation principle) with the disturbance cancelled.

use lqg_core::delay::{c2d_delayed, dlqi_delayed, DelayedLqi, DelayedModel};
use nalgebra::{Complex, DMatrix, DVector};

/// dx/dt = -a x + b u: Phi = e^{-a dt}, Gamma = b (1 - e^{-a dt}) / a.
const A: f64 = 3.0;
const B: f64 = 2.0;
const DT: f64 = 0.01;
/// 2 input samples with a fractional part (d = 2, tau' = 0.007 s), one output sample.
const INPUT_DELAY: f64 = 0.013;
const OUTPUT_DELAY: f64 = 0.01;

fn scalar(v: f64) -> DMatrix<f64> {
    DMatrix::from_element(1, 1, v)
}

fn model() -> DelayedModel {
    c2d_delayed(
        &scalar(-A),
        &scalar(B),
        &scalar(1.0),
        DT,
        INPUT_DELAY,
        OUTPUT_DELAY,
    )
    .unwrap()
}

fn design(w_d: Option<f64>) -> DelayedLqi {
    let m = model();
    let q = m.plant_weight(&scalar(100.0)).unwrap();
    dlqi_delayed(
        &m,
        &q,
        &scalar(50.0),
        &scalar(1.0),
        &scalar(-A),
        &scalar(1e-2),
        &scalar(1e-4),
        w_d.map(scalar).as_ref(),
    )
    .unwrap()
}

#[test]
fn the_disturbance_enters_the_plant_as_the_undelayed_zoh_input() {
    let m = model();
    assert_eq!((m.input_samples, m.output_samples), (2, 1));
    let e = m.with_input_disturbance();
    let (na, ne) = (m.order(), e.order());
    assert_eq!((e.disturbances, ne), (1, na + 1));
    let gamma = B * (1.0 - (-A * DT).exp()) / A;
    assert!((m.gamma[(0, 0)] - gamma).abs() < 1e-15);
    assert!((e.a[(0, na)] - gamma).abs() < 1e-15);
    // d is a random walk the input, the delay line and the measurement do not touch.
    assert_eq!(e.a[(na, na)], 1.0);
    assert!((0..na).all(|k| e.a[(na, k)] == 0.0));
    assert!((1..na).all(|k| e.a[(k, na)] == 0.0));
    assert_eq!(e.b[(na, 0)], 0.0);
    assert_eq!(e.c[(0, na)], 0.0);
    // The augmented part is the model itself.
    assert_eq!(e.a.view((0, 0), (na, na)), m.a.view((0, 0), (na, na)));
}

#[test]
fn a_held_command_offset_of_minus_d_cancels_a_constant_disturbance() {
    // At rest at x = 0 with the delay line holding -d and the disturbance d: the plant's two ZOH pieces of the
    // fractional delay add up to Gamma (e^{A tau'} Gamma(T - tau') + Gamma(tau') = Gamma(T)), so x stays at 0.
    let m = model();
    let e = m.with_input_disturbance();
    let d = 0.37;
    let mut x = DVector::zeros(e.order());
    for k in 0..m.input_samples {
        x[1 + k] = -d;
    }
    x[e.order() - 1] = d;
    let next = &e.a * &x + &e.b * (-d);
    assert!((next - &x).amax() < 1e-15, "not at rest");
    // The disturbance gain is the identity.
    let des = design(Some(1e-3));
    assert_eq!(des.k_d, DMatrix::identity(1, 1));
    assert_eq!(design(None).k_d.ncols(), 0);
}

#[test]
fn the_filter_recovers_a_constant_load_exactly() {
    // Noise-free plant under a constant disturbance and no input: the current estimate converges to the true
    // state and load (the estimator's error dynamics are stable, and a constant d is in its model).
    let des = design(Some(1e-3));
    let (m, e) = (&des.model, &des.estimator);
    let d = -0.21;
    let mut x = DVector::zeros(e.order());
    x[e.order() - 1] = d;
    let mut prior = DVector::zeros(e.order());
    let update = |prior: &DVector<f64>, x: &DVector<f64>| {
        prior + &des.filter_gain * ((&e.c * x)[0] - (&e.c * prior)[0])
    };
    for _ in 0..20_000 {
        prior = &e.a * update(&prior, &x);
        x = &e.a * &x;
    }
    let post = update(&prior, &x);
    assert!(
        (post[e.order() - 1] - d).abs() < 1e-10,
        "{}",
        post[e.order() - 1]
    );
    assert!((post[0] - x[0]).abs() < 1e-10);
    assert!(des.estimator_radius < 1.0 && m.order() + 1 == e.order());
}

fn sorted(mut v: Vec<Complex<f64>>) -> Vec<Complex<f64>> {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v
}

fn eigenvalues(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
    a.complex_eigenvalues().iter().copied().collect()
}

#[test]
fn the_loop_closes_on_the_regulator_and_estimator_eigenvalues() {
    for w_d in [None, Some(1e-3)] {
        let des = design(w_d);
        let (m, e) = (&des.model, &des.estimator);
        let (al, bl, cl) = des.loop_at_input();
        // Closing L = -C(z) P(z) at the plant input: u = -C_L x_L.
        let closed = eigenvalues(&(&al - &bl * &cl));
        // Regulator on [x; z] (z+ = z - dt y) and the estimator's error dynamics A_e (I - M C_e).
        let na = m.order();
        let mut aa = DMatrix::zeros(na + 1, na + 1);
        aa.view_mut((0, 0), (na, na)).copy_from(&m.a);
        aa.view_mut((na, 0), (1, na)).copy_from(&(-DT * &m.c));
        aa[(na, na)] = 1.0;
        let mut ba = DMatrix::zeros(na + 1, 1);
        ba.view_mut((0, 0), (na, 1)).copy_from(&m.b);
        let mut k = DMatrix::zeros(1, na + 1);
        k.view_mut((0, 0), (1, na)).copy_from(&des.k_x);
        k[(0, na)] = des.k_i[(0, 0)];
        let ne = e.order();
        let est = &e.a * (DMatrix::identity(ne, ne) - &des.filter_gain * &e.c);
        let mut expected = eigenvalues(&(&aa - &ba * &k));
        expected.extend(eigenvalues(&est));
        assert_eq!(closed.len(), expected.len());
        // The delay lines put repeated eigenvalues at 0, which no eigenvalue solver resolves better than
        // eps^(1/multiplicity): compare those by count, the others to round-off.
        let split = |v: Vec<Complex<f64>>| -> (usize, Vec<Complex<f64>>) {
            let n = v.len();
            let big = sorted(v.into_iter().filter(|z| z.norm() > 1e-2).collect());
            (n - big.len(), big)
        };
        let (closed_small, closed) = split(closed);
        let (expected_small, expected) = split(expected);
        assert_eq!(closed_small, expected_small, "{w_d:?}");
        for (c, x) in closed.iter().zip(&expected) {
            assert!((c - x).norm() < 1e-9, "{w_d:?}: {c} vs {x}");
        }
    }
}
