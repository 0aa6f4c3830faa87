//! Kernels the Riccati solvers are built from: norms, the matrix sign function with
//! determinant scaling, Lyapunov and Stein solvers, eigenvalues and the PBH rank test.
//!
//! The kernels both the dynamic solvers and the fixed-size fast path use are generic over
//! nalgebra's dimension types (the LU behind them is `lu::Factor`'s); the iterative Lyapunov and
//! Stein solvers and the PBH test serve only the dynamic path.

use nalgebra::allocator::Allocator;
use nalgebra::{Complex, DMatrix, DefaultAllocator, Dim, DimDiff, DimSub, Matrix, OMatrix, Schur};
use nalgebra::{RawStorage, RawStorageMut, U1};

use crate::lu::Factor;
use crate::tolerances as tol;

/// Induced 1-norm (largest absolute column sum).
pub fn norm1<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(m: &Matrix<f64, R, C, S>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

pub fn symmetrize<D: Dim, S: RawStorageMut<f64, D, D>>(m: &mut Matrix<f64, D, D, S>) {
    let n = m.nrows();
    for j in 0..n {
        for i in (j + 1)..n {
            let mean = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = mean;
            m[(j, i)] = mean;
        }
    }
}

pub fn smallest_symmetric_eigenvalue(m: &DMatrix<f64>) -> f64 {
    let mut s = m.clone();
    symmetrize(&mut s);
    s.symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

/// M^-1 C for a symmetric M: by Cholesky when M is positive definite, else by LU; `None` when M
/// is singular to working precision.
pub fn solve_symmetric<D: Factor, C: Dim>(
    m: &OMatrix<f64, D, D>,
    c: &OMatrix<f64, D, C>,
) -> Option<OMatrix<f64, D, C>>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D, C> + Allocator<D>,
{
    if let Some(chol) = m.clone().cholesky() {
        return Some(chol.solve(c));
    }
    let lu = D::lu(m.clone())?;
    pivot_log_det(m.nrows(), |i| D::pivot(&lu, i), false)?;
    let x = D::lu_solve(&lu, c)?;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Inverse and log |det| of a square matrix, or `None` when it is singular to working precision;
/// the logarithm is only computed when `with_log` (else 0 is returned in its place).
pub fn inverse_and_log_det<D: Factor>(
    m: &OMatrix<f64, D, D>,
    with_log: bool,
) -> Option<(OMatrix<f64, D, D>, f64)>
where
    DefaultAllocator: Allocator<D, D>,
{
    let (n, _) = m.shape_generic();
    let lu = D::lu(m.clone())?;
    // The pivots, read in the packed factorisation (no copy of U).
    let log_det = pivot_log_det(n.value(), |i| D::pivot(&lu, i), with_log)?;
    let inverse = D::lu_solve(&lu, &OMatrix::identity_generic(n, n))?;
    inverse
        .iter()
        .all(|v| v.is_finite())
        .then_some((inverse, log_det))
}

/// log |det| from the n pivots of an LU factorisation (0 unless `with_log`), or `None` if a
/// pivot is not finite or is below `n eps` times the largest (singular to working precision).
pub fn pivot_log_det(n: usize, pivot: impl Fn(usize) -> f64, with_log: bool) -> Option<f64> {
    let largest = (0..n).map(|i| pivot(i).abs()).fold(0.0, f64::max);
    let floor = largest * f64::EPSILON * n as f64;
    for i in 0..n {
        let d = pivot(i).abs();
        if d <= floor || !d.is_finite() {
            return None;
        }
    }
    if !with_log {
        return Some(0.0);
    }
    // The sum of the logarithms: the sign iteration's scaling is sensitive to its
    // last bits on ill-conditioned problems (CAREX 14 loses four digits with ln of the product).
    Some((0..n).map(|i| pivot(i).abs().ln()).sum())
}

/// Outcome of an iteration that can fail without a structural explanation.
#[derive(Debug)]
pub struct NotConverged {
    pub iterations: usize,
}

/// sign(H) by Newton's iteration Z <- (c Z + (c Z)^-1) / 2 with determinant scaling
/// c = |det Z|^(-1/n) (Byers 1987), which takes a badly scaled Hamiltonian to convergence in
/// a dozen steps. Returns the sign and the iteration count.
pub fn matrix_sign<D: Factor>(
    h: OMatrix<f64, D, D>,
) -> Result<(OMatrix<f64, D, D>, usize), NotConverged>
where
    DefaultAllocator: Allocator<D, D>,
{
    let n = h.nrows() as f64;
    let mut z = h;
    let mut scaling = true;
    let mut previous_change = f64::INFINITY;
    for iteration in 1..=tol::MAX_SIGN_ITERATIONS {
        let Some((inverse, log_det)) = inverse_and_log_det(&z, scaling) else {
            return Err(NotConverged {
                iterations: iteration,
            });
        };
        let c = if scaling { (-log_det / n).exp() } else { 1.0 };
        let next = (&z * (0.5 * c)) + (inverse * (0.5 / c));
        let change = norm1(&(&next - &z));
        let size = norm1(&next);
        z = next;
        if change <= tol::SIGN_STOP_SCALING * size {
            scaling = false;
        }
        // Converged, or stagnating at the level the conditioning allows (Newton's refinement
        // of the Riccati solution takes it from there).
        if change <= tol::SIGN_CONVERGED * size
            || (change <= tol::SIGN_STAGNATION * size && change >= 0.5 * previous_change)
        {
            return Ok((z, iteration));
        }
        if !size.is_finite() {
            break;
        }
        previous_change = change;
    }
    Err(NotConverged {
        iterations: tol::MAX_SIGN_ITERATIONS,
    })
}

/// X solving F' X + X F + C = 0 for a Hurwitz F, by the sign-function iteration of
/// Roberts (1980) with determinant scaling: F <- (c F + (c F)^-1)/2,
/// C <- (c C + F^-T C F^-1 / c)/2, and X = C_inf / 2.
pub fn lyapunov(f: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<DMatrix<f64>, NotConverged> {
    let n = f.nrows() as f64;
    let mut fk = f.clone();
    let mut ck = c.clone();
    let mut scaling = true;
    let mut previous_change = f64::INFINITY;
    for iteration in 1..=tol::MAX_SIGN_ITERATIONS {
        let Some((inverse, log_det)) = inverse_and_log_det(&fk, scaling) else {
            return Err(NotConverged {
                iterations: iteration,
            });
        };
        let s = if scaling { (-log_det / n).exp() } else { 1.0 };
        let next_f = (&fk * (0.5 * s)) + (&inverse * (0.5 / s));
        let mut next_c = (&ck * (0.5 * s)) + (inverse.transpose() * &ck * &inverse) * (0.5 / s);
        symmetrize(&mut next_c);
        let change = norm1(&(&next_f - &fk));
        let size = norm1(&next_f);
        fk = next_f;
        ck = next_c;
        if change <= tol::SIGN_STOP_SCALING * size {
            scaling = false;
        }
        if change <= tol::SIGN_CONVERGED * size
            || (change <= tol::LYAPUNOV_STAGNATION * size && change >= 0.5 * previous_change)
        {
            // F has converged to -I: the fixed point of the C recursion is reached too.
            return Ok(ck * 0.5);
        }
        previous_change = change;
    }
    Err(NotConverged {
        iterations: tol::MAX_SIGN_ITERATIONS,
    })
}

/// X solving F' X F - X + C = 0 for a Schur-stable F, by Smith's doubling:
/// X = sum_k (F')^k C F^k, accumulated as C <- C + F'^(2^j) C F^(2^j).
pub fn stein(f: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<DMatrix<f64>, NotConverged> {
    let mut power = f.clone();
    let mut x = c.clone();
    for _ in 0..tol::MAX_STEIN_DOUBLINGS {
        let increment = power.transpose() * &x * &power;
        let size = norm1(&x);
        x += &increment;
        let change = norm1(&increment);
        if !change.is_finite() {
            break;
        }
        if change <= tol::STEIN_CONVERGED * size {
            symmetrize(&mut x);
            return Ok(x);
        }
        power = &power * &power;
    }
    Err(NotConverged {
        iterations: tol::MAX_STEIN_DOUBLINGS,
    })
}

/// Eigenvalues of a square matrix (empty when the Schur iteration fails to converge).
pub fn eigenvalues(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    eigenvalues_generic(m)
        .map(|values| values.iter().copied().collect())
        .unwrap_or_default()
}

/// Eigenvalues of a square matrix of any dimension type, `None` when the Schur iteration fails.
///
/// nalgebra's Schur iteration can stall when asked to deflate at the rounding level itself, so
/// the deflation tolerance is relaxed step by step (each attempt bounded as LAPACK bounds its
/// QR sweeps: 30 per eigenvalue).
pub fn eigenvalues_generic<D: DimSub<U1>>(
    m: &OMatrix<f64, D, D>,
) -> Option<OMatrix<Complex<f64>, D, U1>>
where
    DefaultAllocator:
        Allocator<D, D> + Allocator<D, DimDiff<D, U1>> + Allocator<DimDiff<D, U1>> + Allocator<D>,
{
    let budget = 30 * m.nrows().max(10);
    for tolerance in tol::SCHUR_DEFLATION {
        if let Some(schur) = Schur::try_new(m.clone(), tolerance, budget) {
            return Some(schur.complex_eigenvalues());
        }
    }
    None
}

/// Smallest singular value of [A - lambda I, B] relative to its largest (by_columns = true),
/// or of [A - lambda I; B] (by_columns = false): the PBH test of reachability / observability.
pub fn pbh_ratio(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    lambda: Complex<f64>,
    by_columns: bool,
) -> f64 {
    let n = a.nrows();
    let shifted = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
        let v = Complex::new(a[(i, j)], 0.0);
        if i == j {
            v - lambda
        } else {
            v
        }
    });
    let other = b.map(|v| Complex::new(v, 0.0));
    let stacked = if by_columns {
        let mut s = DMatrix::<Complex<f64>>::zeros(n, n + b.ncols());
        s.view_mut((0, 0), (n, n)).copy_from(&shifted);
        s.view_mut((0, n), (n, b.ncols())).copy_from(&other);
        s
    } else {
        let mut s = DMatrix::<Complex<f64>>::zeros(n + b.nrows(), n);
        s.view_mut((0, 0), (n, n)).copy_from(&shifted);
        s.view_mut((n, 0), (b.nrows(), n)).copy_from(&other);
        s
    };
    match stacked.try_svd(false, false, f64::EPSILON, 100_000) {
        Some(svd) => {
            let values = svd.singular_values;
            let largest = values.iter().copied().fold(0.0, f64::max);
            // min(rows, cols) = n singular values; the rank is full when the n-th is nonzero.
            let smallest = values.iter().copied().fold(f64::INFINITY, f64::min);
            if largest > 0.0 {
                smallest / largest
            } else {
                0.0
            }
        }
        None => f64::NAN,
    }
}

/// A reproducible uniform sample in [-0.5, 0.5) (a 64-bit LCG) for the tests' random problems.
#[cfg(test)]
pub fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lyapunov_matches_scalar_closed_form() {
        let f = DMatrix::from_element(1, 1, -3.0);
        let c = DMatrix::from_element(1, 1, 2.0);
        let x = lyapunov(&f, &c).unwrap();
        assert!((x[(0, 0)] - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn stein_matches_scalar_closed_form() {
        let f = DMatrix::from_element(1, 1, 0.5);
        let c = DMatrix::from_element(1, 1, 3.0);
        let x = stein(&f, &c).unwrap();
        assert!((x[(0, 0)] - 4.0).abs() < 1e-14);
    }

    #[test]
    fn sign_of_diagonal_matrix() {
        let h = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-1e4, 3.0, -0.5, 2e-3]));
        let (s, _) = matrix_sign(h).unwrap();
        let expected =
            DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-1.0, 1.0, -1.0, 1.0]));
        assert!((s - expected).norm() < 1e-13);
    }
}
