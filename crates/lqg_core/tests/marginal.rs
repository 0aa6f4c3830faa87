//! `SolveOptions::allow_marginal`: the maximal (almost-stabilising) solution when the Hamiltonian or the
//! symplectic pencil has eigenvalues on the stability boundary, against closed forms: CAREX 11 (Benner, Laub,
//! Mehrmann 1995: X = [[2, 1], [1, 1]], closed loop [[0, -1], [1, 0]]) and a scalar DARE with a double root.

use lqg_core::{solve_care, solve_dare, LqgError, NoSolution, SolveOptions};
use nalgebra::DMatrix;

const MARGINAL: SolveOptions = SolveOptions {
    condition_estimate: false,
    allow_marginal: true,
};

#[test]
fn carex_11_maximal_solution() {
    let a = DMatrix::from_row_slice(2, 2, &[3.0, 1.0, 4.0, 2.0]);
    let b = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
    let q = DMatrix::from_row_slice(2, 2, &[-11.0, -5.0, -5.0, -2.0]);
    let r = DMatrix::from_element(1, 1, 1.0);
    let default = solve_care(&a, &b, &q, &r, None, None, &SolveOptions::default());
    assert!(
        matches!(
            default,
            Err(LqgError::NoStabilizingSolution(
                NoSolution::ImaginaryAxis { .. }
            ))
        ),
        "{default:?}"
    );
    let s = solve_care(&a, &b, &q, &r, None, None, &MARGINAL).unwrap();
    let exact = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 1.0]);
    let err = (&s.x - &exact).norm() / exact.norm();
    eprintln!(
        "CAREX 11: X error {err:.2e}, relative residual {:.2e}, {} Newton steps",
        s.info.relative_residual, s.info.refinement_steps
    );
    // X is determined to about sqrt(eps) only (infinite condition number); the residual to rounding.
    assert!(err < 1e-7);
    assert!(s.info.relative_residual < 1e-14);
    for l in &s.closed_loop_eigenvalues {
        assert!(l.re.abs() < 1e-6 && (l.im.abs() - 1.0).abs() < 1e-6, "{l}");
    }
}

#[test]
fn scalar_dare_with_a_double_root() {
    // a = 2, b = r = 1, q = -1: X = 4 X / (1 + X) - 1, i.e. (X - 1)^2 = 0; closed loop 2 / (1 + X) = 1.
    let m = |v: f64| DMatrix::from_element(1, 1, v);
    assert!(solve_dare(
        &m(2.0),
        &m(1.0),
        &m(-1.0),
        &m(1.0),
        None,
        None,
        &SolveOptions::default()
    )
    .is_err());
    let s = solve_dare(&m(2.0), &m(1.0), &m(-1.0), &m(1.0), None, None, &MARGINAL).unwrap();
    assert!((s.x[(0, 0)] - 1.0).abs() < 1e-7, "{}", s.x);
    assert!((s.closed_loop_eigenvalues[0].norm() - 1.0).abs() < 1e-7);
    // No real solution at all: still an error.
    assert!(solve_dare(&m(1.0), &m(1.0), &m(-1.0), &m(1.0), None, None, &MARGINAL).is_err());
}
