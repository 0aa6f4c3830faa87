//! The first methods, on the scaled standard problem, for the dynamic solvers and the fixed-size
//! fast path alike: the CARE's stable invariant subspace by the matrix sign function of the
//! Hamiltonian, the DARE's stabilising solution by structure-preserving doubling (SDA-1).
//!
//! Generic over nalgebra's dimension types; `H` is the Hamiltonian's (twice the state's), passed
//! separately because stable Rust cannot compute it from a fixed size.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, DimMin, OMatrix};

use super::standard::{Alloc, ScaledOf};
use crate::error::Cancel;
use crate::linalg::{self, Stopped};
use crate::lu::Factor;
use crate::tolerances as tol;

/// Why the stable invariant subspace of the Hamiltonian did not give a solution.
pub(crate) enum SubspaceFailure {
    NotConverged(usize),
    NoGraph,
    Interrupted,
}

/// The solution Z of the scaled equation whose graph span([I; Z]) is the stable invariant
/// subspace of the Hamiltonian [[A, -G], [-Q, -A']], by its matrix sign function, and the sign
/// iteration's steps; `cancel` is polled every iteration.
pub(crate) fn sign_subspace<D, K, H>(
    s: &ScaledOf<D, K>,
    h_dim: H,
    cancel: Cancel,
) -> Result<(OMatrix<f64, D, D>, usize), SubspaceFailure>
where
    D: Dim,
    K: Dim,
    H: Factor + DimMin<D, Output = D>,
    DefaultAllocator:
        Alloc<D, K> + Allocator<H, H> + Allocator<H, D> + Allocator<D, H> + Allocator<H>,
{
    let (d, _) = s.a.shape_generic();
    let n = d.value();
    let mut h = OMatrix::<f64, H, H>::zeros_generic(h_dim, h_dim);
    h.generic_view_mut((0, 0), (d, d)).copy_from(&s.a);
    h.generic_view_mut((0, n), (d, d)).copy_from(&(-&s.g));
    h.generic_view_mut((n, 0), (d, d)).copy_from(&(-&s.q));
    h.generic_view_mut((n, n), (d, d))
        .copy_from(&(-s.a.transpose()));

    let (sign, iterations) = linalg::matrix_sign(h, cancel).map_err(|e| match e {
        Stopped::NotConverged { iterations } => SubspaceFailure::NotConverged(iterations),
        Stopped::Interrupted => SubspaceFailure::Interrupted,
    })?;
    // The stable invariant subspace span([I; Z]) is the null space of sign(H) + I:
    // [W12; W22 + I] Z = -[W11 + I; W21], solved in the least-squares sense.
    let identity = OMatrix::<f64, D, D>::identity_generic(d, d);
    let mut lhs = OMatrix::<f64, H, D>::zeros_generic(h_dim, d);
    let mut rhs = OMatrix::<f64, H, D>::zeros_generic(h_dim, d);
    lhs.generic_view_mut((0, 0), (d, d))
        .copy_from(&sign.generic_view((0, n), (d, d)));
    lhs.generic_view_mut((n, 0), (d, d))
        .copy_from(&(sign.generic_view((n, n), (d, d)) + &identity));
    rhs.generic_view_mut((0, 0), (d, d))
        .copy_from(&(-(sign.generic_view((0, 0), (d, d)) + &identity)));
    rhs.generic_view_mut((n, 0), (d, d))
        .copy_from(&(-sign.generic_view((n, 0), (d, d))));
    let qr = lhs.qr();
    let upper = qr.r();
    let rank_floor = upper.diagonal().amax() * tol::SUBSPACE_RANK * f64::EPSILON * n as f64;
    if upper.diagonal().iter().any(|v| v.abs() <= rank_floor) {
        return Err(SubspaceFailure::NoGraph);
    }
    let mut z = upper
        .solve_upper_triangular(&(qr.q().transpose() * rhs))
        .ok_or(SubspaceFailure::NoGraph)?;
    linalg::symmetrize(&mut z);
    Ok((z, iterations))
}

/// Why the doubling stopped without a solution.
pub(crate) enum DoublingFailure {
    /// I + G H is singular (it can be for an indefinite Q).
    Singular,
    NotConverged(usize),
    Interrupted,
}

/// SDA-1: A <- A (I + G H)^-1 A, G <- G + A (I + G H)^-1 G A', H <- H + A' H (I + G H)^-1 A,
/// with H -> the stabilising solution of Z = A' Z (I + G Z)^-1 A + Q; the solution and the steps.
/// `cancel` is polled every step.
pub(crate) fn doubling<D: Factor, K: Dim>(
    s: &ScaledOf<D, K>,
    cancel: Cancel,
) -> Result<(OMatrix<f64, D, D>, usize), DoublingFailure>
where
    DefaultAllocator: Alloc<D, K>,
{
    let (d, _) = s.a.shape_generic();
    let identity = OMatrix::<f64, D, D>::identity_generic(d, d);
    let (mut a, mut g, mut h) = (s.a.clone(), s.g.clone(), s.q.clone());
    for iteration in 1..=tol::MAX_DOUBLING_STEPS {
        if cancel() {
            return Err(DoublingFailure::Interrupted);
        }
        let lu = D::lu(&identity + &g * &h).ok_or(DoublingFailure::Singular)?;
        let (Some(wa), Some(wg)) = (D::lu_solve(&lu, &a), D::lu_solve(&lu, &g)) else {
            return Err(DoublingFailure::Singular);
        };
        let mut h_next = &h + a.transpose() * &h * &wa;
        let mut g_next = &g + &a * wg * a.transpose();
        linalg::symmetrize(&mut h_next);
        linalg::symmetrize(&mut g_next);
        let change = linalg::norm1(&(&h_next - &h));
        let size = linalg::norm1(&h_next);
        a = &a * wa;
        g = g_next;
        h = h_next;
        if !size.is_finite() {
            break;
        }
        if change <= tol::DOUBLING_CONVERGED * size || size == 0.0 {
            return Ok((h, iteration));
        }
    }
    Err(DoublingFailure::NotConverged(tol::MAX_DOUBLING_STEPS))
}
