//! What the CARE and DARE solvers share around their first methods: the route of a problem
//! (decoupled blocks, the fixed-size path or the dense method, then the Schur method when the
//! first answer does not pass the verification), the Newton refinement on the dynamic path, and
//! the way from a scaled solution to a checked solution of the original problem.

use nalgebra::DMatrix;

use super::{
    blocks, checked_closed_loop, condition_estimate, diagnose, newton, relative_residual, schur,
    small, verify, NewtonPolicy, Problem, RiccatiSolution, Roles, Scaled, SolveInfo, SolveOptions,
    Standard, Time,
};
use crate::error::{NoSolution, Result};
use crate::linalg;

/// A dense first method; its last argument says whether to compute the residual (the blocks skip
/// it: the assembled solution's residual is computed once).
pub(super) type DenseSolver = fn(&Problem, &Roles, &SolveOptions, bool) -> Result<RiccatiSolution>;

/// The first method (`name`, run as `dense` on whatever the fixed-size path does not take),
/// verified, else the Schur method, verified.
pub(super) fn first_then_schur(
    time: Time,
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    name: &'static str,
    dense: DenseSolver,
) -> Result<RiccatiSolution> {
    let first = match blocks::decoupled(problem) {
        Some(blocks) => blocks::solve(time, problem, roles, options, &blocks, dense),
        None => match small::solve_whole(time, problem, options) {
            Some(solution) => Ok(solution),
            None => dense(problem, roles, options, true),
        },
    };
    let method = verify::Method {
        name,
        selects: false,
    };
    verify::first_verified(
        time,
        problem,
        roles,
        (method, first),
        (verify::SCHUR, &|| {
            schur_method(time, problem, roles, options)
        }),
    )
}

/// The second method (`schur.rs`) with the same refinement and checks as the first.
fn schur_method(
    time: Time,
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
) -> Result<RiccatiSolution> {
    let std = Standard::new(problem, roles)?;
    let scaled = Scaled::new(&std);
    let mut z = schur::stable_solution(time, &scaled).map_err(|failure| {
        let fallback = NoSolution::Breakdown {
            method: "Schur method",
            reason: failure.reason(),
        };
        diagnose(time, &std, roles, fallback)
    })?;
    let refinement_steps = refine(time, &scaled, &mut z, NewtonPolicy::REFINE);
    let finishing = Finishing {
        with_residual: true,
        marginal: false,
    };
    finish(
        time,
        (problem, roles, options),
        (&std, &scaled),
        &z,
        (0, refinement_steps),
        finishing,
    )
}

/// Newton's method on the scaled problem with the dynamic Lyapunov (CARE) or Stein (DARE)
/// solver for the corrections.
pub(super) fn refine(time: Time, s: &Scaled, z: &mut DMatrix<f64>, policy: NewtonPolicy) -> usize {
    match time {
        Time::Continuous => {
            newton::newton_kleinman(s, z, policy, |f, c| linalg::lyapunov(f, c).ok())
        }
        Time::Discrete => newton::newton_hewer(s, z, policy, |f, c| linalg::stein(f, c).ok()),
    }
}

/// The start of Newton's method towards the maximal solution: the same problem with Q replaced
/// by a multiple of the identity (whose stabilising solution exists when the pair is
/// stabilisable).
pub(super) fn maximal_start(scaled: &Scaled) -> Scaled {
    let n = scaled.a.nrows();
    let weight = scaled.q.norm().max(scaled.g.norm()).max(1.0) / (n as f64).sqrt();
    Scaled {
        q: DMatrix::identity(n, n) * weight,
        ..scaled.clone()
    }
}

/// How `finish` treats a candidate.
#[derive(Clone, Copy)]
pub(super) struct Finishing {
    /// Compute the residual (else NaN: the blocks' assembled solution gets one).
    pub with_residual: bool,
    /// Accept a closed loop on the stability boundary (a maximal solution).
    pub marginal: bool,
}

/// From the scaled solution Z to the checked solution of the original problem, with the
/// iteration and refinement counts.
pub(super) fn finish(
    time: Time,
    (problem, roles, options): (&Problem, &Roles, &SolveOptions),
    (std, scaled): (&Standard, &Scaled),
    z: &DMatrix<f64>,
    (iterations, refinement_steps): (usize, usize),
    how: Finishing,
) -> Result<RiccatiSolution> {
    let y = scaled.unscale(z);
    let k_standard = std.standard_gain(time, &y, roles)?;
    let closed_loop_eigenvalues = checked_closed_loop(time, std, &k_standard, roles, how.marginal)?;
    let gain = std.original_gain(k_standard.clone());
    let x = std.original_solution(y);
    let relative_residual = if how.with_residual {
        relative_residual(time, problem, &x)
    } else {
        f64::NAN
    };
    let condition_estimate = options
        .condition_estimate
        .then(|| condition_estimate(time, std, &k_standard, &x, problem));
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
