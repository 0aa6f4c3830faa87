//! What every returned solution must pass, and the choice between the two methods.
//!
//! A candidate is accepted when its closed loop is strictly stable (checked where it is built)
//! and its relative residual (`relative_residual`) is at most a small multiple of the rounding
//! level scaled by the solution's condition number: a residual the problem's conditioning cannot
//! explain means the candidate is not a solution, whatever produced it. The tolerances of the
//! check are in `tolerances.rs` with the solvers' others.

use nalgebra::DMatrix;

use super::{
    condition_estimate, diagnose, polish, relative_residual, unstabilizable_mode, Problem,
    RiccatiSolution, Roles, Standard, Time,
};
use crate::error::{LqgError, NoSolution, Result};
use crate::tolerances as tol;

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

/// Closed-loop eigenvalues within `BOUNDARY_MARGIN` (relative) of the stability boundary are
/// checked for a structural cause there: rounding can put an eigenvalue that no feedback moves off the
/// boundary just inside it. Every candidate is checked for an unreachable boundary mode (the PBH
/// test). A Schur-method candidate is also checked for Hamiltonian eigenvalues on the imaginary
/// axis (symplectic ones on the unit circle), as `diagnose` finds them: that method selects
/// eigenvalues by the computed sign of their real part, so it "separates" a defective pair on
/// the axis that rounding split by sqrt(eps), where the sign iteration and the doubling do not
/// converge (their success is itself evidence that the spectrum is split).
fn near_boundary(time: Time, s: &RiccatiSolution) -> bool {
    s.closed_loop_eigenvalues.iter().any(|l| match time {
        Time::Continuous => l.re >= -tol::BOUNDARY_MARGIN * (1.0 + l.norm()),
        Time::Discrete => l.norm() >= 1.0 - tol::BOUNDARY_MARGIN,
    })
}

/// The relative condition estimate of a candidate of the original problem.
fn kappa(time: Time, p: &Problem, std: &Standard, s: &RiccatiSolution) -> f64 {
    if let Some(kappa) = s.info.condition_estimate {
        return kappa;
    }
    let k_standard: DMatrix<f64> = match &std.cross_gain {
        Some(cross) => &s.gain - cross,
        None => s.gain.clone(),
    };
    condition_estimate(time, std, &k_standard, &s.x, p)
}

/// Skeel's componentwise condition number || |M^-1| |M| ||_inf of the matrix the residual solves
/// with (R for the CARE, R + B'XB for the DARE): the residual's own relative rounding error is
/// about eps times it. 1 for a diagonal matrix (exact row scaling), infinite when singular.
fn skeel_condition(m: &DMatrix<f64>) -> f64 {
    let k = m.nrows();
    let diagonal = (0..k).all(|i| (0..k).all(|j| i == j || m[(i, j)] == 0.0));
    if diagonal {
        return 1.0;
    }
    let Some((inverse, _)) = crate::linalg::inverse_and_log_det(m, false) else {
        return f64::INFINITY;
    };
    let product = inverse.abs() * m.abs();
    product.row_iter().map(|row| row.sum()).fold(0.0, f64::max)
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
    // The matrix the residual solves with (no copy of R on the CARE's fast path).
    let (condition, name) = match time {
        Time::Continuous => (skeel_condition(p.r), "R"),
        Time::Discrete => (
            skeel_condition(&(p.r + p.b.transpose() * &s.x * p.b)),
            "R + B'XB",
        ),
    };
    if condition * f64::EPSILON > tol::residual_ceiling() {
        return Err(NoSolution::Uncertifiable { name, condition }.into());
    }
    let residual = s.info.relative_residual;
    let n = p.a.nrows();
    let near = near_boundary(time, &s);
    let polish_bound = tol::POLISH_FACTOR * n as f64 * f64::EPSILON;
    if residual <= polish_bound && !near {
        return Ok(s);
    }
    let std = Standard::new(p, roles)?;
    if near {
        if let Some(cause) = unstabilizable_mode(time, &std, roles) {
            return Err(cause.into());
        }
    }
    if near && selects {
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
    if residual > polish_bound {
        if let Some(polished) = polish::polish(time, p, &std, &s) {
            if polished.info.relative_residual < residual {
                s = polished;
            }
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
    let bound = residual_bound(n, kappa(time, p, &std, &s));
    if residual <= bound {
        Ok(s)
    } else {
        Err(NoSolution::ResidualTooLarge {
            method,
            residual,
            bound,
        }
        .into())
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
) -> Result<RiccatiSolution> {
    let first_error = match verify(time, p, roles, first.0, first.1) {
        Ok(s) => return Ok(s),
        Err(LqgError::NoStabilizingSolution(e)) => e,
        Err(other) => return Err(other),
    };
    let second_error = match verify(time, p, roles, second.0, second.1()) {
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
