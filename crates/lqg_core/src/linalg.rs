//! Kernels the Riccati solvers are built from: norms, the matrix sign function with
//! determinant scaling, Lyapunov and Stein solvers, eigenvalues and the PBH rank test.
//!
//! The kernels both the dynamic solvers and the fixed-size fast path use are generic over
//! nalgebra's dimension types (the LU behind them is `lu::Factor`'s); the iterative Lyapunov and
//! Stein solvers and the PBH test serve only the dynamic path.

use nalgebra::allocator::Allocator;
use nalgebra::{Complex, DMatrix, DefaultAllocator, Dim, DimDiff, DimSub, Matrix, OMatrix, Schur};
use nalgebra::{RawStorage, RawStorageMut, U1};

use crate::error::{Cancel, NEVER};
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

/// Skeel's componentwise condition number || |M^-1| |M| ||_inf: a solve with M loses about
/// log10 of it in digits (the Riccati residual's own relative rounding error is about eps times
/// that of the matrix it solves with). 1 for a diagonal matrix (exact row scaling), infinite
/// when singular.
pub fn skeel_condition(m: &DMatrix<f64>) -> f64 {
    let k = m.nrows();
    let diagonal = (0..k).all(|i| (0..k).all(|j| i == j || m[(i, j)] == 0.0));
    if diagonal {
        return 1.0;
    }
    let Some((inverse, _)) = inverse_and_log_det(m, false) else {
        return f64::INFINITY;
    };
    let product = inverse.abs() * m.abs();
    product.row_iter().map(|row| row.sum()).fold(0.0, f64::max)
}

/// Why an iteration stopped without a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stopped {
    /// No convergence (or a singular iterate) after this many iterations, without a structural
    /// explanation.
    NotConverged { iterations: usize },
    /// The cancellation check asked to stop.
    Interrupted,
}

/// Where a sign iteration ended: Z, the value carried along and the iteration count.
type SignIterate<D, T> = (OMatrix<f64, D, D>, T, usize);

/// Newton's sign iteration Z <- (c Z + (c Z)^-1) / 2 with determinant scaling
/// c = |det Z|^(-1/n) (Byers 1987), carrying `carried` along by `carry(carried, Z^-1, c)` each
/// step. It has converged when the relative change is below `SIGN_CONVERGED`, or below
/// `stagnation` without having halved; a non-finite iterate ends it at once when
/// `overflow_breaks` (else the next inverse fails). Returns Z, the carried value and the
/// iteration count; `cancel` is polled every iteration.
fn sign_iteration<D: Factor, T>(
    mut z: OMatrix<f64, D, D>,
    mut carried: T,
    carry: impl Fn(&T, &OMatrix<f64, D, D>, f64) -> T,
    (stagnation, overflow_breaks): (f64, bool),
    cancel: Cancel,
) -> Result<SignIterate<D, T>, Stopped>
where
    DefaultAllocator: Allocator<D, D>,
{
    let n = z.nrows() as f64;
    let mut scaling = true;
    let mut previous_change = f64::INFINITY;
    for iteration in 1..=tol::MAX_SIGN_ITERATIONS {
        if cancel() {
            return Err(Stopped::Interrupted);
        }
        let Some((inverse, log_det)) = inverse_and_log_det(&z, scaling) else {
            return Err(Stopped::NotConverged {
                iterations: iteration,
            });
        };
        let c = if scaling { (-log_det / n).exp() } else { 1.0 };
        carried = carry(&carried, &inverse, c);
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
            || (change <= stagnation * size && change >= 0.5 * previous_change)
        {
            return Ok((z, carried, iteration));
        }
        if overflow_breaks && !size.is_finite() {
            break;
        }
        previous_change = change;
    }
    Err(Stopped::NotConverged {
        iterations: tol::MAX_SIGN_ITERATIONS,
    })
}

/// sign(H) by Newton's iteration Z <- (c Z + (c Z)^-1) / 2 with determinant scaling
/// c = |det Z|^(-1/n) (Byers 1987), which takes a badly scaled Hamiltonian to convergence in
/// a dozen steps. Returns the sign and the iteration count; `cancel` is polled every iteration.
pub fn matrix_sign<D: Factor>(
    h: OMatrix<f64, D, D>,
    cancel: Cancel,
) -> Result<(OMatrix<f64, D, D>, usize), Stopped>
where
    DefaultAllocator: Allocator<D, D>,
{
    let stop = (tol::SIGN_STAGNATION, true);
    let (z, (), iterations) = sign_iteration(h, (), |_, _, _| (), stop, cancel)?;
    Ok((z, iterations))
}

/// X solving F' X + X F + C = 0 for a Hurwitz F, by the sign-function iteration of
/// Roberts (1980) with determinant scaling: F <- (c F + (c F)^-1)/2,
/// C <- (c C + F^-T C F^-1 / c)/2, and X = C_inf / 2; `cancel` is polled every iteration.
pub fn lyapunov(
    f: &DMatrix<f64>,
    c: &DMatrix<f64>,
    cancel: Cancel,
) -> Result<DMatrix<f64>, Stopped> {
    let step = |ck: &DMatrix<f64>, inverse: &DMatrix<f64>, s: f64| {
        let mut next_c = (ck * (0.5 * s)) + (inverse.transpose() * ck * inverse) * (0.5 / s);
        symmetrize(&mut next_c);
        next_c
    };
    let stop = (tol::LYAPUNOV_STAGNATION, false);
    // F has converged to -I: the fixed point of the C recursion is reached too.
    let (_, ck, _) = sign_iteration(f.clone(), c.clone(), step, stop, cancel)?;
    Ok(ck * 0.5)
}

/// X solving F' X F - X + C = 0 for a Schur-stable F, by Smith's doubling:
/// X = sum_k (F')^k C F^k, accumulated as C <- C + F'^(2^j) C F^(2^j); `cancel` is polled every
/// squaring.
pub fn stein(f: &DMatrix<f64>, c: &DMatrix<f64>, cancel: Cancel) -> Result<DMatrix<f64>, Stopped> {
    let mut power = f.clone();
    let mut x = c.clone();
    for _ in 0..tol::MAX_STEIN_DOUBLINGS {
        if cancel() {
            return Err(Stopped::Interrupted);
        }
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
    Err(Stopped::NotConverged {
        iterations: tol::MAX_STEIN_DOUBLINGS,
    })
}

/// Eigenvalues of a square matrix (empty when the Schur iteration fails to converge).
pub fn eigenvalues(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    eigenvalues_generic(m)
        .map(|values| values.iter().copied().collect())
        .unwrap_or_default()
}

/// Eigenvalues of a square matrix of any dimension type, `None` when the Schur iteration fails
/// (see `real_schur`).
pub fn eigenvalues_generic<D: DimSub<U1>>(
    m: &OMatrix<f64, D, D>,
) -> Option<OMatrix<Complex<f64>, D, U1>>
where
    DefaultAllocator:
        Allocator<D, D> + Allocator<D, DimDiff<D, U1>> + Allocator<DimDiff<D, U1>> + Allocator<D>,
{
    let mut balanced = m.clone();
    // Matrices of order 1 and 2 are left as they are: their eigenvalues depend on the diagonal
    // and the product of the off-diagonal entries, which the scaling does not change.
    if m.nrows() > 2 {
        balance(&mut balanced);
    }
    let (schur, _) = real_schur(&balanced, NEVER)?;
    Some(schur.complex_eigenvalues())
}

/// A real Schur form and the Householder reflector `H` it was computed after, if any.
pub(crate) type ReflectedSchur<D> = (Schur<f64, D>, Option<OMatrix<f64, D, D>>);

/// The real Schur form of `m` and, when it is of a reflected `H m H`, the reflector `H` (so that
/// `m = (H U) T (H U)'`); `None` when no attempt converges or `cancel` asks to stop between them.
///
/// nalgebra's Schur iteration can stall when asked to deflate at the rounding level itself, so
/// the deflation tolerance is relaxed step by step (each attempt bounded as LAPACK bounds its
/// QR sweeps: 30 per eigenvalue). It also has no exceptional shifts (LAPACK's `dlahqr` takes one
/// after 10 stalled sweeps), so an exact structure it cannot break, such as the shift register
/// of a delay line beside a fast plant, can stall it at every tolerance. Then the same ladder
/// runs on the orthogonally similar `H m H`, `H` a fixed Householder reflector (deterministic;
/// the spectrum is the same up to rounding of the order of the matrix's norm), in which that
/// structure is gone.
pub(crate) fn real_schur<D: DimSub<U1>>(
    m: &OMatrix<f64, D, D>,
    cancel: Cancel,
) -> Option<ReflectedSchur<D>>
where
    DefaultAllocator:
        Allocator<D, D> + Allocator<D, DimDiff<D, U1>> + Allocator<DimDiff<D, U1>> + Allocator<D>,
{
    let budget = 30 * m.nrows().max(10);
    // Ok(None): no tolerance converged; Err(()): `cancel` asked to stop.
    let ladder = |matrix: &OMatrix<f64, D, D>| {
        for tolerance in tol::SCHUR_DEFLATION {
            if cancel() {
                return Err(());
            }
            if let Some(schur) = Schur::try_new(matrix.clone(), tolerance, budget) {
                return Ok(Some(schur));
            }
        }
        Ok(None)
    };
    if let Some(schur) = ladder(m).ok()? {
        return Some((schur, None));
    }
    let (rows, _) = m.shape_generic();
    let v = |i: usize| (if i % 2 == 0 { 1.0 } else { -0.5 }) / (i as f64 + 1.0).sqrt();
    let scale = 2.0 / (0..m.nrows()).map(|i| v(i) * v(i)).sum::<f64>();
    let h = OMatrix::<f64, D, D>::from_fn_generic(rows, rows, |i, j| {
        f64::from(u8::from(i == j)) - scale * v(i) * v(j)
    });
    ladder(&(&h * m * &h)).ok()?.map(|schur| (schur, Some(h)))
}

/// The diagonal similarity D^-1 M D by powers of two (exact) that balances the 2-norms of each
/// row and column, as LAPACK's `dgebal` (the scaling part, which `dgeev` and so numpy's `eigvals`
/// apply). The QR algorithm's eigenvalues are accurate relative to the norm of the matrix it
/// is given; a closed loop A - B K with a huge gain on a barely reachable mode has a column of
/// size 1e9 against O(1) eigenvalues, which balancing brings down by orders of magnitude.
fn balance<D: Dim>(m: &mut OMatrix<f64, D, D>)
where
    DefaultAllocator: Allocator<D, D>,
{
    let n = m.nrows();
    if !m.iter().all(|v| v.is_finite()) {
        return;
    }
    const RADIX: f64 = 2.0;
    let small = f64::MIN_POSITIVE / f64::EPSILON * RADIX;
    let large = 1.0 / small;
    for _sweep in 0..tol::BALANCING_SWEEPS {
        let mut changed = false;
        for i in 0..n {
            let mut c = m.column(i).norm();
            let mut r = m.row(i).norm();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let total = c + r;
            let mut f: f64 = 1.0;
            while c < r / RADIX && f.max(c) < large && r.min(r / RADIX) > small {
                f *= RADIX;
                c *= RADIX;
                r /= RADIX;
            }
            while c / RADIX >= r && r < large && f.min(c / RADIX) > small {
                f /= RADIX;
                c /= RADIX;
                r *= RADIX;
            }
            if f == 1.0 || c + r >= tol::BALANCING_GAIN * total {
                continue;
            }
            // Row i by 1 / f, column i by f.
            m.row_mut(i).scale_mut(1.0 / f);
            m.column_mut(i).scale_mut(f);
            changed = true;
        }
        if !changed {
            break;
        }
    }
}

/// The Frobenius norm of the balanced matrix (see `balance`): the scale of the rounding errors
/// of its computed eigenvalues, which for a badly scaled matrix is far below its own norm.
pub fn balanced_norm(m: &DMatrix<f64>) -> f64 {
    let mut balanced = m.clone();
    balance(&mut balanced);
    balanced.norm()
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
        let x = lyapunov(&f, &c, crate::error::NEVER).unwrap();
        assert!((x[(0, 0)] - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn stein_matches_scalar_closed_form() {
        let f = DMatrix::from_element(1, 1, 0.5);
        let c = DMatrix::from_element(1, 1, 3.0);
        let x = stein(&f, &c, crate::error::NEVER).unwrap();
        assert!((x[(0, 0)] - 4.0).abs() < 1e-14);
    }

    #[test]
    fn sign_of_diagonal_matrix() {
        let h = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-1e4, 3.0, -0.5, 2e-3]));
        let (s, _) = matrix_sign(h, crate::error::NEVER).unwrap();
        let expected =
            DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-1.0, 1.0, -1.0, 1.0]));
        assert!((s - expected).norm() < 1e-13);
    }
}
