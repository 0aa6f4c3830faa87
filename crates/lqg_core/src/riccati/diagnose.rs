//! Why no stabilising solution came out (`diagnose`: a structural cause when one is found), the
//! closed-loop check of a candidate, the acceptance of a maximal solution, and Byers' condition
//! estimate.

use nalgebra::{Complex, DMatrix};

use super::{Problem, RiccatiSolution, Roles, Standard, Time};
use crate::error::{Cancel, LqgError, NoSolution, Result};
use crate::linalg::{self, Stopped};
use crate::tolerances as tol;

/// An unstable or marginal mode of the standard problem that the input cannot reach (the PBH
/// test at the open-loop eigenvalues), which rules out a stabilising solution.
pub(crate) fn unstabilizable_mode(time: Time, std: &Standard, roles: &Roles) -> Option<NoSolution> {
    let rounding = tol::eigenvalue_rounding(std.a.nrows(), linalg::balanced_norm(&std.a));
    let marginal = |lambda: &Complex<f64>| match time {
        Time::Continuous => {
            lambda.re >= -tol::OPEN_LOOP_BOUNDARY * (1.0 + lambda.norm()) - rounding
        }
        Time::Discrete => lambda.norm() >= 1.0 - tol::OPEN_LOOP_BOUNDARY - rounding,
    };
    linalg::eigenvalues(&std.a)
        .into_iter()
        .filter(|l| marginal(l))
        .find(|l| linalg::pbh_ratio(&std.a, &std.b, *l, true) <= tol::RANK_TOLERANCE)
        .map(|l| NoSolution::NotStabilizable {
            a: roles.a,
            b: roles.b,
            re: l.re,
            im: l.im,
        })
}

/// Why no stabilising solution came out: a structural cause when one is found, else `fallback`.
pub(crate) fn diagnose(
    time: Time,
    std: &Standard,
    roles: &Roles,
    fallback: NoSolution,
) -> LqgError {
    let n = std.a.nrows();
    if let Some(cause) = unstabilizable_mode(time, std, roles) {
        return cause.into();
    }
    // A mode invisible in Q only rules out a stabilising solution on the stability boundary
    // (strictly unstable ones are mirrored).
    let rounding = tol::eigenvalue_rounding(n, linalg::balanced_norm(&std.a));
    let on_boundary = |lambda: &Complex<f64>| match time {
        Time::Continuous => {
            lambda.re.abs() <= tol::OPEN_LOOP_BOUNDARY * (1.0 + lambda.norm()) + rounding
        }
        Time::Discrete => (lambda.norm() - 1.0).abs() <= tol::OPEN_LOOP_BOUNDARY + rounding,
    };
    let open_loop = linalg::eigenvalues(&std.a);
    let q_semidefinite = linalg::smallest_symmetric_eigenvalue(&std.q)
        >= -100.0 * n as f64 * f64::EPSILON * linalg::norm1(&std.q);
    if q_semidefinite {
        for lambda in open_loop.iter().filter(|l| on_boundary(l)) {
            if linalg::pbh_ratio(&std.a, &std.q, *lambda, false) <= tol::RANK_TOLERANCE {
                return NoSolution::NotDetectable {
                    q: roles.q,
                    a: roles.a,
                    re: lambda.re,
                    im: lambda.im,
                }
                .into();
            }
        }
    }
    let g = std.g();
    match time {
        Time::Continuous => {
            let mut h = DMatrix::zeros(2 * n, 2 * n);
            h.view_mut((0, 0), (n, n)).copy_from(&std.a);
            h.view_mut((0, n), (n, n)).copy_from(&(-&g));
            h.view_mut((n, 0), (n, n)).copy_from(&(-&std.q));
            h.view_mut((n, n), (n, n)).copy_from(&(-std.a.transpose()));
            // Relative to the eigenvalue's own size (a defective pair on the axis moves by
            // sqrt(eps)), with a floor at the rounding level of H.
            let scale = linalg::norm1(&h).max(f64::MIN_POSITIVE);
            if let Some(l) = linalg::eigenvalues(&h).into_iter().find(|l| {
                l.re.abs() <= tol::HAMILTONIAN_AXIS * l.norm() + tol::HAMILTONIAN_AXIS_FLOOR * scale
            }) {
                return NoSolution::ImaginaryAxis { re: l.re, im: l.im }.into();
            }
        }
        Time::Discrete => {
            if let Some((ai, _)) = linalg::inverse_and_log_det(&std.a, false) {
                let ait = ai.transpose();
                let mut s = DMatrix::zeros(2 * n, 2 * n);
                s.view_mut((0, 0), (n, n))
                    .copy_from(&(&std.a + &g * &ait * &std.q));
                s.view_mut((0, n), (n, n)).copy_from(&(-(&g * &ait)));
                s.view_mut((n, 0), (n, n)).copy_from(&(-(&ait * &std.q)));
                s.view_mut((n, n), (n, n)).copy_from(&ait);
                if let Some(l) = linalg::eigenvalues(&s)
                    .into_iter()
                    .find(|l| (l.norm() - 1.0).abs() <= tol::UNIT_CIRCLE)
                {
                    return NoSolution::UnitCircle { modulus: l.norm() }.into();
                }
            }
        }
    }
    fallback.into()
}

/// The closed-loop eigenvalues of the standard problem, or the error if one is not stable. With
/// `marginal` (an almost-stabilising solution) the closed left half-plane / closed unit disc is
/// accepted, up to 1e-6 of an eigenvalue's size, which Newton's linear convergence to a marginal
/// solution leaves.
pub(crate) fn checked_closed_loop(
    time: Time,
    std: &Standard,
    k_standard: &DMatrix<f64>,
    roles: &Roles,
    marginal: bool,
) -> Result<Vec<Complex<f64>>> {
    let closed = &std.a - &std.b * k_standard;
    let eigenvalues = linalg::eigenvalues(&closed);
    let margin = if marginal {
        tol::MARGINAL_CLOSED_LOOP
    } else {
        0.0
    };
    let unstable = eigenvalues.iter().find(|l| match (time, marginal) {
        (Time::Continuous, false) => l.re >= 0.0,
        (Time::Discrete, false) => l.norm() >= 1.0,
        (Time::Continuous, true) => l.re > margin * (1.0 + l.norm()),
        (Time::Discrete, true) => l.norm() > 1.0 + margin,
    });
    if eigenvalues.is_empty() {
        let fallback = NoSolution::Breakdown {
            method: "closed-loop check",
            reason: "the closed-loop eigenvalues did not converge",
        };
        return Err(diagnose(time, std, roles, fallback));
    }
    if let Some(l) = unstable {
        let fallback = NoSolution::NotStabilizing { re: l.re, im: l.im };
        return Err(diagnose(time, std, roles, fallback));
    }
    Ok(eigenvalues)
}

/// A maximal solution is returned only if it solves the equation: relative residual at most
/// sqrt(eps) (Newton's method stalls far from it where no solution exists).
pub(crate) fn accept_maximal(
    time: Time,
    mut solution: RiccatiSolution,
    std: &Standard,
    roles: &Roles,
) -> Result<RiccatiSolution> {
    if solution.info.relative_residual <= f64::EPSILON.sqrt() {
        // A marginal solution's condition number is infinite (the Lyapunov / Stein operator of its
        // closed loop is singular); the estimate would only measure how close Newton stopped.
        solution.info.condition_estimate = solution.info.condition_estimate.map(|_| f64::INFINITY);
        Ok(solution)
    } else {
        Err(diagnose(
            time,
            std,
            roles,
            NoSolution::NotConverged {
                method: "Newton iteration to the maximal solution",
                iterations: solution.info.refinement_steps,
            },
        ))
    }
}

/// `first`, or where it failed in a way for which the maximal solution is worth looking for and
/// `allow_marginal` asks for it, the maximal solution from `maximal` if that one is found
/// (otherwise still `first`, whose diagnosis is the one to report; an interruption stops).
pub(crate) fn or_maximal(
    first: Result<RiccatiSolution>,
    allow_marginal: bool,
    maximal: impl FnOnce() -> Result<RiccatiSolution>,
) -> Result<RiccatiSolution> {
    if allow_marginal && marginal_case(&first) {
        match maximal() {
            Ok(solution) => return Ok(solution),
            Err(LqgError::Interrupted) => return Err(LqgError::Interrupted),
            Err(_) => {}
        }
    }
    first
}

/// The errors for which the maximal solution is worth looking for.
fn marginal_case(result: &Result<RiccatiSolution>) -> bool {
    matches!(
        result,
        Err(LqgError::NoStabilizingSolution(
            NoSolution::ImaginaryAxis { .. }
                | NoSolution::UnitCircle { .. }
                | NoSolution::NotDetectable { .. }
                | NoSolution::NotStabilizing { .. }
                | NoSolution::NotConverged { .. }
                | NoSolution::Breakdown { .. }
                | NoSolution::ResidualTooLarge { .. }
                | NoSolution::NotCertified { .. }
                | NoSolution::StabilityNotCertified { .. }
                | NoSolution::BothFailed { .. }
        ))
    )
}

/// Byers' condition estimate of X, with the closed-loop operator's inverse measured at the identity
/// (||Omega^-1|| = ||Omega^-1(I)||): CARE (Lyapunov operator)
/// (||Q|| + 2||A|| ||X|| + ||G|| ||X||^2) ||Omega^-1|| / ||X||; DARE (Stein operator)
/// (||Q|| + ||A||^2 ||X|| + ||G|| ||A||^2 ||X||^2) ||Omega^-1|| / ||X||. The norms are Frobenius
/// norms: of the original Q, A and X, of the standard problem's G, and of Omega^-1(I).
pub(crate) fn byers_estimate(
    time: Time,
    [q_norm, a_norm, g_norm, x_norm]: [f64; 4],
    inverse_at_identity_norm: f64,
) -> f64 {
    let x_norm = x_norm.max(f64::MIN_POSITIVE);
    let (linear, quadratic) = match time {
        Time::Continuous => (2.0 * a_norm, 1.0),
        Time::Discrete => (a_norm * a_norm, a_norm * a_norm),
    };
    let numerator = q_norm + linear * x_norm + g_norm * quadratic * x_norm * x_norm;
    numerator * inverse_at_identity_norm / x_norm
}

/// `byers_estimate` of a solution of the dynamic solvers (infinite when the operator's inverse
/// cannot be computed), or `Interrupted`.
pub(crate) fn condition_estimate(
    time: Time,
    std: &Standard,
    k_standard: &DMatrix<f64>,
    x: &DMatrix<f64>,
    p: &Problem,
    cancel: Cancel,
) -> Result<f64> {
    let closed = &std.a - &std.b * k_standard;
    let identity = DMatrix::identity(x.nrows(), x.ncols());
    let inverse_at_identity = match time {
        Time::Continuous => linalg::lyapunov(&closed, &identity, cancel),
        Time::Discrete => linalg::stein(&closed, &identity, cancel),
    };
    let inverse_at_identity = match inverse_at_identity {
        Ok(inverse) => inverse,
        Err(Stopped::Interrupted) => return Err(LqgError::Interrupted),
        Err(Stopped::NotConverged { .. }) => return Ok(f64::INFINITY),
    };
    let norms = [p.q.norm(), p.a.norm(), std.g().norm(), x.norm()];
    Ok(byers_estimate(time, norms, inverse_at_identity.norm()))
}
