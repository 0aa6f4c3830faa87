//! The time-varying Kalman filter on fixed-size matrices (for the paper's 6 states, 3 inputs,
//! 3 outputs): no heap allocation per step, the model checked once as the dynamic filter checks
//! it.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use super::{validate_model, vector};
use crate::error::Result;
use crate::validate;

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
