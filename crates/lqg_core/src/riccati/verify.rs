//! What every returned solution must pass, and the choice between the two methods.
//!
//! A candidate is accepted when its closed loop is strictly stable (checked where it is built)
//! and its relative residual (`relative_residual`) is at most a small multiple of the rounding
//! level scaled by the solution's condition number: a residual the problem's conditioning cannot
//! explain means the candidate is not a solution, whatever produced it. The tolerances of the
//! check are in `tolerances.rs` with the solvers' others.

use nalgebra::{Complex, DMatrix};

use super::accurate::{self, Evaluation, Unavailable};
use super::{
    condition_estimate, diagnose, polish, relative_residual, unstabilizable_mode, Problem,
    RiccatiSolution, Roles, Standard, Time,
};
use crate::error::{poll, Cancel, LqgError, NoSolution, Result};
use crate::linalg;
use crate::tolerances as tol;
use crate::validate;

fn cheap_bound(n: usize) -> f64 {
    tol::CHEAP_FACTOR * n as f64 * f64::EPSILON
}

/// The residual bound for a solution of condition `kappa`.
pub(crate) fn residual_bound(n: usize, kappa: f64) -> f64 {
    let kappa = if kappa.is_nan() { f64::INFINITY } else { kappa };
    (tol::CONDITION_FACTOR * n as f64 * f64::EPSILON * kappa.max(1.0))
        .max(cheap_bound(n))
        .min(tol::residual_ceiling())
}

/// Where a candidate's closed-loop eigenvalues lie: how close the closest comes to the stability
/// boundary, against the margin `BOUNDARY_MARGIN` (relative) and the rounding of the computed
/// eigenvalues (`tol::eigenvalue_rounding` of the balanced closed loop).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Boundary {
    /// Every eigenvalue clear of the margin and the rounding.
    Clear,
    /// An eigenvalue within the margin: rounding can put an eigenvalue that no feedback moves
    /// off the boundary just inside it, so the candidate is checked for a structural cause
    /// there. Every candidate is checked for an unreachable boundary mode (the PBH test). A
    /// Schur-method candidate is also checked for Hamiltonian eigenvalues on the imaginary axis
    /// (symplectic ones on the unit circle), as `diagnose` finds them: that method selects
    /// eigenvalues by the computed sign of their real part, so it "separates" a defective pair
    /// on the axis that rounding split by sqrt(eps), where the sign iteration and the doubling
    /// do not converge (their success is itself evidence that the spectrum is split).
    Near,
    /// An eigenvalue within the rounding of the boundary: the closed loop cannot be certified
    /// stable, whatever method gave it (a doubling that converges at once, Q = 0 leaving X = 0,
    /// is no evidence of a split spectrum); a structural cause is looked for to say why.
    Uncertain,
}

fn boundary(time: Time, p: &Problem, s: &RiccatiSolution) -> Boundary {
    let distance = |l: &Complex<f64>| match time {
        Time::Continuous => -l.re,
        Time::Discrete => 1.0 - l.norm(),
    };
    let margin = |l: &Complex<f64>| match time {
        Time::Continuous => tol::BOUNDARY_MARGIN * (1.0 + l.norm()),
        Time::Discrete => tol::BOUNDARY_MARGIN,
    };
    let worst = |rounding: f64| {
        let eigenvalues = s.closed_loop_eigenvalues.iter();
        let within = |l: &&Complex<f64>| distance(l) <= margin(l) + rounding;
        match eigenvalues.clone().find(|l| distance(l) <= rounding) {
            Some(_) => Boundary::Uncertain,
            None if eigenvalues.clone().any(|l| within(&l)) => Boundary::Near,
            None => Boundary::Clear,
        }
    };
    let n = p.a.nrows();
    // First with a cheap bound of the closed loop's norm (enough for most candidates), then
    // with the norm of the balanced closed loop, which sets its eigenvalues' rounding.
    if p.e.is_none() {
        let bound = p.a.norm() + p.b.norm() * s.gain.norm();
        if worst(tol::eigenvalue_rounding(n, bound)) == Boundary::Clear {
            return Boundary::Clear;
        }
    }
    let closed = p.a - p.b * &s.gain;
    let closed = match p.e {
        Some(e) => match e.clone().lu().solve(&closed) {
            Some(m) if m.iter().all(|v| v.is_finite()) => m,
            _ => return Boundary::Uncertain,
        },
        None => closed,
    };
    worst(tol::eigenvalue_rounding(n, linalg::balanced_norm(&closed)))
}

/// The relative condition estimate of a candidate of the original problem.
fn kappa(
    time: Time,
    p: &Problem,
    std: &Standard,
    s: &RiccatiSolution,
    cancel: Cancel,
) -> Result<f64> {
    if let Some(kappa) = s.info.condition_estimate {
        return Ok(kappa);
    }
    let k_standard: DMatrix<f64> = match &std.cross_gain {
        Some(cross) => &s.gain - cross,
        None => s.gain.clone(),
    };
    condition_estimate(time, std, &k_standard, &s.x, p, cancel)
}

/// A method as the verification sees it: its name for messages, and whether it selects the
/// stable eigenvalues (the Schur method) rather than converging to them.
#[derive(Clone, Copy)]
pub(crate) struct Method {
    pub name: &'static str,
    pub selects: bool,
}

pub(crate) const SCHUR: Method = Method {
    name: "Schur method",
    selects: true,
};

/// The candidate if it passes the checks, else why not.
pub(crate) fn verify(
    time: Time,
    p: &Problem,
    roles: &Roles,
    method: Method,
    candidate: Result<RiccatiSolution>,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    let Method {
        name: method,
        selects,
    } = method;
    let mut s = candidate?;
    let finite = s.x.iter().chain(s.gain.iter()).all(|v| v.is_finite());
    if !finite {
        return Err(NoSolution::Breakdown {
            method,
            reason: "the solution is not finite",
        }
        .into());
    }
    if s.info.relative_residual.is_nan() {
        s.info.relative_residual = relative_residual(time, p, &s.x);
    }
    if !s.info.relative_residual.is_finite() {
        return Err(NoSolution::Breakdown {
            method,
            reason: "the residual is not finite (the solution's terms overflow)",
        }
        .into());
    }
    // The matrix the residual solves with (no copy of R on the CARE's fast path), its
    // condition and whether it is definite.
    let middle = match time {
        Time::Continuous => None,
        Time::Discrete => Some(p.r + p.b.transpose() * &s.x * p.b),
    };
    let (middle, name) = match &middle {
        Some(m) => (m, "R + B'XB"),
        None => (p.r, "R"),
    };
    let condition = linalg::skeel_condition(middle);
    let definite = validate::positive_definite(name, middle, middle.nrows()).is_ok();
    if condition * f64::EPSILON > tol::residual_ceiling() {
        return Err(NoSolution::Uncertifiable { name, condition }.into());
    }
    let n = p.a.nrows();
    let polish_bound = tol::POLISH_FACTOR * n as f64 * f64::EPSILON;
    // The float64 residual is itself uncertain by about eps * condition (relative); where that
    // can reach the polish bound, the accurate residual decides. So it does where that matrix
    // is indefinite: the quadratic term (E'XB + S) M^-1 (B'XE + S') then sums terms of both
    // signs, which can cancel to below their rounding (with A = 0 and Q = 0 it is the whole
    // equation, and the float64 residual of the solution is rounding noise, often exactly 0).
    let evaluation = if condition * f64::EPSILON > polish_bound || !definite {
        evaluate(time, p, &mut s, cancel)?
    } else {
        None
    };
    let residual = s.info.relative_residual;
    let place = boundary(time, p, &s);
    if residual <= polish_bound && place == Boundary::Clear {
        return Ok(s);
    }
    let std = Standard::new(p, roles)?;
    if place != Boundary::Clear {
        if let Some(cause) = unstabilizable_mode(time, &std, roles) {
            return Err(cause.into());
        }
    }
    if place == Boundary::Uncertain || (place == Boundary::Near && selects) {
        // What `diagnose` returns when it finds no structural cause (then ignored).
        let probe = NoSolution::NotConverged {
            method: "boundary check",
            iterations: 0,
        };
        if let LqgError::NoStabilizingSolution(cause) = diagnose(time, &std, roles, probe) {
            if structural(&cause) {
                return Err(cause.into());
            }
        }
    }
    if place == Boundary::Uncertain {
        let closest = s.closed_loop_eigenvalues.iter().copied().max_by(|x, y| {
            let key = |l: &Complex<f64>| match time {
                Time::Continuous => l.re,
                Time::Discrete => l.norm(),
            };
            key(x).total_cmp(&key(y))
        });
        let l = closest.unwrap_or_default();
        return Err(NoSolution::NotStabilizing { re: l.re, im: l.im }.into());
    }
    // Past this point the candidate is accepted only by the condition-scaled bound, which can
    // be far above the float64 residual's own rounding error (eps times the cancellation among
    // the equation's terms, which no condition number of R measures): the residual that decides
    // is the one in double-double.
    let evaluation = match evaluation {
        None if residual > cheap_bound(n) => evaluate(time, p, &mut s, cancel)?,
        known => known,
    };
    let residual = s.info.relative_residual;
    let accurate = evaluation.is_some();
    if residual > polish_bound {
        poll(cancel)?;
        // In double-double where the residual was evaluated so, else in float64.
        if let Some(polished) = polish::polish(time, p, &std, &s, evaluation, cancel)? {
            s = polished;
        }
    }
    let residual = s.info.relative_residual;
    if !residual.is_finite() {
        return Err(NoSolution::Breakdown {
            method,
            reason: "the residual is not finite (the solution's terms overflow)",
        }
        .into());
    }
    if residual <= cheap_bound(n) {
        return Ok(s);
    }
    let kappa = kappa(time, p, &std, &s, cancel)?;
    if kappa.is_nan() {
        // The closed loop's Lyapunov (Stein) equation, whose solution the estimate needs, came
        // out non-finite (its iteration overflowed): nothing certifies the closed loop's
        // stability, whatever its computed eigenvalues say (a far-from-normal closed loop moves
        // them by much more than their rounding bound). An iteration that merely stagnates
        // (an infinite estimate) leaves the eigenvalue test to decide, as before.
        return Err(NoSolution::StabilityNotCertified { method }.into());
    }
    let bound = residual_bound(n, kappa);
    if residual <= bound {
        Ok(s)
    } else if accurate {
        // Evaluated in double-double and refined there: no float64 neighbour does better that
        // Newton's method found, and the residual cannot tell the candidate from a non-solution.
        Err(NoSolution::NotCertified {
            method,
            residual,
            bound,
        }
        .into())
    } else {
        Err(NoSolution::ResidualTooLarge {
            method,
            residual,
            bound,
        }
        .into())
    }
}

/// The candidate's residual by `accurate::residual`, which replaces its float64 one; `None`
/// (the float64 one kept) where it cannot be computed (data beyond the splitting's range).
fn evaluate(
    time: Time,
    p: &Problem,
    s: &mut RiccatiSolution,
    cancel: Cancel,
) -> Result<Option<Evaluation>> {
    match accurate::residual(time, p, &s.x, cancel) {
        Ok(evaluation) => {
            s.info.relative_residual = evaluation.1;
            Ok(Some(evaluation))
        }
        Err(Unavailable::Interrupted) => Err(LqgError::Interrupted),
        Err(Unavailable::NotComputable) => Ok(None),
    }
}

/// A failure that proves there is no stabilising solution (rather than a method's failure).
fn structural(e: &NoSolution) -> bool {
    matches!(
        e,
        NoSolution::NotStabilizable { .. }
            | NoSolution::NotDetectable { .. }
            | NoSolution::ImaginaryAxis { .. }
            | NoSolution::UnitCircle { .. }
    )
}

/// The first method's verified result, else the second's, else the error that says most: a
/// structural cause if either found one, otherwise both methods' failures.
pub(crate) fn first_verified(
    time: Time,
    p: &Problem,
    roles: &Roles,
    first: (Method, Result<RiccatiSolution>),
    second: (Method, &dyn Fn() -> Result<RiccatiSolution>),
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    let first_error = match verify(time, p, roles, first.0, first.1, cancel) {
        Ok(s) => return Ok(s),
        Err(LqgError::NoStabilizingSolution(e)) => e,
        Err(other) => return Err(other),
    };
    let second_error = match verify(time, p, roles, second.0, second.1(), cancel) {
        Ok(s) => return Ok(s),
        Err(LqgError::NoStabilizingSolution(e)) => e,
        Err(other) => return Err(other),
    };
    if structural(&first_error) {
        return Err(first_error.into());
    }
    if structural(&second_error) {
        return Err(second_error.into());
    }
    Err(NoSolution::BothFailed {
        first: format!("{}: {first_error}", first.0.name),
        second: format!("{}: {second_error}", second.0.name),
    }
    .into())
}
