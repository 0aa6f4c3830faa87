//! The paper's design (Table 1, section 4) against its printed gains, and closed forms.

use lqg_core::{dlqr, lqe, lqr, solve_care, solve_dare, LqgError, NoSolution, SolveOptions};
use nalgebra::DMatrix;

#[path = "support/paper.rs"]
mod paper;
use paper::{paper_model, paper_q, paper_r, paper_v, paper_w};

#[test]
fn paper_regulator_gain_matches_print() {
    let (a, b, _) = paper_model();
    let k = lqr(&a, &b, &paper_q(), &paper_r(), None).unwrap().gain;
    let printed = [[386.30, 7.06], [386.30, 7.06], [446.21, 4.46]];
    for j in 0..3 {
        for col in 0..6 {
            let expected = if col / 2 == j {
                printed[j][col % 2]
            } else {
                0.0
            };
            assert!(
                (k[(j, col)] - expected).abs() < 0.005,
                "K[{j},{col}] = {} vs printed {expected}",
                k[(j, col)]
            );
        }
    }
}

#[test]
fn paper_estimator_gain_matches_print_except_boom_first_entry() {
    let (a, _, c) = paper_model();
    let l = lqe(
        &a,
        &DMatrix::identity(6, 6),
        &c,
        &paper_w(),
        &paper_v(),
        None,
    )
    .unwrap()
    .gain;
    // Printed: 0.0651 (boom; the exact value is 0.0642), 0.0626, 0.0625 and -2.4979, -2.4980, -2.4980.
    let expected = [[0.0642, -2.4979], [0.0626, -2.4980], [0.0625, -2.4980]];
    for j in 0..3 {
        for (i, value) in expected[j].iter().enumerate() {
            let got = l[(2 * j + i, j)];
            assert!(
                (got - value).abs() < 5e-5,
                "L[{},{j}] = {got} vs {value}",
                2 * j + i
            );
        }
    }
}

#[test]
fn double_integrator_closed_form() {
    // x'' = u, Q = I, R = 1: K = [1, sqrt(3)], X = [[sqrt(3), 1], [1, sqrt(3)]].
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let g = lqr(
        &a,
        &b,
        &DMatrix::identity(2, 2),
        &DMatrix::identity(1, 1),
        None,
    )
    .unwrap();
    let s3 = 3f64.sqrt();
    assert!((g.gain[(0, 0)] - 1.0).abs() < 1e-14);
    assert!((g.gain[(0, 1)] - s3).abs() < 1e-14);
    let expected = DMatrix::from_row_slice(2, 2, &[s3, 1.0, 1.0, s3]);
    assert!((g.solution - expected).norm() < 1e-14);
}

/// The 1 x 1 solution of `solve` (`solve_care` or `solve_dare`) for scalar a, b, q, r.
fn scalar_solution(solve: Solver, (a, b, q, r): (f64, f64, f64, f64)) -> f64 {
    let m = |v: f64| DMatrix::from_element(1, 1, v);
    let options = SolveOptions::default();
    solve(&m(a), &m(b), &m(q), &m(r), None, None, &options)
        .unwrap()
        .x[(0, 0)]
}

type Solver = fn(
    &DMatrix<f64>,
    &DMatrix<f64>,
    &DMatrix<f64>,
    &DMatrix<f64>,
    Option<&DMatrix<f64>>,
    Option<&DMatrix<f64>>,
    &SolveOptions,
) -> lqg_core::Result<lqg_core::RiccatiSolution>;

#[test]
fn scalar_care_and_dare_closed_forms() {
    // 2 a x - b^2 x^2 / r + q = 0  =>  x = r (a + sqrt(a^2 + b^2 q / r)) / b^2.
    let (a, b, q, r) = (0.7, 2.0, 3.0, 0.5);
    let x = scalar_solution(solve_care, (a, b, q, r));
    let exact = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
    assert!((x - exact).abs() < 1e-14 * exact);
    // x = a^2 x - a^2 b^2 x^2 / (r + b^2 x) + q: b^2 x^2 + (r - a^2 r - q b^2) x - q r = 0.
    let (a, b, q, r) = (1.3, 0.8, 2.0, 0.4);
    let x = scalar_solution(solve_dare, (a, b, q, r));
    let (qa, qb, qc) = (b * b, r - a * a * r - q * b * b, -q * r);
    let exact = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    assert!((x - exact).abs() < 1e-14 * exact);
}

#[test]
fn paper_model_sampled_at_one_kilohertz() {
    let (a, b, _) = paper_model();
    let (ad, bd) = lqg_core::c2d(&a, &b, 1e-3).unwrap();
    let g = dlqr(&ad, &bd, &paper_q(), &paper_r(), None).unwrap();
    assert!(g.eigenvalues.iter().all(|l| l.norm() < 1.0));
    // boreks2201.md: the boom gain becomes about [5.6, 0.11] at 1 kHz.
    assert!((g.gain[(0, 0)] - 5.6).abs() < 0.1, "{}", g.gain);
    assert!((g.gain[(0, 1)] - 0.11).abs() < 0.01, "{}", g.gain);
}

/// Which structural failure `err` is ("not stabilizable" or "not detectable").
fn structural(err: LqgError) -> &'static str {
    match err {
        LqgError::NoStabilizingSolution(NoSolution::NotStabilizable { .. }) => "not stabilizable",
        LqgError::NoStabilizingSolution(NoSolution::NotDetectable { .. }) => "not detectable",
        other => panic!("not a structural failure: {other}"),
    }
}

#[test]
fn unstabilisable_pair_is_reported() {
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let (q, r) = (DMatrix::identity(2, 2), DMatrix::identity(1, 1));
    let err = lqr(&a, &b, &q, &r, None).unwrap_err();
    assert_eq!(structural(err), "not stabilizable");
    let err = dlqr(&(a * 2.0), &b, &q, &r, None).unwrap_err();
    assert_eq!(structural(err), "not stabilizable");
}

#[test]
fn undetectable_pair_is_reported() {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, -1.0]);
    let b = DMatrix::identity(2, 2);
    let q = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 1.0]);
    let err = lqr(&a, &b, &q, &DMatrix::identity(2, 2), None).unwrap_err();
    assert_eq!(structural(err), "not detectable");
}

#[test]
fn malformed_input_names_the_argument() {
    let a = DMatrix::identity(2, 2);
    let b = DMatrix::from_element(3, 1, 1.0);
    let err = lqr(&a, &b, &a, &DMatrix::identity(1, 1), None).unwrap_err();
    assert!(err.to_string().starts_with("B "), "{err}");
    let b = DMatrix::from_element(2, 1, 1.0);
    let r = DMatrix::from_element(1, 1, -1.0);
    let err = lqr(&a, &b, &a, &r, None).unwrap_err();
    assert_eq!(err, LqgError::NotPositiveDefinite { name: "R" });
    let q = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]);
    let err = lqr(&a, &b, &q, &DMatrix::identity(1, 1), None).unwrap_err();
    assert!(
        matches!(err, LqgError::NotSymmetric { name: "Q", .. }),
        "{err}"
    );
    let mut q = DMatrix::identity(2, 2);
    q[(1, 1)] = f64::NAN;
    let err = lqr(&a, &b, &q, &DMatrix::identity(1, 1), None).unwrap_err();
    assert!(
        matches!(err, LqgError::NonFinite { name: "Q", .. }),
        "{err}"
    );
}

#[test]
fn paper_model_in_rotated_coordinates() {
    // x = T z with T orthogonal couples every state: the dense path must give K_z = K T, with
    // no false "no solution". Diagonal balancing cannot undo a rotation, so this is the solver's
    // hard case: measured 1.3e-6 (Drake 4.7e-7, SciPy 1.9e-9; docs/design.md).
    let (a, b, _) = paper_model();
    let (q, r) = (paper_q(), paper_r());
    let k = lqr(&a, &b, &q, &r, None).unwrap().gain;
    let seed = DMatrix::from_fn(6, 6, |i, j| {
        ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 9.0 } else { 0.0 }
    });
    let t = seed.qr().q();
    let tt = t.transpose();
    let rotated = lqr(&(&tt * &a * &t), &(&tt * &b), &(&tt * &q * &t), &r, None).unwrap();
    let expected = &k * &t;
    let error = (&rotated.gain - &expected).norm() / expected.norm();
    assert!(
        error < 1e-5,
        "relative error of K in rotated coordinates: {error:e}"
    );
}
