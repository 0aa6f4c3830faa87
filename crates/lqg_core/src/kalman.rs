//! Discrete Kalman filters for x+ = A x + B u + w, y = C x + v, E[ww'] = W, E[vv'] = V:
//! a time-varying filter on dynamic matrices, the same filter on fixed-size matrices with no heap
//! allocation per step (for the paper's 6 states, 3 inputs, 3 outputs), and a steady-state filter.
//! Covariance updates use Joseph's form, which keeps P symmetric positive semidefinite.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use crate::error::{LqgError, Result};
use crate::linalg::symmetrize;
use crate::validate;

/// The checked model shared by the filters: returns the state order n.
fn validate_model(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    w: &DMatrix<f64>,
    v: &DMatrix<f64>,
) -> Result<usize> {
    let (n, _, p) = validate::model(["A", "B", "C"], a, b, c)?;
    validate::positive_semidefinite("W", w, n)?;
    validate::positive_definite("V", v, p)?;
    Ok(n)
}

pub(crate) fn vector(name: &'static str, x: &DVector<f64>, len: usize) -> Result<()> {
    if x.len() != len {
        return Err(LqgError::Shape {
            name,
            expected: format!("({len},)"),
            rows: x.len(),
            cols: 1,
        });
    }
    if let Some((row, value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(LqgError::NonFinite {
            name,
            row,
            col: 0,
            value: *value,
        });
    }
    Ok(())
}

/// An error unless the state (and covariance) a step computed are finite.
fn finite_step(step: &'static str, x: &DVector<f64>, p: Option<&DMatrix<f64>>) -> Result<()> {
    let what = |name: &str| format!("{name} is not finite after the step; the filter is unchanged");
    if !x.iter().all(|v| v.is_finite()) {
        return Err(LqgError::Overflow {
            what: step,
            detail: what("the state"),
        });
    }
    if p.is_some_and(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(LqgError::Overflow {
            what: step,
            detail: what("the covariance"),
        });
    }
    Ok(())
}

/// What both dynamic filters hold: the model's A, B, C and the estimate x.
#[derive(Debug, Clone)]
struct Estimate {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    x: DVector<f64>,
}

impl Estimate {
    /// The model with the estimate `x0` (zero by default) of its `n` states.
    fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        n: usize,
        x0: Option<DVector<f64>>,
    ) -> Result<Self> {
        let x = match x0 {
            Some(x0) => {
                vector("x0", &x0, n)?;
                x0
            }
            None => DVector::zeros(n),
        };
        Ok(Estimate { a, b, c, x })
    }

    /// A x + B u, for an input `u` of the model's width.
    fn predicted(&self, u: &DVector<f64>) -> Result<DVector<f64>> {
        vector("u", u, self.b.ncols())?;
        Ok(&self.a * &self.x + &self.b * u)
    }

    /// The innovation y - C x, for a measurement `y` of the model's height.
    fn innovation(&self, y: &DVector<f64>) -> Result<DVector<f64>> {
        vector("y", y, self.c.nrows())?;
        Ok(y - &self.c * &self.x)
    }
}

/// The constructor both dynamic filters have, its signature written once: the model (A, B, C),
/// the noise covariances W and V, the initial estimate `x0` (zero when `None`) and `$extra`.
macro_rules! filter_constructor {
    (
        $(#[$doc:meta])*
        new($a:ident, $b:ident, $c:ident, $w:ident, $v:ident, $x0:ident $(, $extra:ident: $ty:ty)*)
        $body:block
    ) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        pub fn new(
            $a: DMatrix<f64>,
            $b: DMatrix<f64>,
            $c: DMatrix<f64>,
            $w: DMatrix<f64>,
            $v: DMatrix<f64>,
            $x0: Option<DVector<f64>>,
            $($extra: $ty,)*
        ) -> Result<Self> $body
    };
}

/// Time-varying discrete Kalman filter.
#[derive(Debug, Clone)]
pub struct KalmanFilter {
    estimate: Estimate,
    w: DMatrix<f64>,
    v: DMatrix<f64>,
    p: DMatrix<f64>,
}

impl KalmanFilter {
    filter_constructor! {
        /// `x0` defaults to zero; `p0` defaults to the steady-state prior covariance (the filter
        /// starts converged), which requires (C, A) detectable — pass `p0` otherwise.
        new(a, b, c, w, v, x0, p0: Option<DMatrix<f64>>) {
            let n = validate_model(&a, &b, &c, &w, &v)?;
            let estimate = Estimate::new(a, b, c, n, x0)?;
            let p = match p0 {
                Some(p0) => {
                    validate::positive_semidefinite("P0", &p0, n)?;
                    p0
                }
                None => {
                    let identity = DMatrix::identity(n, n);
                    let e = &estimate;
                    crate::gains::dlqe(&e.a, &identity, &e.c, &w, &v, None)?.prior_covariance
                }
            };
            Ok(KalmanFilter { estimate, w, v, p })
        }
    }

    pub fn x(&self) -> &DVector<f64> {
        &self.estimate.x
    }

    pub fn p(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Time update: x <- A x + B u, P <- A P A' + W. A step whose state or covariance would not
    /// be finite is an error and leaves the filter as it was.
    pub fn predict(&mut self, u: &DVector<f64>) -> Result<()> {
        let x = self.estimate.predicted(u)?;
        let a = &self.estimate.a;
        let mut p = a * &self.p * a.transpose() + &self.w;
        symmetrize(&mut p);
        self.commit("predict", x, p)
    }

    /// Take the step's state and covariance if both are finite.
    fn commit(&mut self, step: &'static str, x: DVector<f64>, p: DMatrix<f64>) -> Result<()> {
        finite_step(step, &x, Some(&p))?;
        self.estimate.x = x;
        self.p = p;
        Ok(())
    }

    /// Measurement update with Joseph's form; returns the innovation y - C x (before the update).
    pub fn update(&mut self, y: &DVector<f64>) -> Result<DVector<f64>> {
        let innovation = self.estimate.innovation(y)?;
        let c = &self.estimate.c;
        let mut s = c * &self.p * c.transpose() + &self.v;
        symmetrize(&mut s);
        let chol = s
            .cholesky()
            .ok_or(LqgError::NotPositiveDefinite { name: "C P C' + V" })?;
        let k = chol.solve(&(c * &self.p)).transpose();
        let x = &self.estimate.x + &k * &innovation;
        let n = x.len();
        let i_kc = DMatrix::identity(n, n) - &k * c;
        let mut p = &i_kc * &self.p * i_kc.transpose() + &k * &self.v * k.transpose();
        symmetrize(&mut p);
        finite_step("update", &innovation, None)?;
        self.commit("update", x, p)?;
        Ok(innovation)
    }
}

/// The time-varying filter on fixed-size matrices: no heap allocation per step.
#[derive(Debug, Clone)]
pub struct FixedKalmanFilter<const N: usize, const M: usize, const P: usize> {
    pub a: SMatrix<f64, N, N>,
    pub b: SMatrix<f64, N, M>,
    pub c: SMatrix<f64, P, N>,
    pub w: SMatrix<f64, N, N>,
    pub v: SMatrix<f64, P, P>,
    pub x: SVector<f64, N>,
    pub p: SMatrix<f64, N, N>,
}

impl<const N: usize, const M: usize, const P: usize> FixedKalmanFilter<N, M, P> {
    /// Checks the model as the dynamic filter does (once, at construction).
    pub fn new(
        a: SMatrix<f64, N, N>,
        b: SMatrix<f64, N, M>,
        c: SMatrix<f64, P, N>,
        w: SMatrix<f64, N, N>,
        v: SMatrix<f64, P, P>,
        x0: SVector<f64, N>,
        p0: SMatrix<f64, N, N>,
    ) -> Result<Self> {
        validate_model(
            &DMatrix::from_column_slice(N, N, a.as_slice()),
            &DMatrix::from_column_slice(N, M, b.as_slice()),
            &DMatrix::from_column_slice(P, N, c.as_slice()),
            &DMatrix::from_column_slice(N, N, w.as_slice()),
            &DMatrix::from_column_slice(P, P, v.as_slice()),
        )?;
        validate::positive_semidefinite("P0", &DMatrix::from_column_slice(N, N, p0.as_slice()), N)?;
        vector("x0", &DVector::from_column_slice(x0.as_slice()), N)?;
        Ok(FixedKalmanFilter {
            a,
            b,
            c,
            w,
            v,
            x: x0,
            p: p0,
        })
    }

    /// Time update: x <- A x + B u, P <- A P A' + W (one triangle computed, the other mirrored).
    #[inline]
    pub fn predict(&mut self, u: &SVector<f64, M>) {
        self.x = self.a * self.x + self.b * u;
        let ap = self.a * self.p;
        for j in 0..N {
            for i in j..N {
                let mut value = self.w[(i, j)];
                for l in 0..N {
                    value += ap[(i, l)] * self.a[(j, l)];
                }
                self.p[(i, j)] = value;
                self.p[(j, i)] = value;
            }
        }
    }

    /// Measurement update; returns false (and leaves the state alone) if C P C' + V has lost
    /// definiteness, which only non-finite data can cause.
    ///
    /// Joseph's form `P <- (I - K C) P (I - K C)' + K V K'`, evaluated without forming `I - K C`:
    /// `M = (I - K C) P = P - K (P C')'` and `M (I - K C)' = M - (M C') K'` with
    /// `M C' = P C' - K (C P C')'` (products with a 3-wide inner or outer dimension only); one
    /// triangle of the result is computed and mirrored, so P stays exactly symmetric. The gain
    /// `K = P C' S^-1` uses the inverse of the small innovation covariance `S = C P C' + V`
    /// (closed form for up to three outputs, a Cholesky factorisation beyond); an error in K
    /// only enters Joseph's form to second order.
    #[inline]
    pub fn update(&mut self, y: &SVector<f64, P>) -> bool {
        let pct = self.p * self.c.transpose();
        let cpct = self.c * pct;
        let Some(s_inverse) = spd_inverse(&(cpct + self.v)) else {
            return false;
        };
        let k = pct * s_inverse;
        self.x += k * (y - self.c * self.x);
        // M C' = P C' - K (C P C')', without the product of M and C'.
        let mct = pct - k * cpct.transpose();
        let vkt = self.v * k.transpose();
        // The lower triangle of M - (M C') K' + K (V K') with M = P - K (P C')', entry by entry
        // (the result is symmetric: the upper triangle is mirrored).
        for j in 0..N {
            for i in j..N {
                let mut m_ij = self.p[(i, j)];
                let mut correction = 0.0;
                for l in 0..P {
                    m_ij -= k[(i, l)] * pct[(j, l)];
                    correction += k[(i, l)] * vkt[(l, j)] - mct[(i, l)] * k[(j, l)];
                }
                let value = m_ij + correction;
                self.p[(i, j)] = value;
                self.p[(j, i)] = value;
            }
        }
        true
    }
}

/// The inverse of a symmetric positive definite matrix from its lower triangle, or `None` if it
/// is not positive definite (or not finite). Up to 3 x 3 in closed form: the test is Sylvester's
/// criterion (the leading minors are the products of the Cholesky pivots, so it accepts exactly
/// what a Cholesky factorisation accepts, up to rounding), the inverse the adjugate over the
/// determinant (one division). Larger sizes go through nalgebra's Cholesky factorisation.
#[inline]
fn spd_inverse<const P: usize>(s: &SMatrix<f64, P, P>) -> Option<SMatrix<f64, P, P>> {
    let mut inverse = SMatrix::<f64, P, P>::zeros();
    match P {
        1 => {
            let s00 = s[(0, 0)];
            if !(s00 > 0.0 && s00.is_finite()) {
                return None;
            }
            inverse[(0, 0)] = 1.0 / s00;
        }
        2 => {
            let (s00, s10, s11) = (s[(0, 0)], s[(1, 0)], s[(1, 1)]);
            let det = s00 * s11 - s10 * s10;
            if !(s00 > 0.0 && det > 0.0 && det.is_finite()) {
                return None;
            }
            let f = 1.0 / det;
            inverse[(0, 0)] = s11 * f;
            inverse[(1, 1)] = s00 * f;
            inverse[(1, 0)] = -s10 * f;
            inverse[(0, 1)] = -s10 * f;
        }
        3 => {
            let (s00, s10, s20) = (s[(0, 0)], s[(1, 0)], s[(2, 0)]);
            let (s11, s21, s22) = (s[(1, 1)], s[(2, 1)], s[(2, 2)]);
            let c00 = s11 * s22 - s21 * s21;
            let c10 = s20 * s21 - s10 * s22;
            let c20 = s10 * s21 - s11 * s20;
            let c11 = s00 * s22 - s20 * s20;
            let c21 = s10 * s20 - s00 * s21;
            let c22 = s00 * s11 - s10 * s10;
            let det = s00 * c00 + s10 * c10 + s20 * c20;
            if !(s00 > 0.0 && c22 > 0.0 && det > 0.0 && det.is_finite()) {
                return None;
            }
            let f = 1.0 / det;
            let entries = [
                (0, 0, c00),
                (1, 0, c10),
                (2, 0, c20),
                (1, 1, c11),
                (2, 1, c21),
                (2, 2, c22),
            ];
            for (i, j, c) in entries {
                inverse[(i, j)] = c * f;
                inverse[(j, i)] = c * f;
            }
        }
        _ => inverse = s.cholesky()?.inverse(),
    }
    inverse.iter().all(|v| v.is_finite()).then_some(inverse)
}

/// The steady-state filter: fixed gain M from `dlqe`, x[k|k] = x[k|k-1] + M (y - C x[k|k-1]).
#[derive(Debug, Clone)]
pub struct SteadyStateKalmanFilter {
    estimate: Estimate,
    filter_gain: DMatrix<f64>,
}

impl SteadyStateKalmanFilter {
    filter_constructor! {
        new(a, b, c, w, v, x0) {
            let n = validate_model(&a, &b, &c, &w, &v)?;
            let identity = DMatrix::identity(n, n);
            let filter_gain = crate::gains::dlqe(&a, &identity, &c, &w, &v, None)?.filter_gain;
            let estimate = Estimate::new(a, b, c, n, x0)?;
            Ok(SteadyStateKalmanFilter {
                estimate,
                filter_gain,
            })
        }
    }

    pub fn x(&self) -> &DVector<f64> {
        &self.estimate.x
    }

    pub fn filter_gain(&self) -> &DMatrix<f64> {
        &self.filter_gain
    }

    pub fn predict(&mut self, u: &DVector<f64>) -> Result<()> {
        let x = self.estimate.predicted(u)?;
        finite_step("predict", &x, None)?;
        self.estimate.x = x;
        Ok(())
    }

    pub fn update(&mut self, y: &DVector<f64>) -> Result<DVector<f64>> {
        let innovation = self.estimate.innovation(y)?;
        let x = &self.estimate.x + &self.filter_gain * &innovation;
        finite_step("update", &innovation, None)?;
        finite_step("update", &x, None)?;
        self.estimate.x = x;
        Ok(innovation)
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::SMatrix;

    use super::{spd_inverse, FixedKalmanFilter};

    fn check<const P: usize>(state: &mut u64) {
        let mut random = || {
            *state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (*state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for case in 0..200 {
            let g = SMatrix::<f64, P, P>::from_fn(|_, _| random());
            let shift = if case % 2 == 0 { 1e-3 } else { -0.3 };
            let s = g * g.transpose() + SMatrix::<f64, P, P>::identity() * shift;
            let by_cholesky = s.cholesky().map(|c| c.inverse());
            match (spd_inverse(&s), by_cholesky) {
                (Some(inverse), Some(reference)) => {
                    let error = (inverse - reference).norm() / reference.norm();
                    assert!(error < 1e-9, "P = {P}, case {case}: {error:e}");
                    if P <= 3 {
                        assert_eq!(inverse, inverse.transpose());
                    }
                }
                (None, None) => {}
                (ours, theirs) => {
                    // Only a matrix singular to rounding may be judged differently.
                    let smallest = nalgebra::DMatrix::from_column_slice(P, P, s.as_slice())
                        .symmetric_eigenvalues()
                        .min();
                    assert!(
                        smallest.abs() < 1e-12 * s.norm(),
                        "P = {P}, case {case}: {} vs {}, smallest eigenvalue {smallest:e}",
                        ours.is_some(),
                        theirs.is_some()
                    );
                }
            }
        }
        let mut nan = SMatrix::<f64, P, P>::identity();
        nan[(0, 0)] = f64::NAN;
        assert!(spd_inverse(&nan).is_none());
        let mut infinite = SMatrix::<f64, P, P>::identity();
        infinite[(P - 1, P - 1)] = f64::INFINITY;
        // (Cholesky, used beyond 3 x 3, takes an infinite last pivot as the limit.)
        assert!(P > 3 || spd_inverse(&infinite).is_none());
    }

    #[test]
    fn closed_form_inverse_matches_cholesky() {
        let mut state = 5u64;
        check::<1>(&mut state);
        check::<2>(&mut state);
        check::<3>(&mut state);
        check::<4>(&mut state);
    }

    #[test]
    fn update_rejects_an_indefinite_innovation_covariance() {
        let mut f = FixedKalmanFilter::<2, 1, 2>::new(
            SMatrix::identity(),
            SMatrix::from_element(1.0),
            SMatrix::identity(),
            SMatrix::identity(),
            SMatrix::identity(),
            SMatrix::zeros(),
            SMatrix::identity(),
        )
        .unwrap();
        f.v = -SMatrix::<f64, 2, 2>::identity() * 3.0;
        let (x, p) = (f.x, f.p);
        assert!(!f.update(&SMatrix::from_element(1.0)));
        assert_eq!((f.x, f.p), (x, p));
        f.v = SMatrix::identity();
        assert!(f.update(&SMatrix::from_element(1.0)));
        assert!((f.p - SMatrix::<f64, 2, 2>::identity() * 0.5).norm() < 1e-15);
    }
}
