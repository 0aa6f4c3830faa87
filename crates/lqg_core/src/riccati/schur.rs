//! The second method: the stable invariant (deflating) subspace from an ordered real Schur form
//! (Laub 1979), on the same balanced and scaled problem as the first method.
//!
//! Why it is the fallback: its failure set is disjoint from the sign function's and the
//! doubling's. It inverts nothing that depends on Q or G (the doubling inverts I + G H, which is
//! singular for some indefinite Q; the sign iteration inverts the iterates), it cannot converge
//! to a non-stabilising solution (the eigenvalues are selected, not iterated towards), and it
//! treats an indefinite Q or R like any other.
//!
//! CARE: the Hamiltonian [[A, -G], [-Q, -A']], ordered with Re(lambda) < 0 first.
//! DARE: the symplectic pencil (M, L) = ([[A, 0], [-Q, I]], [[I, G], [0, A']]), whose stable
//! deflating subspace is span([I; Z]), through a Cayley transform: for M v = lambda L v,
//! (M - L)^-1 (M + L) v = (lambda + 1) / (lambda - 1) v and (M + L)^-1 (M - L) v =
//! (lambda - 1) / (lambda + 1) v, and either map sends the open unit disc to the open left
//! half-plane. The transform needs neither A nor L to be invertible (a singular A gives the
//! pencil eigenvalues 0 and infinity, which map to -1 and 1), only M - L or M + L, which are
//! singular exactly when 1 or -1 is an eigenvalue; of the two the better conditioned one is
//! inverted, and a pencil with eigenvalues at both 1 and -1 has no stabilising solution anyway
//! (they lie on the unit circle). This avoids a QZ algorithm, which nalgebra does not have.

use nalgebra::DMatrix;

use super::{Scaled, Time};
use crate::error::Cancel;
use crate::linalg;
use crate::schur::{ordered_schur, Refused};

/// Why the Schur method gave no solution.
#[derive(Debug, Clone, Copy)]
pub(super) enum Failure {
    /// The Schur iteration did not converge, a block swap was refused, or (DARE) both Cayley
    /// transforms were singular.
    Schur,
    /// The stable subspace does not have dimension n (eigenvalues on the boundary).
    Dimension,
    /// The stable subspace is not the graph of a matrix (its upper block is singular).
    NoGraph,
    /// The cancellation check asked to stop.
    Interrupted,
}

impl Failure {
    pub fn reason(self) -> &'static str {
        match self {
            Failure::Schur => "the ordered Schur form could not be computed",
            Failure::Dimension => "the stable subspace does not have the state's dimension",
            Failure::NoGraph => "the stable subspace is not the graph of a solution",
            Failure::Interrupted => "interrupted",
        }
    }
}

/// The scaled solution Z with span([I; Z]) the stable subspace; `cancel` is polled between the
/// reordering's swaps.
pub(super) fn stable_solution(
    time: Time,
    s: &Scaled,
    cancel: Cancel,
) -> Result<DMatrix<f64>, Failure> {
    let n = s.a.nrows();
    let identity = DMatrix::<f64>::identity(n, n);
    let matrix = match time {
        Time::Continuous => {
            let mut h = DMatrix::zeros(2 * n, 2 * n);
            h.view_mut((0, 0), (n, n)).copy_from(&s.a);
            h.view_mut((0, n), (n, n)).copy_from(&(-&s.g));
            h.view_mut((n, 0), (n, n)).copy_from(&(-&s.q));
            h.view_mut((n, n), (n, n)).copy_from(&(-s.a.transpose()));
            h
        }
        Time::Discrete => {
            // M - L and M + L.
            let mut minus = DMatrix::zeros(2 * n, 2 * n);
            minus
                .view_mut((0, 0), (n, n))
                .copy_from(&(&s.a - &identity));
            minus.view_mut((0, n), (n, n)).copy_from(&(-&s.g));
            minus.view_mut((n, 0), (n, n)).copy_from(&(-&s.q));
            minus
                .view_mut((n, n), (n, n))
                .copy_from(&(&identity - s.a.transpose()));
            let mut plus = minus.clone();
            plus.view_mut((0, 0), (n, n)).copy_from(&(&s.a + &identity));
            plus.view_mut((0, n), (n, n)).copy_from(&s.g);
            plus.view_mut((n, n), (n, n))
                .copy_from(&(&identity + s.a.transpose()));
            let condition = |m: &DMatrix<f64>| {
                linalg::inverse_and_log_det(m, false)
                    .map(|(inverse, _)| (linalg::norm1(m) * linalg::norm1(&inverse), inverse))
            };
            let candidates = [
                condition(&minus).map(|(c, inv)| (c, inv * &plus)),
                condition(&plus).map(|(c, inv)| (c, inv * &minus)),
            ];
            candidates
                .into_iter()
                .flatten()
                .min_by(|x, y| x.0.total_cmp(&y.0))
                .ok_or(Failure::Schur)?
                .1
        }
    };
    let schur = ordered_schur(&matrix, |l| l.re < 0.0, cancel).map_err(|e| match e {
        Refused::Interrupted => Failure::Interrupted,
        Refused::NotComputed => Failure::Schur,
    })?;
    if schur.selected != n {
        return Err(Failure::Dimension);
    }
    let u11 = schur.u.view((0, 0), (n, n)).into_owned();
    let u21 = schur.u.view((n, 0), (n, n)).into_owned();
    // Z = U21 U11^-1, i.e. U11' Z' = U21'. An ill-conditioned U11 (a huge X, as from a
    // barely stabilisable pair) is not refused here: the verification of the result decides.
    let mut z = u11
        .transpose()
        .lu()
        .solve(&u21.transpose())
        .ok_or(Failure::NoGraph)?
        .transpose();
    if !z.iter().all(|v| v.is_finite()) {
        return Err(Failure::NoGraph);
    }
    linalg::symmetrize(&mut z);
    Ok(z)
}
