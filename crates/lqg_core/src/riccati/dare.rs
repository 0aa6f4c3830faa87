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
use super::{
    accept_maximal, blocks, checked_closed_loop, condition_estimate, diagnose, marginal_case,
    newton, relative_residual, schur, small, verify, NewtonPolicy, Problem, RiccatiSolution, Roles,
    Scaled, SolveInfo, SolveOptions, Standard, Time,
};
use crate::error::{LqgError, NoSolution, Result};
use crate::linalg;
use crate::validate;

/// Solve the DARE; see the module documentation for the equation.
pub fn solve_dare(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
) -> Result<RiccatiSolution> {
    problem.validate_with(roles, true)?;
    if validate::nonsingular_symmetric(roles.r, problem.r, problem.r.nrows()).is_err() {
        return solve_with_singular_r(problem, roles, options);
    }
    let first = solve_validated(problem, roles, options);
    if options.allow_marginal && marginal_case(&first) {
        if let Ok(solution) = maximal(problem, roles, options) {
            return Ok(solution);
        }
    }
    first
}

/// The maximal solution (see `SolveOptions::allow_marginal`): Newton's method from the
/// stabilising solution of the same problem with Q replaced by a multiple of the identity.
fn maximal(problem: &Problem, roles: &Roles, options: &SolveOptions) -> Result<RiccatiSolution> {
    let std = Standard::new(problem, roles)?;
    let scaled = Scaled::new(&std);
    let n = scaled.a.nrows();
    let weight = scaled.q.norm().max(scaled.g.norm()).max(1.0) / (n as f64).sqrt();
    let start_q = DMatrix::identity(n, n) * weight;
    let (z, iterations, steps) =
        newton_from(&scaled, start_q, NewtonPolicy::CONVERGE).map_err(|e| {
            let fallback = match e {
                DoublingFailure::Singular => NoSolution::Breakdown {
                    method: "doubling iteration",
                    reason: "I + G H is singular",
                },
                DoublingFailure::NotConverged(iterations) => NoSolution::NotConverged {
                    method: "doubling iteration",
                    iterations,
                },
            };
            diagnose(Time::Discrete, &std, roles, fallback)
        })?;
    let solution = finish(
        problem, roles, options, &std, &scaled, &z, iterations, steps, true, true,
    )?;
    accept_maximal(Time::Discrete, solution, &std, roles)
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
) -> Result<RiccatiSolution> {
    let result = two_methods(problem, roles, options);
    let Err(LqgError::NoStabilizingSolution(NoSolution::BothFailed { .. })) = &result else {
        return result;
    };
    match shifted(problem, roles, options, two_methods, ShiftSize::DominateR) {
        Ok(solution) => verify::verify(
            Time::Discrete,
            problem,
            roles,
            verify::Method {
                name: "shifted problem",
                selects: true,
            },
            Ok(solution),
        )
        .or(result),
        Err(_) => result,
    }
}

/// The doubling, verified, else the Schur method, verified.
fn two_methods(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
) -> Result<RiccatiSolution> {
    let first = match blocks::decoupled(problem) {
        Some(blocks) => blocks::solve(Time::Discrete, problem, roles, options, &blocks, dense),
        None => match small::solve_whole(Time::Discrete, problem, options) {
            Some(solution) => Ok(solution),
            None => dense(problem, roles, options, true),
        },
    };
    verify::first_verified(
        Time::Discrete,
        problem,
        roles,
        (
            verify::Method {
                name: "doubling method",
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
    let mut z = schur::stable_solution(Time::Discrete, &scaled).map_err(|failure| {
        let fallback = NoSolution::Breakdown {
            method: "Schur method",
            reason: failure.reason(),
        };
        diagnose(Time::Discrete, &std, roles, fallback)
    })?;
    let refinement_steps = newton_hewer(&scaled, &mut z, NewtonPolicy::REFINE);
    finish(
        problem,
        roles,
        options,
        &std,
        &scaled,
        &z,
        0,
        refinement_steps,
        true,
        false,
    )
}

/// R singular (but R + B'XB not): X = Y + g I turns the equation into one for Y with
/// Q + g (A'A - E'E), S + g A'B and R + g B'B, which is positive definite when B has full column
/// rank; the gain and the closed loop are unchanged.
fn solve_with_singular_r(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
) -> Result<RiccatiSolution> {
    shifted(problem, roles, options, solve_dare, ShiftSize::SingularR)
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
    solve: fn(&Problem, &Roles, &SolveOptions) -> Result<RiccatiSolution>,
    size: ShiftSize,
) -> Result<RiccatiSolution> {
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
    let mut solution = solve(&shifted, roles, options)?;
    for i in 0..n {
        solution.x[(i, i)] += g;
    }
    solution.info.relative_residual = relative_residual(Time::Discrete, problem, &solution.x);
    Ok(solution)
}

/// The DARE without looking for decoupled blocks (the input is already validated).
pub(super) fn dense(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    with_residual: bool,
) -> Result<RiccatiSolution> {
    let std = Standard::new(problem, roles)?;
    let scaled = Scaled::new(&std);

    let not_converged = |iterations| {
        diagnose(
            Time::Discrete,
            &std,
            roles,
            NoSolution::NotConverged {
                method: "doubling iteration",
                iterations,
            },
        )
    };
    let (mut z, iterations) = doubling(&scaled).map_err(|e| match e {
        DoublingFailure::Singular => diagnose(
            Time::Discrete,
            &std,
            roles,
            NoSolution::Breakdown {
                method: "doubling iteration",
                reason: "I + G H is singular",
            },
        ),
        DoublingFailure::NotConverged(iterations) => not_converged(iterations),
    })?;
    let refinement_steps = newton_hewer(&scaled, &mut z, NewtonPolicy::REFINE);
    let finish_at = |z: &DMatrix<f64>, iterations, steps| {
        finish(
            problem,
            roles,
            options,
            &std,
            &scaled,
            z,
            iterations,
            steps,
            with_residual,
            false,
        )
    };
    let first = finish_at(&z, iterations, refinement_steps);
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
    let delta = crate::tolerances::DOUBLING_REGULARISATION
        * linalg::norm1(&scaled.q)
            .max(linalg::norm1(&scaled.g))
            .max(1.0);
    let regularised = &scaled.q + DMatrix::identity(scaled.q.nrows(), scaled.q.ncols()) * delta;
    match newton_from(&scaled, regularised, NewtonPolicy::REFINE) {
        Ok((z, more, steps)) => {
            let second = finish_at(&z, iterations + more, refinement_steps + steps);
            if second.is_ok() {
                second
            } else {
                first
            }
        }
        Err(_) => first,
    }
}

/// Doubling on the problem with `start_q` in place of Q (a start whose solution is stabilising),
/// then Newton's method on the original equation from there: the regularised retry and the
/// maximal solution. Returns the solution, the doubling iterations and the Newton steps.
fn newton_from(
    scaled: &Scaled,
    start_q: DMatrix<f64>,
    policy: NewtonPolicy,
) -> std::result::Result<(DMatrix<f64>, usize, usize), DoublingFailure> {
    let start = Scaled {
        q: start_q,
        ..scaled.clone()
    };
    let (mut z, iterations) = doubling(&start)?;
    let steps = newton_hewer(scaled, &mut z, policy);
    Ok((z, iterations, steps))
}

/// From the scaled solution to the checked solution of the original problem.
#[allow(clippy::too_many_arguments)]
fn finish(
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    std: &Standard,
    scaled: &Scaled,
    z: &DMatrix<f64>,
    iterations: usize,
    refinement_steps: usize,
    with_residual: bool,
    marginal: bool,
) -> Result<RiccatiSolution> {
    let y = scaled.unscale(z);
    let k_standard = std.standard_gain(Time::Discrete, &y, roles)?;
    let closed_loop_eigenvalues =
        checked_closed_loop(Time::Discrete, std, &k_standard, roles, marginal)?;
    let gain = std.original_gain(k_standard.clone());
    let x = std.original_solution(y);
    let relative_residual = if with_residual {
        relative_residual(Time::Discrete, problem, &x)
    } else {
        f64::NAN
    };
    let condition_estimate = options
        .condition_estimate
        .then(|| condition_estimate(Time::Discrete, std, &k_standard, &x, problem));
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

/// Doubling on the dynamic problem.
fn doubling(s: &Scaled) -> std::result::Result<(DMatrix<f64>, usize), DoublingFailure> {
    methods::doubling(s)
}

/// Newton–Hewer with the dynamic Stein solver.
fn newton_hewer(s: &Scaled, z: &mut DMatrix<f64>, policy: NewtonPolicy) -> usize {
    newton::newton_hewer(s, z, policy, |f, c| linalg::stein(f, c).ok())
}
