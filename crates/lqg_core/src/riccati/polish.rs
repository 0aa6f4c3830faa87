//! Newton refinement on the original equation, with S and E kept.
//!
//! Both methods refine in the standard scaled coordinates, where the cross term has been folded
//! into `A - B R^-1 S'` and `Q - S R^-1 S'`. When S is large against R that fold is itself
//! inexact (`Q - S R^-1 S'` can lose all of Q), and no refinement there recovers what it lost.
//! A candidate whose residual is not already at the rounding level is therefore refined once
//! more on the equation as given: the Newton correction of the CARE solves the Lyapunov equation
//! `F' D + D F = -res(X)`, of the DARE the Stein equation `F' D F - D = -res(X)`, with
//! `F = E^-1 (A - B K)` and `E' dX E = D`.

use nalgebra::DMatrix;

use super::{newton, NewtonPolicy, Problem, RiccatiSolution, Standard, Time};
use crate::linalg;

/// The residual of the original equation at X and its gain K.
fn residual(time: Time, p: &Problem, x: &DMatrix<f64>) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let n = x.nrows();
    let e = p.e.cloned().unwrap_or_else(|| DMatrix::identity(n, n));
    let (coupling, middle) = match time {
        Time::Continuous => (e.transpose() * x * p.b, p.r.clone()),
        Time::Discrete => (p.a.transpose() * x * p.b, p.r + p.b.transpose() * x * p.b),
    };
    let coupling = match p.s {
        Some(s) => coupling + s,
        None => coupling,
    };
    let k = linalg::solve_symmetric(&middle, &coupling.transpose())?;
    let mut res = match time {
        Time::Continuous => {
            let t1 = p.a.transpose() * x * &e;
            &t1 + t1.transpose() - &coupling * &k + p.q
        }
        Time::Discrete => p.a.transpose() * x * p.a - e.transpose() * x * &e - &coupling * &k + p.q,
    };
    linalg::symmetrize(&mut res);
    Some((res, k))
}

fn terms(time: Time, p: &Problem, x: &DMatrix<f64>) -> f64 {
    let n = x.nrows();
    let e = p.e.cloned().unwrap_or_else(|| DMatrix::identity(n, n));
    match time {
        Time::Continuous => 2.0 * (p.a.transpose() * x * &e).norm() + p.q.norm(),
        Time::Discrete => {
            (p.a.transpose() * x * p.a).norm() + (e.transpose() * x * &e).norm() + p.q.norm()
        }
    }
}

/// The candidate after Newton refinement on the original equation, if that lowered its
/// residual and kept its closed loop stable; else `None`.
pub(super) fn polish(
    time: Time,
    p: &Problem,
    std: &Standard,
    s: &RiccatiSolution,
) -> Option<RiccatiSolution> {
    let mut x = s.x.clone();
    let e_inverse = std.e_inverse.as_ref();
    let steps = newton::newton(
        &mut x,
        NewtonPolicy::REFINE,
        |x| residual(time, p, x),
        |x| terms(time, p, x),
        |_, res, k| {
            let closed = p.a - p.b * k;
            let f = match e_inverse {
                Some(ei) => ei * closed,
                None => closed,
            };
            let d = match time {
                Time::Continuous => linalg::lyapunov(&f, res).ok()?,
                Time::Discrete => linalg::stein(&f, res).ok()?,
            };
            Some(match e_inverse {
                Some(ei) => ei.transpose() * d * ei,
                None => d,
            })
        },
    );
    if steps == 0 {
        return None;
    }
    linalg::symmetrize(&mut x);
    let (_, gain) = residual(time, p, &x)?;
    let closed = p.a - p.b * &gain;
    let closed = match e_inverse {
        Some(ei) => ei * closed,
        None => closed,
    };
    let eigenvalues = linalg::eigenvalues(&closed);
    let stable = !eigenvalues.is_empty() && eigenvalues.iter().all(|l| time.stable(l));
    if !stable {
        return None;
    }
    let mut polished = s.clone();
    polished.info.relative_residual = super::relative_residual(time, p, &x);
    polished.info.refinement_steps += steps;
    polished.x = x;
    polished.gain = gain;
    polished.closed_loop_eigenvalues = eigenvalues;
    Some(polished)
}
