//! Newton refinement on the original equation, with S and E kept.
//!
//! Both methods refine in the standard scaled coordinates, where the cross term has been folded
//! into `A - B R^-1 S'` and `Q - S R^-1 S'`. When S is large against R that fold is itself
//! inexact (`Q - S R^-1 S'` can lose all of Q), and no refinement there recovers what it lost.
//! A candidate whose residual is not already at the rounding level is therefore refined once
//! more on the equation as given: the Newton correction of the CARE solves the Lyapunov equation
//! `F' D + D F = -res(X)`, of the DARE the Stein equation `F' D F - D = -res(X)`, with
//! `F = E^-1 (A - B K)` and `E' dX E = D`. Where the float64 residual's own rounding (an
//! ill-conditioned R) would stop the iteration early, the residual is evaluated in double-double
//! (`accurate.rs`), and the iteration converges to the solution rounded to double precision.

use std::cell::{Cell, RefCell};

use nalgebra::DMatrix;

use super::accurate::{self, Evaluation, Unavailable};
use super::{newton, NewtonPolicy, Problem, RiccatiSolution, Standard, Time};
use crate::error::{Cancel, LqgError, Result};
use crate::linalg::{self, Stopped};

/// The float64 residual of the original equation at X and its gain K.
fn float_residual(
    time: Time,
    p: &Problem,
    x: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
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
/// residual and kept its closed loop stable, with that residual; else `None`; `Interrupted` if
/// `cancel` asks to stop. With `known` (the candidate's evaluation by `accurate::residual`) every
/// residual is evaluated that way, else in float64 (and the candidate's is its
/// `relative_residual`).
pub(super) fn polish(
    time: Time,
    p: &Problem,
    std: &Standard,
    s: &RiccatiSolution,
    known: Option<Evaluation>,
    cancel: Cancel,
) -> Result<Option<RiccatiSolution>> {
    let interrupted = Cell::new(false);
    let polished = refined(time, p, std, s, known, cancel, &interrupted);
    if interrupted.get() {
        return Err(LqgError::Interrupted);
    }
    Ok(polished)
}

fn refined(
    time: Time,
    p: &Problem,
    std: &Standard,
    s: &RiccatiSolution,
    known: Option<Evaluation>,
    cancel: Cancel,
    interrupted: &Cell<bool>,
) -> Option<RiccatiSolution> {
    let mut x = s.x.clone();
    let e_inverse = std.e_inverse.as_ref();
    let accurate = known.is_some();
    let residual = known.as_ref().map_or(s.info.relative_residual, |k| k.1);
    // The accurate evaluations so far (the candidate's first): the iterate Newton's method
    // keeps was evaluated when it was reached.
    let evaluated: RefCell<Vec<(DMatrix<f64>, Evaluation)>> =
        RefCell::new(known.into_iter().map(|k| (x.clone(), k)).collect());
    let evaluate = |x: &DMatrix<f64>| -> Option<Evaluation> {
        if let Some((_, known)) = evaluated.borrow().iter().find(|(at, _)| at == x) {
            return Some(known.clone());
        }
        match accurate::residual(time, p, x, cancel) {
            Ok(evaluation) => {
                evaluated.borrow_mut().push((x.clone(), evaluation.clone()));
                Some(evaluation)
            }
            Err(stop) => {
                if stop == Unavailable::Interrupted {
                    interrupted.set(true);
                }
                None
            }
        }
    };
    let steps = newton::newton(
        &mut x,
        NewtonPolicy::REFINE,
        |x| {
            if accurate {
                evaluate(x).map(|(res, _, k)| (res, k))
            } else {
                float_residual(time, p, x)
            }
        },
        |x| terms(time, p, x),
        |_, res, k| {
            let closed = p.a - p.b * k;
            let f = match e_inverse {
                Some(ei) => ei * closed,
                None => closed,
            };
            let solved = match time {
                Time::Continuous => linalg::lyapunov(&f, res, cancel),
                Time::Discrete => linalg::stein(&f, res, cancel),
            };
            if matches!(solved, Err(Stopped::Interrupted)) {
                interrupted.set(true);
            }
            let d = solved.ok()?;
            // Symmetric (the iterates stay exactly symmetric, as the residual assumes).
            Some(match e_inverse {
                Some(ei) => {
                    let mut dx = ei.transpose() * d * ei;
                    linalg::symmetrize(&mut dx);
                    dx
                }
                None => d,
            })
        },
    );
    if steps == 0 {
        return None;
    }
    let (relative, gain) = if accurate {
        let (_, relative, gain) = evaluate(&x)?;
        (relative, gain)
    } else {
        linalg::symmetrize(&mut x);
        let (_, gain) = float_residual(time, p, &x)?;
        (super::relative_residual(time, p, &x), gain)
    };
    if relative >= residual {
        return None;
    }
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
    polished.info.relative_residual = relative;
    polished.info.refinement_steps += steps;
    polished.x = x;
    polished.gain = gain;
    polished.closed_loop_eigenvalues = eigenvalues;
    Some(polished)
}
