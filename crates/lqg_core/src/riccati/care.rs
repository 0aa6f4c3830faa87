//! The continuous algebraic Riccati equation
//! `A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S') + Q = 0`, by the matrix sign function of the
//! balanced Hamiltonian followed by Newton–Kleinman refinement.
//!
//! Why the sign function: it needs only LU factorisations, it is backward stable enough on a
//! balanced Hamiltonian to land inside the region of quadratic convergence of Newton's method,
//! and determinant scaling makes it fast even when the eigenvalues span many decades (the
//! paper's have |lambda| from 50 to 6e4). The ordered-Schur method is the fallback.

use nalgebra::{DMatrix, Dyn};

use super::methods::{self, SubspaceFailure};
use super::solve::{first_then_schur, Prepared};
use super::{
    or_maximal, NewtonPolicy, Problem, RiccatiSolution, Roles, Scaled, SolveOptions, Time,
};
use crate::error::{Cancel, LqgError, NoSolution, Result, NEVER};

const TIME: Time = Time::Continuous;

/// Solve the CARE; see the module documentation for the equation.
pub fn solve_care(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
) -> Result<RiccatiSolution> {
    solve_care_cancellable(problem, roles, options, NEVER)
}

/// `solve_care`, polling `cancel` in every iteration (`LqgError::Interrupted` when it asks to
/// stop).
pub fn solve_care_cancellable(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    problem.validate(roles)?;
    let first = solve_validated(problem, roles, options, cancel);
    or_maximal(first, options.allow_marginal, || {
        maximal(problem, roles, options, cancel)
    })
}

/// `solve_care` for a problem whose data already passed `Problem::validate`.
pub(crate) fn solve_validated(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    first_then_schur(
        TIME,
        problem,
        roles,
        options,
        "matrix sign method",
        dense,
        cancel,
    )
}

/// The CARE without looking for decoupled blocks (the input is already validated).
pub(super) fn dense(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    with_residual: bool,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    let prepared = Prepared::new(TIME, problem, roles, options, cancel)?;
    let (mut z, iterations) = stable_subspace(&prepared.scaled, cancel).map_err(|failure| {
        let cause = match failure {
            SubspaceFailure::NotConverged(iterations) => NoSolution::NotConverged {
                method: "matrix sign iteration",
                iterations,
            },
            SubspaceFailure::NoGraph => NoSolution::Breakdown {
                method: "matrix sign method",
                reason: "the stable subspace is not the graph of a solution",
            },
            SubspaceFailure::Interrupted => return LqgError::Interrupted,
        };
        prepared.fail(cause)
    })?;
    let refinement_steps = prepared.refine(&mut z, NewtonPolicy::REFINE)?;
    prepared.finish(&z, (iterations, refinement_steps), with_residual)
}

/// The maximal solution (see `SolveOptions::allow_marginal`): Newton's method from the
/// stabilising solution of `Prepared::maximal_start`.
fn maximal(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    let prepared = Prepared::new(TIME, problem, roles, options, cancel)?;
    let (mut z, iterations) =
        stable_subspace(&prepared.maximal_start(), cancel).map_err(|failure| match failure {
            SubspaceFailure::Interrupted => LqgError::Interrupted,
            _ => prepared.fail(NoSolution::Breakdown {
                method: "matrix sign method",
                reason: "no stabilising start for Newton's method",
            }),
        })?;
    let steps = prepared.refine(&mut z, NewtonPolicy::CONVERGE)?;
    prepared.finish_maximal(&z, (iterations, steps))
}

/// The stable subspace of the scaled problem's Hamiltonian.
fn stable_subspace(
    scaled: &Scaled,
    cancel: Cancel,
) -> std::result::Result<(DMatrix<f64>, usize), SubspaceFailure> {
    methods::sign_subspace(scaled, Dyn(2 * scaled.a.nrows()), cancel)
}
