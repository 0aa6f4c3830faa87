//! Newton's method on a Riccati equation, for the dynamic solvers and the fixed-size fast path:
//! Newton–Kleinman for the CARE (a Lyapunov equation per step), Newton–Hewer for the DARE (a
//! Stein equation per step), on the scaled standard problem. How the correction equation is
//! solved is the caller's: iteratively on the dynamic path, through the Kronecker form on the
//! fixed-size one.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix};

use super::standard::{Alloc, ScaledOf};
use crate::linalg;
use crate::lu::Factor;

/// How a Newton iteration on a Riccati equation proceeds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NewtonPolicy {
    pub max_steps: usize,
    /// 0: refinement, stop at (and reject) the first step that does not reduce the residual.
    /// k > 0: convergence, take every step, keep the iterate of least residual, stop after k
    /// steps without a new least.
    pub patience: usize,
}

impl NewtonPolicy {
    /// Refinement of a solution that is already close (quadratic convergence).
    pub const REFINE: NewtonPolicy = NewtonPolicy {
        max_steps: 8,
        patience: 0,
    };
    /// From a stabilising start to the maximal solution (linear convergence when marginal).
    pub const CONVERGE: NewtonPolicy = NewtonPolicy {
        max_steps: 200,
        patience: 6,
    };
}

/// Newton's method on a Riccati equation: `evaluate(z)` gives the residual and what the step
/// needs (the gain), `step` the correction, `scale(z)` the size of the equation's terms at z.
/// Returns the steps that led to the iterate left in `z`.
pub(crate) fn newton<D: Dim, T>(
    z: &mut OMatrix<f64, D, D>,
    policy: NewtonPolicy,
    evaluate: impl Fn(&OMatrix<f64, D, D>) -> Option<(OMatrix<f64, D, D>, T)>,
    scale: impl Fn(&OMatrix<f64, D, D>) -> f64,
    step: impl Fn(&OMatrix<f64, D, D>, &OMatrix<f64, D, D>, &T) -> Option<OMatrix<f64, D, D>>,
) -> usize
where
    DefaultAllocator: Allocator<D, D>,
{
    let Some((mut res, mut extra)) = evaluate(z) else {
        return 0;
    };
    let mut res_norm = res.norm();
    let mut current = z.clone();
    let mut best_norm = res_norm;
    let mut stale = 0;
    let mut steps = 0;
    // Steps that led to the iterate returned (later ones without improvement are discarded).
    let mut best_steps = 0;
    for _ in 0..policy.max_steps {
        if res_norm <= f64::EPSILON * scale(&current) {
            break;
        }
        let Some(delta) = step(&current, &res, &extra) else {
            break;
        };
        let candidate = &current + delta;
        let Some((candidate_res, candidate_extra)) = evaluate(&candidate) else {
            break;
        };
        let candidate_norm = candidate_res.norm();
        if candidate_norm.is_nan() || (policy.patience == 0 && candidate_norm >= res_norm) {
            break;
        }
        current = candidate;
        res = candidate_res;
        extra = candidate_extra;
        res_norm = candidate_norm;
        steps += 1;
        if res_norm < best_norm {
            best_norm = res_norm;
            z.copy_from(&current);
            best_steps = steps;
            stale = 0;
        } else {
            stale += 1;
            if stale >= policy.patience {
                break;
            }
        }
    }
    best_steps
}

/// The scaled CARE residual A'Z + Z A - Z G Z + Q.
pub(crate) fn care_residual<D: Dim, K: Dim>(
    s: &ScaledOf<D, K>,
    z: &OMatrix<f64, D, D>,
) -> OMatrix<f64, D, D>
where
    DefaultAllocator: Alloc<D, K>,
{
    let za = z * &s.a;
    let mut r = za.transpose() + &za - z * &s.g * z + &s.q;
    linalg::symmetrize(&mut r);
    r
}

/// Newton–Kleinman: (A - G Z)' D + D (A - G Z) = -res(Z), with `lyapunov(F, C)` solving
/// F' D + D F + C = 0.
pub(crate) fn newton_kleinman<D: Dim, K: Dim>(
    s: &ScaledOf<D, K>,
    z: &mut OMatrix<f64, D, D>,
    policy: NewtonPolicy,
    lyapunov: impl Fn(&OMatrix<f64, D, D>, &OMatrix<f64, D, D>) -> Option<OMatrix<f64, D, D>>,
) -> usize
where
    DefaultAllocator: Alloc<D, K>,
{
    let q_norm = s.q.norm();
    newton(
        z,
        policy,
        |z| Some((care_residual(s, z), ())),
        |z| (z * &s.a).norm() * 2.0 + (z * &s.g * z).norm() + q_norm,
        |z, res, _| lyapunov(&(&s.a - &s.g * z), res),
    )
}

/// A residual and the gain it was formed with.
pub(crate) type ResidualAndGain<D, K> = (OMatrix<f64, D, D>, OMatrix<f64, K, D>);

/// The scaled DARE residual A'ZA - Z - (A'ZB)(R + B'ZB)^-1 (B'ZA) + Q and the gain at Z.
pub(crate) fn dare_residual<D: Dim, K: Factor>(
    s: &ScaledOf<D, K>,
    z: &OMatrix<f64, D, D>,
) -> Option<ResidualAndGain<D, K>>
where
    DefaultAllocator: Alloc<D, K>,
{
    let bz = s.b.transpose() * z;
    let mut middle = &s.r + &bz * &s.b;
    linalg::symmetrize(&mut middle);
    let bza = bz * &s.a;
    let k = linalg::solve_symmetric(&middle, &bza)?;
    let aza = s.a.transpose() * z * &s.a;
    let mut res = aza - z - bza.transpose() * &k + &s.q;
    linalg::symmetrize(&mut res);
    Some((res, k))
}

/// Newton–Hewer: (A - B K)' D (A - B K) - D = -res(Z), with `stein(F, C)` solving
/// F' D F - D + C = 0.
pub(crate) fn newton_hewer<D: Dim, K: Factor>(
    s: &ScaledOf<D, K>,
    z: &mut OMatrix<f64, D, D>,
    policy: NewtonPolicy,
    stein: impl Fn(&OMatrix<f64, D, D>, &OMatrix<f64, D, D>) -> Option<OMatrix<f64, D, D>>,
) -> usize
where
    DefaultAllocator: Alloc<D, K>,
{
    let q_norm = s.q.norm();
    newton(
        z,
        policy,
        |z| dare_residual(s, z),
        |z| 2.0 * (s.a.transpose() * z * &s.a).norm() + z.norm() + q_norm,
        |_, res, k| stein(&(&s.a - &s.b * k), res),
    )
}
