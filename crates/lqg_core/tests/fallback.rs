//! Equations the first method (sign function / doubling) cannot solve and the Schur method
//! does, checked against SciPy's published digits, and problems without a stabilising solution
//! that must be refused rather than answered.

use lqg_core::{lqr, solve_care, solve_dare, LqgError, SolveOptions};
use nalgebra::DMatrix;

fn m(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, v)
}

/// python-control's `test_dare_g2`: the doubling's first step inverts an exactly singular
/// I + G H. SciPy's X to the four digits python-control prints.
#[test]
fn dare_g2_matches_scipy() {
    let a = m(2, 2, &[-0.6, 0.0, -0.1, -0.4]);
    let b = m(2, 1, &[1.0, 2.0]);
    let q = m(2, 2, &[2.0, 1.0, 1.0, 3.0]);
    let r = m(1, 1, &[1.0]);
    let s = m(2, 1, &[1.0, 2.0]);
    let e = m(2, 2, &[2.0, 1.0, 1.0, 2.0]);
    let sol = solve_dare(&a, &b, &q, &r, Some(&s), Some(&e), &SolveOptions::default()).unwrap();
    let expected = m(2, 2, &[0.9407, -0.7801, -0.7801, 1.2245]);
    assert!((&sol.x - &expected).amax() < 1e-4, "{}", sol.x);
    assert!(sol.info.relative_residual < 1e-14);
    assert!(sol.closed_loop_eigenvalues.iter().all(|l| l.norm() < 0.51));
}

/// SciPy's `test_infeasible` (an indefinite R): no stabilising solution, a `RiccatiError`.
#[test]
fn indefinite_r_without_solution_is_refused() {
    let a = m(3, 3, &[1.0, -1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0]);
    let b = m(3, 2, &[1.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
    let q = m(3, 3, &[6.0, -2.0, -2.0, -2.0, -3.0, -2.0, -2.0, -2.0, -3.9]);
    let r = m(2, 2, &[-10.0, 0.0, 0.0, 0.1]);
    let result = solve_care(&a, &b, &q, &r, None, None, &SolveOptions::default());
    assert!(
        matches!(result, Err(LqgError::NoStabilizingSolution(_))),
        "{result:?}"
    );
    let message = result.unwrap_err().to_string();
    assert!(!message.to_lowercase().contains("nan"), "{message}");
}

/// 2 S - (S + 100)^2 + 1 = 0 has no real root: the answer must be an error, not a number.
#[test]
fn lqr_without_real_solution_is_refused() {
    let one = m(1, 1, &[1.0]);
    let n = m(1, 1, &[100.0]);
    let result = lqr(&one, &one, &one, &one, Some(&n));
    assert!(matches!(result, Err(LqgError::NoStabilizingSolution(_))));
}
