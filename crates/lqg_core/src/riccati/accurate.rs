//! The residual of the original equation in double-double arithmetic (about 32 significant
//! digits), for the verification and the Newton refinement on the original equation.
//!
//! Why: the float64 residual at a solution X carries rounding errors of about eps times the
//! componentwise condition number of the matrix it solves with (R for the CARE, R + B'XB for the
//! DARE) times the size of the equation's terms. With an ill-conditioned (indefinite, for
//! instance) R that noise exceeds the residual of the correctly rounded solution, so a Newton
//! iteration driven by it stops short of that solution, and a comparison of two candidates by
//! their float64 residuals compares the noise. Evaluated in double-double, with the gain solved
//! by iterative refinement, the residual is accurate to well below the rounding of X itself,
//! and Newton's method converges to the solution rounded to double precision.
//!
//! The data (A, B, Q, R, S, E and X) are float64 numbers taken as exact. A double-double matrix
//! is the unevaluated sum hi + lo of two float64 matrices; a product accumulates hi * hi with
//! error-free transformations (Dekker's product by Veltkamp's splitting, which needs no fused
//! multiply-add and vectorises, and Knuth's sum, as Ogita, Rump and Oishi's `Dot2`) and adds the
//! hi * lo and lo * hi terms in float64 (they are eps-small). About 15 float64 operations per
//! multiply-add: the residual costs some ten float64 residuals, and is only evaluated where the
//! float64 one cannot be trusted.

use nalgebra::DMatrix;

use super::{Problem, Time};
use crate::error::{Cancel, NEVER};
use crate::linalg;
use crate::tolerances as tol;

/// Why no accurate residual came out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Unavailable {
    /// The matrix the gain solves with is singular, an entry is too large for the splitting
    /// (above 2^995) or the residual overflows.
    NotComputable,
    /// The cancellation check asked to stop.
    Interrupted,
}

type Outcome<T> = Result<T, Unavailable>;

/// A residual, its relative size and the gain, as `residual` returns them.
pub(super) type Evaluation = (DMatrix<f64>, f64, DMatrix<f64>);

/// hi + lo, elementwise.
#[derive(Clone)]
struct Dd {
    hi: DMatrix<f64>,
    lo: DMatrix<f64>,
}

/// Veltkamp's constant 2^27 + 1: a * SPLIT - (a * SPLIT - a) keeps a's upper 26 bits.
const SPLIT: f64 = 134_217_729.0;
/// Entries above this overflow in the splitting.
const SPLIT_LIMIT: f64 = 1.0e298;

#[inline]
fn split(a: f64) -> (f64, f64) {
    let c = SPLIT * a;
    let hi = c - (c - a);
    (hi, a - hi)
}

/// s + e = a + b exactly, s = fl(a + b) (Knuth).
#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let v = s - a;
    (s, (a - (s - v)) + (b - v))
}

/// s + e = a + b exactly for |a| >= |b| or a = 0 (Dekker).
#[inline]
fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

/// (a_hi + a_lo) + (b_hi + b_lo) as a normalised pair.
#[inline]
fn add(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let (s, e) = two_sum(a.0, b.0);
    let (t, f) = two_sum(a.1, b.1);
    let (s, e) = quick_two_sum(s, e + t);
    quick_two_sum(s, e + f)
}

impl Dd {
    fn exact(m: &DMatrix<f64>) -> Dd {
        Dd {
            hi: m.clone(),
            lo: DMatrix::zeros(m.nrows(), m.ncols()),
        }
    }

    fn rounded(&self) -> DMatrix<f64> {
        &self.hi + &self.lo
    }

    fn has_lo(&self) -> bool {
        self.lo.iter().any(|v| *v != 0.0)
    }

    fn transpose(&self) -> Dd {
        Dd {
            hi: self.hi.transpose(),
            lo: self.lo.transpose(),
        }
    }

    fn zip(&self, other: &Dd, negate: bool) -> Dd {
        let sign = if negate { -1.0 } else { 1.0 };
        let (rows, cols) = self.hi.shape();
        let mut out = Dd::exact(&DMatrix::zeros(rows, cols));
        for index in 0..rows * cols {
            let b = (sign * other.hi[index], sign * other.lo[index]);
            (out.hi[index], out.lo[index]) = add((self.hi[index], self.lo[index]), b);
        }
        out
    }

    fn plus(&self, other: &Dd) -> Dd {
        self.zip(other, false)
    }

    fn minus(&self, other: &Dd) -> Dd {
        self.zip(other, true)
    }

    /// self * other, polling `cancel` once per column of the result.
    fn times(&self, other: &Dd, cancel: Cancel) -> Outcome<Dd> {
        let (rows, inner) = self.hi.shape();
        let cols = other.hi.ncols();
        let (a_hi, a_lo) = split_matrix(&self.hi)?;
        let mut hi = DMatrix::zeros(rows, cols);
        let mut lo = DMatrix::zeros(rows, cols);
        let (mut sum, mut error) = (vec![0.0; rows], vec![0.0; rows]);
        for j in 0..cols {
            if cancel() {
                return Err(Unavailable::Interrupted);
            }
            sum.fill(0.0);
            error.fill(0.0);
            for k in 0..inner {
                let b = other.hi[(k, j)];
                if b == 0.0 {
                    continue;
                }
                if b.abs() > SPLIT_LIMIT {
                    return Err(Unavailable::NotComputable);
                }
                let (b_hi, b_lo) = split(b);
                let column = k * rows..(k + 1) * rows;
                let a = &self.hi.as_slice()[column.clone()];
                let ah = &a_hi.as_slice()[column.clone()];
                let al = &a_lo.as_slice()[column];
                let accumulators = sum.iter_mut().zip(error.iter_mut());
                for ((s, err), ((&a, &ah), &al)) in accumulators.zip(a.iter().zip(ah).zip(al)) {
                    let p = a * b;
                    let e = ((ah * b_hi - p) + ah * b_lo + al * b_hi) + al * b_lo;
                    let (total, q) = two_sum(*s, p);
                    *s = total;
                    *err += q + e;
                }
            }
            for i in 0..rows {
                (hi[(i, j)], lo[(i, j)]) = quick_two_sum(sum[i], error[i]);
            }
        }
        // The hi * lo and lo * hi terms, in float64.
        if self.has_lo() || other.has_lo() {
            let cross = &self.hi * &other.lo + &self.lo * &other.hi;
            for index in 0..rows * cols {
                (hi[index], lo[index]) = add((hi[index], lo[index]), (cross[index], 0.0));
            }
        }
        Ok(Dd { hi, lo })
    }
}

/// Veltkamp's splitting of every entry.
fn split_matrix(m: &DMatrix<f64>) -> Outcome<(DMatrix<f64>, DMatrix<f64>)> {
    if m.iter().any(|v| v.is_nan() || v.abs() > SPLIT_LIMIT) {
        return Err(Unavailable::NotComputable);
    }
    Ok((m.map(|v| split(v).0), m.map(|v| split(v).1)))
}

/// Refinement steps of the gain's solve (each gains about -log10(eps * cond) digits; the
/// verification refuses matrices with eps * cond above sqrt(eps), so three reach double-double).
const REFINEMENT_STEPS: usize = 3;

/// M^-1 C by Cholesky (or LU) on the rounded M and iterative refinement with double-double
/// residuals.
fn refined_solve(m: &Dd, c: &Dd, cancel: Cancel) -> Outcome<Dd> {
    let m_rounded = m.rounded();
    let solve = |rhs: &DMatrix<f64>| {
        linalg::solve_symmetric(&m_rounded, rhs).ok_or(Unavailable::NotComputable)
    };
    let mut x = Dd::exact(&solve(&c.rounded())?);
    for _ in 0..REFINEMENT_STEPS {
        let r = c.minus(&m.times(&x, cancel)?);
        x = x.plus(&Dd::exact(&solve(&r.rounded())?));
    }
    Ok(x)
}

/// The residual of the original equation at X, its relative size (||res||_F over the sum of
/// the Frobenius norms of the four terms, as `relative_residual`) and the gain K, all rounded
/// from double-double; `cancel` is polled once per column of every product.
pub(super) fn residual(
    time: Time,
    p: &Problem,
    x: &DMatrix<f64>,
    cancel: Cancel,
) -> Outcome<Evaluation> {
    let (a, b, q, xm) = (Dd::exact(p.a), Dd::exact(p.b), Dd::exact(p.q), Dd::exact(x));
    let at = a.transpose();
    let e = p.e.map(Dd::exact);
    // X E (X without a descriptor).
    let xe = match &e {
        Some(e) => xm.times(e, cancel)?,
        None => xm.clone(),
    };
    let (t1, t2, coupling, middle) = match time {
        Time::Continuous => {
            let t1 = at.times(&xe, cancel)?;
            let t2 = t1.transpose();
            // E'XB = (XE)'B (X symmetric).
            let coupling = xe.transpose().times(&b, cancel)?;
            (t1, t2, coupling, Dd::exact(p.r))
        }
        Time::Discrete => {
            let t1 = at.times(&xm.times(&a, cancel)?, cancel)?;
            let t2 = match &e {
                Some(e) => e.transpose().times(&xe, cancel)?,
                None => xm.clone(),
            };
            let xb = xm.times(&b, cancel)?;
            let coupling = at.times(&xb, cancel)?;
            let middle = Dd::exact(p.r).plus(&b.transpose().times(&xb, cancel)?);
            (t1, t2, coupling, middle)
        }
    };
    let coupling = match p.s {
        Some(s) => coupling.plus(&Dd::exact(s)),
        None => coupling,
    };
    let k = refined_solve(&middle, &coupling.transpose(), cancel)?;
    let t3 = coupling.times(&k, cancel)?;
    let sum = match time {
        Time::Continuous => t1.plus(&t2),
        Time::Discrete => t1.minus(&t2),
    };
    let mut res = sum.minus(&t3).plus(&q).rounded();
    linalg::symmetrize(&mut res);
    let scale: f64 = [&t1, &t2, &t3, &q].iter().map(|t| t.rounded().norm()).sum();
    let norm = res.norm();
    let relative = if scale == 0.0 { norm } else { norm / scale };
    if !relative.is_finite() {
        return Err(Unavailable::NotComputable);
    }
    Ok((res, relative, k.rounded()))
}

/// G W G' and G N (`None` for N = None), the weight and cross term of the dual (filter)
/// problem: from double-double products, rounded, where the float64 products lose digits to
/// cancellation (`cancels`: a weight W of 1e11 that G maps to something small); else, and for
/// data beyond the splitting's range, the float64 products.
pub(crate) fn dual_weights(
    g: &DMatrix<f64>,
    w: &DMatrix<f64>,
    n: Option<&DMatrix<f64>>,
) -> (DMatrix<f64>, Option<DMatrix<f64>>) {
    // G = I (the common case) needs no test: the products are exact.
    let identity = g.is_identity(0.0);
    let mut weight = g * w * g.transpose();
    let g_norm = g.norm();
    if !identity
        && cancels(&weight, g_norm * g_norm * w.norm(), || {
            g.abs() * w.abs() * g.abs().transpose()
        })
    {
        let gd = Dd::exact(g);
        if let Ok(gwg) = gd
            .times(&Dd::exact(w), NEVER)
            .and_then(|gw| gw.times(&gd.transpose(), NEVER))
        {
            weight = gwg.rounded();
        }
    }
    linalg::symmetrize(&mut weight);
    let cross = n.map(|n| {
        let float = g * n;
        if identity || !cancels(&float, g_norm * n.norm(), || g.abs() * n.abs()) {
            return float;
        }
        let accurate = Dd::exact(g).times(&Dd::exact(n), NEVER);
        accurate.map(|gn| gn.rounded()).unwrap_or(float)
    });
    (weight, cross)
}

/// Whether a float64 product cancels: the norm of the product of the factors' magnitudes
/// (`magnitude`, computed only where `bound`, a bound of its norm, does not settle it) more than
/// `tol::CANCELLATION` times the product's.
fn cancels(product: &DMatrix<f64>, bound: f64, magnitude: impl FnOnce() -> DMatrix<f64>) -> bool {
    let limit = tol::CANCELLATION * product.norm();
    bound > limit && magnitude().norm() > limit
}

/// The filter gain M = P C' (C P C' + V)^-1 from double-double products and a refined solve,
/// rounded; `None` when C P C' + V is singular or the data are beyond the splitting's range.
pub(crate) fn filter_gain(
    p: &DMatrix<f64>,
    c: &DMatrix<f64>,
    v: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let (pd, cd) = (Dd::exact(p), Dd::exact(c));
    let cp = cd.times(&pd, NEVER).ok()?;
    let innovation = cp.times(&cd.transpose(), NEVER).ok()?.plus(&Dd::exact(v));
    let gain_transposed = refined_solve(&innovation, &cp, NEVER).ok()?;
    Some(gain_transposed.rounded().transpose())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_keep_what_float64_loses() {
        // (1 + 2^-40)^2 = 1 + 2^-39 + 2^-80: the last term is below float64's resolution.
        let a = Dd::exact(&DMatrix::from_element(1, 1, 1.0 + 2f64.powi(-40)));
        let p = a.times(&a, NEVER).unwrap();
        assert_eq!(p.hi[0], 1.0 + 2f64.powi(-39));
        assert_eq!(p.lo[0], 2f64.powi(-80));
        // A dot product whose float64 value is all rounding: [1, 1e-20, -1] . [1, 1, 1].
        let row = Dd::exact(&DMatrix::from_row_slice(1, 3, &[1.0, 1e-20, -1.0]));
        let ones = Dd::exact(&DMatrix::from_element(3, 1, 1.0));
        assert_eq!(row.times(&ones, NEVER).unwrap().rounded()[0], 1e-20);
    }

    #[test]
    fn refined_solve_is_accurate_for_an_ill_conditioned_matrix() {
        // [[1, 1], [1, 1 + d]] x = [2, 2 + d] has x = [1, 1]; in float64 the solve loses
        // log10(4 / d) digits, refined it keeps them.
        let d = 2f64.powi(-30);
        let m = Dd::exact(&DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0 + d]));
        let c = Dd::exact(&DMatrix::from_row_slice(2, 1, &[2.0, 2.0 + d]));
        let x = refined_solve(&m, &c, NEVER).unwrap().rounded();
        for v in x.iter() {
            assert!((v - 1.0).abs() <= 2.0 * f64::EPSILON, "{v}");
        }
    }
}
