//! The discrete algebraic Riccati equation
//! `A'XA - E'XE - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q = 0`, by the structure-preserving
//! doubling algorithm (SDA-1 of Chu, Fan and Lin, 2005) on the balanced problem, followed by
//! Newton–Hewer refinement.
//!
//! Why doubling: it converges quadratically, needs only LU factorisations, does not require A
//! to be invertible (unlike the symplectic matrix of Laub's method) and keeps the symmetric
//! structure of the iterates.

use nalgebra::DMatrix;

use super::methods::{self, DoublingFailure};
use super::solve::{first_then_schur, Prepared};
use super::{
    or_maximal, relative_residual, verify, NewtonPolicy, Problem, RiccatiSolution, Roles, Scaled,
    SolveOptions, Time,
};
use crate::error::{poll, Cancel, LqgError, NoSolution, Result, NEVER};
use crate::linalg;
use crate::tolerances as tol;
use crate::validate;

const TIME: Time = Time::Discrete;

/// The shifted problem as the verification sees it (its answer comes from the Schur method as
/// often as from the doubling).
const SHIFTED: verify::Method = verify::Method {
    name: "shifted problem",
    selects: true,
};

/// Solve the DARE; see the module documentation for the equation.
pub fn solve_dare(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
) -> Result<RiccatiSolution> {
    solve_dare_cancellable(problem, roles, options, NEVER)
}

/// `solve_dare`, polling `cancel` in every iteration (`LqgError::Interrupted` when it asks to
/// stop).
pub fn solve_dare_cancellable(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    problem.validate_with(roles, true)?;
    if validate::nonsingular_symmetric(roles.r, problem.r, problem.r.nrows()).is_err() {
        // Verified on the shifted equation, and then on the equation as given.
        let shifted = solve_with_singular_r(problem, roles, options, cancel);
        return verify::verify(TIME, problem, roles, SHIFTED, shifted, cancel);
    }
    let first = solve_validated(problem, roles, options, cancel);
    or_maximal(first, options.allow_marginal, || {
        maximal(problem, roles, options, cancel)
    })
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
    let (z, iterations, steps) =
        newton_from(&prepared, prepared.maximal_start(), NewtonPolicy::CONVERGE)?;
    prepared.finish_maximal(&z, (iterations, steps))
}

/// The error of a doubling failure: `Interrupted`, or what `diagnose` finds behind it.
fn doubling_error(prepared: &Prepared, e: DoublingFailure) -> LqgError {
    let cause = match e {
        DoublingFailure::Singular => NoSolution::Breakdown {
            method: "doubling iteration",
            reason: "I + G H is singular",
        },
        DoublingFailure::NotConverged(iterations) => NoSolution::NotConverged {
            method: "doubling iteration",
            iterations,
        },
        DoublingFailure::Interrupted => return LqgError::Interrupted,
    };
    prepared.fail(cause)
}

/// `solve_dare` for a problem whose data already passed `Problem::validate` (R nonsingular).
/// When neither method gives a verified solution and no structural cause is found, the shift
/// `X = Y + g I` of `solve_with_singular_r` is tried as well: it replaces R by R + g B'B, which
/// removes the ill-conditioning of a tiny R (cheap control) and of R^-1 S' with a large cross
/// term, and its answer is verified on the original equation.
pub(crate) fn solve_validated(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    let result = two_methods(problem, roles, options, cancel);
    let Err(LqgError::NoStabilizingSolution(NoSolution::BothFailed { .. })) = &result else {
        return result;
    };
    let shifted = shifted(
        problem,
        roles,
        options,
        two_methods,
        ShiftSize::DominateR,
        cancel,
    );
    let verified = verify::verify(TIME, problem, roles, SHIFTED, shifted, cancel);
    match verified {
        Ok(solution) => Ok(solution),
        Err(LqgError::Interrupted) => Err(LqgError::Interrupted),
        Err(_) => result,
    }
}

/// The doubling, verified, else the Schur method, verified.
fn two_methods(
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
        "doubling method",
        dense,
        cancel,
    )
}

/// R singular (but R + B'XB not): X = Y + g I turns the equation into one for Y with
/// Q + g (A'A - E'E), S + g A'B and R + g B'B, which is positive definite when B has full column
/// rank; the gain and the closed loop are unchanged.
fn solve_with_singular_r(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    shifted(
        problem,
        roles,
        options,
        solve_dare_cancellable,
        ShiftSize::SingularR,
        cancel,
    )
}

/// How large the shift g of `shifted` is chosen.
#[derive(Clone, Copy)]
enum ShiftSize {
    SingularR,
    DominateR,
}

/// The equation for Y = X - g I solved by `solve`, and X = Y + g I with its residual.
fn shifted(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    solve: fn(&Problem, &Roles, &SolveOptions, Cancel) -> Result<RiccatiSolution>,
    size: ShiftSize,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    poll(cancel)?;
    let n = problem.a.nrows();
    let btb = problem.b.transpose() * problem.b;
    let btb_norm = linalg::norm1(&btb);
    let r_scale = if btb_norm > 0.0 {
        linalg::norm1(problem.r) / btb_norm
    } else {
        0.0
    };
    // A singular R needs only R + g B'B nonsingular (g at R's scale); a tiny R needs g B'B to
    // dominate it, at the scale of X, which Q sets in the cheap-control limit.
    let q_scale = linalg::norm1(problem.q);
    let candidates = match size {
        ShiftSize::SingularR => [r_scale, q_scale, 1.0],
        ShiftSize::DominateR => [r_scale.max(q_scale), 1.0, 1.0],
    };
    let g = candidates.into_iter().find(|v| *v > 0.0).unwrap_or(1.0);
    let e = problem
        .e
        .cloned()
        .unwrap_or_else(|| DMatrix::identity(n, n));
    let mut q = problem.q + (problem.a.transpose() * problem.a - e.transpose() * &e) * g;
    linalg::symmetrize(&mut q);
    let cross = problem.a.transpose() * problem.b * g;
    let s = match problem.s {
        Some(s) => s + cross,
        None => cross,
    };
    let mut r = problem.r + btb * g;
    linalg::symmetrize(&mut r);
    if validate::nonsingular_symmetric(roles.r, &r, r.nrows()).is_err() {
        return Err(LqgError::InvalidArgument {
            name: roles.r,
            message:
                "is singular in a direction where B'B is too: R + B'XB is singular for every X"
                    .into(),
        });
    }
    let shifted = Problem {
        a: problem.a,
        b: problem.b,
        q: &q,
        r: &r,
        s: Some(&s),
        e: problem.e,
    };
    let mut solution = solve(&shifted, roles, options, cancel)?;
    for i in 0..n {
        solution.x[(i, i)] += g;
    }
    solution.info.relative_residual = relative_residual(TIME, problem, &solution.x);
    Ok(solution)
}

/// The DARE without looking for decoupled blocks (the input is already validated).
pub(super) fn dense(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    with_residual: bool,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    let prepared = Prepared::new(TIME, problem, roles, options, cancel)?;
    let scaled = &prepared.scaled;
    let (mut z, iterations) =
        methods::doubling(scaled, cancel).map_err(|e| doubling_error(&prepared, e))?;
    let refinement_steps = prepared.refine(&mut z, NewtonPolicy::REFINE)?;
    let first = prepared.finish(&z, (iterations, refinement_steps), with_residual);
    // Only a solution that came out non-stabilising for no structural reason is retried.
    let Err(LqgError::NoStabilizingSolution(
        NoSolution::NotStabilizing { .. }
        | NoSolution::NotConverged { .. }
        | NoSolution::Breakdown { .. },
    )) = &first
    else {
        return first;
    };
    // Doubling converges to a non-stabilising solution when (Q, A) has unobservable unstable
    // modes (Q = 0 on an unstable mode, for instance). Solve with Q + delta I, whose solution is
    // stabilising and close, and let Newton's method (which keeps a stabilising gain
    // stabilising) converge to the solution of the original equation.
    let delta = tol::DOUBLING_REGULARISATION
        * linalg::norm1(&scaled.q)
            .max(linalg::norm1(&scaled.g))
            .max(1.0);
    let n = scaled.q.nrows();
    let regularised = Scaled {
        q: &scaled.q + DMatrix::identity(n, n) * delta,
        ..scaled.clone()
    };
    match newton_from(&prepared, regularised, NewtonPolicy::REFINE) {
        Ok((z, more, steps)) => {
            let counts = (iterations + more, refinement_steps + steps);
            match prepared.finish(&z, counts, with_residual) {
                Err(LqgError::NoStabilizingSolution(_)) => first,
                second => second,
            }
        }
        Err(LqgError::Interrupted) => Err(LqgError::Interrupted),
        Err(_) => first,
    }
}

/// Doubling on `start` (the problem with another Q, whose solution is stabilising), then
/// Newton's method on the original equation from there: the regularised retry and the maximal
/// solution. Returns the solution, the doubling iterations and the Newton steps.
fn newton_from(
    prepared: &Prepared,
    start: Scaled,
    policy: NewtonPolicy,
) -> Result<(DMatrix<f64>, usize, usize)> {
    let (mut z, iterations) =
        methods::doubling(&start, prepared.cancel).map_err(|e| doubling_error(prepared, e))?;
    let steps = prepared.refine(&mut z, policy)?;
    Ok((z, iterations, steps))
}
