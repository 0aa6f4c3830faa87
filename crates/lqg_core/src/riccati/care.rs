//! The continuous algebraic Riccati equation
//! `A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S') + Q = 0`, by the matrix sign function of the
//! balanced Hamiltonian followed by Newton–Kleinman refinement.
//!
//! Why the sign function: it needs only LU factorisations (no ordered Schur form, which
//! nalgebra lacks), it is backward stable enough on a balanced Hamiltonian to land inside the
//! region of quadratic convergence of Newton's method, and determinant scaling makes it fast
//! even when the eigenvalues span many decades (the paper's have |lambda| from 50 to 6e4).

use nalgebra::{DMatrix, Dyn};

use super::methods::{self, SubspaceFailure};
use super::{
    accept_maximal, blocks, checked_closed_loop, condition_estimate, diagnose, marginal_case,
    newton, relative_residual, schur, small, verify, NewtonPolicy, Problem, RiccatiSolution, Roles,
    Scaled, SolveInfo, SolveOptions, Standard, Time,
};
use crate::error::{NoSolution, Result};
use crate::linalg;

/// Solve the CARE; see the module documentation for the equation.
pub fn solve_care(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
) -> Result<RiccatiSolution> {
    problem.validate(roles)?;
    let first = solve_validated(problem, roles, options);
    if options.allow_marginal && marginal_case(&first) {
        if let Ok(solution) = maximal(problem, roles, options) {
            return Ok(solution);
        }
    }
    first
}

/// `solve_care` for a problem whose data already passed `Problem::validate`.
pub(crate) fn solve_validated(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
) -> Result<RiccatiSolution> {
    let first = match blocks::decoupled(problem) {
        Some(blocks) => blocks::solve(Time::Continuous, problem, roles, options, &blocks, dense),
        None => match small::solve_whole(Time::Continuous, problem, options) {
            Some(solution) => Ok(solution),
            None => dense(problem, roles, options, true),
        },
    };
    verify::first_verified(
        Time::Continuous,
        problem,
        roles,
        (
            verify::Method {
                name: "matrix sign method",
                selects: false,
            },
            first,
        ),
        (verify::SCHUR, &|| schur_method(problem, roles, options)),
    )
}

/// The second method (`schur.rs`) with the same refinement and checks as the first.
fn schur_method(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
) -> Result<RiccatiSolution> {
    let std = Standard::new(problem, roles)?;
    let scaled = Scaled::new(&std);
    let mut z = schur::stable_solution(Time::Continuous, &scaled).map_err(|failure| {
        let fallback = NoSolution::Breakdown {
            method: "Schur method",
            reason: failure.reason(),
        };
        diagnose(Time::Continuous, &std, roles, fallback)
    })?;
    let refinement_steps = newton_kleinman(&scaled, &mut z, NewtonPolicy::REFINE);
    let y = scaled.unscale(&z);
    let k_standard = std.standard_gain(Time::Continuous, &y, roles)?;
    let closed_loop_eigenvalues =
        checked_closed_loop(Time::Continuous, &std, &k_standard, roles, false)?;
    finish(
        problem,
        options,
        &std,
        y,
        k_standard,
        closed_loop_eigenvalues,
        true,
        (0, refinement_steps),
    )
}

/// The CARE without looking for decoupled blocks (the input is already validated).
pub(super) fn dense(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    with_residual: bool,
) -> Result<RiccatiSolution> {
    let std = Standard::new(problem, roles)?;
    let scaled = Scaled::new(&std);
    let (mut z, iterations) = stable_subspace(&scaled).map_err(|failure| {
        let fallback = match failure {
            SubspaceFailure::NotConverged(iterations) => NoSolution::NotConverged {
                method: "matrix sign iteration",
                iterations,
            },
            SubspaceFailure::NoGraph => NoSolution::Breakdown {
                method: "matrix sign method",
                reason: "the stable subspace is not the graph of a solution",
            },
        };
        diagnose(Time::Continuous, &std, roles, fallback)
    })?;
    let refinement_steps = newton_kleinman(&scaled, &mut z, NewtonPolicy::REFINE);
    let y = scaled.unscale(&z);
    let k_standard = std.standard_gain(Time::Continuous, &y, roles)?;
    let closed_loop_eigenvalues =
        checked_closed_loop(Time::Continuous, &std, &k_standard, roles, false)?;
    finish(
        problem,
        options,
        &std,
        y,
        k_standard,
        closed_loop_eigenvalues,
        with_residual,
        (iterations, refinement_steps),
    )
}

/// The maximal solution (see `SolveOptions::allow_marginal`): Newton's method from the
/// stabilising solution of the same problem with Q replaced by a multiple of the identity.
fn maximal(problem: &Problem, roles: &Roles, options: &SolveOptions) -> Result<RiccatiSolution> {
    let std = Standard::new(problem, roles)?;
    let scaled = Scaled::new(&std);
    let n = scaled.a.nrows();
    let weight = scaled.q.norm().max(scaled.g.norm()).max(1.0) / (n as f64).sqrt();
    let start = Scaled {
        q: DMatrix::identity(n, n) * weight,
        ..scaled.clone()
    };
    let not_stabilizable = || {
        let fallback = NoSolution::Breakdown {
            method: "matrix sign method",
            reason: "no stabilising start for Newton's method",
        };
        diagnose(Time::Continuous, &std, roles, fallback)
    };
    let (mut z, iterations) = stable_subspace(&start).map_err(|_| not_stabilizable())?;
    let steps = newton_kleinman(&scaled, &mut z, NewtonPolicy::CONVERGE);
    let y = scaled.unscale(&z);
    let k_standard = std.standard_gain(Time::Continuous, &y, roles)?;
    let closed_loop_eigenvalues =
        checked_closed_loop(Time::Continuous, &std, &k_standard, roles, true)?;
    let solution = finish(
        problem,
        options,
        &std,
        y,
        k_standard,
        closed_loop_eigenvalues,
        true,
        (iterations, steps),
    )?;
    accept_maximal(Time::Continuous, solution, &std, roles)
}

/// From the solution of the standard problem to the solution of the original one.
#[allow(clippy::too_many_arguments)]
fn finish(
    problem: &Problem,
    options: &SolveOptions,
    std: &Standard,
    y: DMatrix<f64>,
    k_standard: DMatrix<f64>,
    closed_loop_eigenvalues: Vec<nalgebra::Complex<f64>>,
    with_residual: bool,
    (iterations, refinement_steps): (usize, usize),
) -> Result<RiccatiSolution> {
    let gain = std.original_gain(k_standard.clone());
    let x = std.original_solution(y);
    let relative_residual = if with_residual {
        relative_residual(Time::Continuous, problem, &x)
    } else {
        f64::NAN
    };
    let condition_estimate = options
        .condition_estimate
        .then(|| condition_estimate(Time::Continuous, std, &k_standard, &x, problem));
    Ok(RiccatiSolution {
        x,
        gain,
        closed_loop_eigenvalues,
        info: SolveInfo {
            relative_residual,
            condition_estimate,
            iterations,
            refinement_steps,
        },
    })
}

/// Newton–Kleinman with the dynamic Lyapunov solver.
fn newton_kleinman(s: &Scaled, z: &mut DMatrix<f64>, policy: NewtonPolicy) -> usize {
    newton::newton_kleinman(s, z, policy, |f, c| linalg::lyapunov(f, c).ok())
}

/// The stable subspace of the scaled problem's Hamiltonian.
fn stable_subspace(scaled: &Scaled) -> std::result::Result<(DMatrix<f64>, usize), SubspaceFailure> {
    methods::sign_subspace(scaled, Dyn(2 * scaled.a.nrows()))
}
