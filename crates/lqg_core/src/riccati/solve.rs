//! What the CARE and DARE solvers share around their first methods: the route of a problem
//! (decoupled blocks, the fixed-size path or the dense method, then the Schur method when the
//! first answer does not pass the verification), and what every method does with a prepared
//! problem (`Prepared`): the diagnosis of a failure, the Newton refinement on the dynamic path,
//! and the way from a scaled solution to a checked solution of the original problem.

use std::cell::Cell;

use nalgebra::DMatrix;

use super::{
    accept_maximal, blocks, checked_closed_loop, condition_estimate, diagnose, newton,
    relative_residual, schur, small, verify, NewtonPolicy, Problem, RiccatiSolution, Roles, Scaled,
    SolveInfo, SolveOptions, Standard, Time,
};
use crate::error::{poll, Cancel, LqgError, NoSolution, Result};
use crate::linalg::{self, Stopped};

/// A dense first method; its fourth argument says whether to compute the residual (the blocks
/// skip it: the assembled solution's residual is computed once).
pub(super) type DenseSolver =
    fn(&Problem, &Roles, &SolveOptions, bool, Cancel) -> Result<RiccatiSolution>;

/// The first method (`name`, run as `dense` on whatever the fixed-size path does not take),
/// verified, else the Schur method, verified.
pub(super) fn first_then_schur(
    time: Time,
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    name: &'static str,
    dense: DenseSolver,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    let first = match blocks::decoupled(problem) {
        Some(blocks) => blocks::solve(time, problem, roles, options, &blocks, dense, cancel),
        None => match small::solve_whole(time, problem, options) {
            Some(solution) => Ok(solution),
            None => dense(problem, roles, options, true, cancel),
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
            schur_method(time, problem, roles, options, cancel)
        }),
        cancel,
    )
}

/// A validated problem prepared for a method: the standard and scaled problems with the
/// caller's names and options, and what every method does with them.
pub(super) struct Prepared<'a> {
    pub time: Time,
    pub problem: &'a Problem<'a>,
    pub roles: &'a Roles,
    pub options: &'a SolveOptions,
    pub cancel: Cancel<'a>,
    pub std: Standard,
    pub scaled: Scaled,
}

impl<'a> Prepared<'a> {
    pub fn new(
        time: Time,
        problem: &'a Problem<'a>,
        roles: &'a Roles,
        options: &'a SolveOptions,
        cancel: Cancel<'a>,
    ) -> Result<Self> {
        let std = Standard::new(problem, roles)?;
        let scaled = Scaled::new(&std);
        Ok(Prepared {
            time,
            problem,
            roles,
            options,
            cancel,
            std,
            scaled,
        })
    }

    /// The error for a method's failure: a structural cause if `diagnose` finds one.
    pub fn fail(&self, fallback: NoSolution) -> LqgError {
        diagnose(self.time, &self.std, self.roles, fallback)
    }

    /// Newton's method on the scaled problem with the dynamic Lyapunov (CARE) or Stein (DARE)
    /// solver for the corrections; its steps, or `Interrupted`.
    pub fn refine(&self, z: &mut DMatrix<f64>, policy: NewtonPolicy) -> Result<usize> {
        let (s, cancel) = (&self.scaled, self.cancel);
        let interrupted = Cell::new(false);
        let correction = |solved: std::result::Result<DMatrix<f64>, Stopped>| match solved {
            Ok(d) => Some(d),
            Err(Stopped::Interrupted) => {
                interrupted.set(true);
                None
            }
            Err(Stopped::NotConverged { .. }) => None,
        };
        let steps = match self.time {
            Time::Continuous => newton::newton_kleinman(s, z, policy, |f, c| {
                correction(linalg::lyapunov(f, c, cancel))
            }),
            Time::Discrete => {
                newton::newton_hewer(s, z, policy, |f, c| correction(linalg::stein(f, c, cancel)))
            }
        };
        if interrupted.get() {
            return Err(LqgError::Interrupted);
        }
        Ok(steps)
    }

    /// The start of Newton's method towards the maximal solution: the same problem with Q
    /// replaced by a multiple of the identity (whose stabilising solution exists when the pair
    /// is stabilisable).
    pub fn maximal_start(&self) -> Scaled {
        let scaled = &self.scaled;
        let n = scaled.a.nrows();
        let weight = scaled.q.norm().max(scaled.g.norm()).max(1.0) / (n as f64).sqrt();
        Scaled {
            q: DMatrix::identity(n, n) * weight,
            ..scaled.clone()
        }
    }

    /// From the scaled solution Z to the checked solution of the original problem, with the
    /// iteration and refinement counts; without the residual (NaN) unless `with_residual` (the
    /// blocks' assembled solution gets one).
    pub fn finish(
        &self,
        z: &DMatrix<f64>,
        counts: (usize, usize),
        with_residual: bool,
    ) -> Result<RiccatiSolution> {
        self.finish_with(z, counts, with_residual, false)
    }

    /// `finish` for a maximal solution (closed loop on the boundary accepted), kept only if it
    /// solves the equation (`accept_maximal`).
    pub fn finish_maximal(
        &self,
        z: &DMatrix<f64>,
        counts: (usize, usize),
    ) -> Result<RiccatiSolution> {
        let solution = self.finish_with(z, counts, true, true)?;
        accept_maximal(self.time, solution, &self.std, self.roles)
    }

    fn finish_with(
        &self,
        z: &DMatrix<f64>,
        (iterations, refinement_steps): (usize, usize),
        with_residual: bool,
        marginal: bool,
    ) -> Result<RiccatiSolution> {
        let (time, std, roles, problem) = (self.time, &self.std, self.roles, self.problem);
        let y = self.scaled.unscale(z);
        let k_standard = std.standard_gain(time, &y, roles)?;
        let closed_loop_eigenvalues = checked_closed_loop(time, std, &k_standard, roles, marginal)?;
        let gain = std.original_gain(k_standard.clone());
        let x = std.original_solution(y);
        let relative_residual = if with_residual {
            relative_residual(time, problem, &x)
        } else {
            f64::NAN
        };
        let condition_estimate = if self.options.condition_estimate {
            Some(condition_estimate(
                time,
                std,
                &k_standard,
                &x,
                problem,
                self.cancel,
            )?)
        } else {
            None
        };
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
}

/// The second method (`schur.rs`) with the same refinement and checks as the first.
fn schur_method(
    time: Time,
    problem: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    poll(cancel)?;
    let prepared = Prepared::new(time, problem, roles, options, cancel)?;
    let mut z =
        schur::stable_solution(time, &prepared.scaled, cancel).map_err(
            |failure| match failure {
                schur::Failure::Interrupted => LqgError::Interrupted,
                _ => prepared.fail(NoSolution::Breakdown {
                    method: "Schur method",
                    reason: failure.reason(),
                }),
            },
        )?;
    let refinement_steps = prepared.refine(&mut z, NewtonPolicy::REFINE)?;
    prepared.finish(&z, (0, refinement_steps), true)
}
