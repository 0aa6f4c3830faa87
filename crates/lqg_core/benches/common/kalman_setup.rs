//! The Kalman benches' shared setup: the paper's filter at 1 kHz, input/measurement sequences and
//! two bench-only prototypes of the step (not the library's code).

use lqg_core::{c2d, FixedKalmanFilter, KalmanFilter};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use super::{paper_model, paper_v, paper_w};

pub const SEQUENCE: usize = 1024;

/// One predict + update on the fixed filter's public fields; false if S lost definiteness.
pub type Step = fn(&mut FixedKalmanFilter<6, 3, 3>, &SVector<f64, 3>, &SVector<f64, 3>) -> bool;

/// A prototype for comparison (not the library's code): the same predict + Joseph-form update
/// on the filter's public fields, with the products regrouped so that no 6 x 6 x 6 product is
/// formed in the update: (I - K C) P = P - K (P C')' and
/// (I - K C) P (I - K C)' = M - (M C') K' with M = (I - K C) P; the result is then symmetrised
/// as the library does; and K = P C' S^-1 through the closed-form inverse of the 3 x 3 S.
/// Same Joseph form, fewer multiply-adds and far fewer divisions.
pub fn step_regrouped(
    f: &mut FixedKalmanFilter<6, 3, 3>,
    u: &SVector<f64, 3>,
    y: &SVector<f64, 3>,
) -> bool {
    let Some((k, pct, _)) = predict_and_gain(f, u, y) else {
        return false;
    };
    let m = f.p - k * pct.transpose();
    let p = m - (m * f.c.transpose()) * k.transpose() + k * (f.v * k.transpose());
    f.p = (p + p.transpose()) * 0.5;
    true
}

/// What both prototypes share: predict, the innovation covariance S = C P C' + V, its
/// definiteness by Sylvester's criterion (leading minors; no square roots), the gain K = P C' S^-1
/// through the closed-form 3 x 3 inverse (one division instead of nalgebra's Cholesky and
/// per-column solves), and the state update. Returns (K, P C', S), or None if S is not positive
/// definite.
#[inline(always)]
fn predict_and_gain(
    f: &mut FixedKalmanFilter<6, 3, 3>,
    u: &SVector<f64, 3>,
    y: &SVector<f64, 3>,
) -> Option<(SMatrix<f64, 6, 3>, SMatrix<f64, 6, 3>, SMatrix<f64, 3, 3>)> {
    f.x = f.a * f.x + f.b * u;
    f.p = f.a * f.p * f.a.transpose() + f.w;
    let pct = f.p * f.c.transpose();
    let s = f.c * pct + f.v;
    let minor2 = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
    if !(s[(0, 0)] > 0.0 && minor2 > 0.0 && s.determinant() > 0.0) {
        return None;
    }
    let s_inv = s.try_inverse()?;
    let k = pct * s_inv;
    f.x += k * (y - f.c * f.x);
    Some((k, pct, s))
}

/// Prototype B (bench-only): as `step_regrouped`, but the Joseph form expanded,
/// (I - KC) P (I - KC)' + K V K' = P - K (PC')' - (PC') K' + (K S) K', which is the same matrix
/// for any K (so it keeps Joseph's insensitivity to errors in K) but is formed as a sum with
/// cancellation, so it does not keep the factored form's rounding-level guarantee that P stays
/// positive semidefinite.
pub fn step_expanded(
    f: &mut FixedKalmanFilter<6, 3, 3>,
    u: &SVector<f64, 3>,
    y: &SVector<f64, 3>,
) -> bool {
    let Some((k, pct, s)) = predict_and_gain(f, u, y) else {
        return false;
    };
    let n = k * pct.transpose();
    let p = f.p - n - n.transpose() + (k * s) * k.transpose();
    f.p = (p + p.transpose()) * 0.5;
    true
}

pub fn fixed<const R: usize, const C: usize>(m: &DMatrix<f64>) -> SMatrix<f64, R, C> {
    SMatrix::<f64, R, C>::from_column_slice(m.as_slice())
}

/// Deterministic pseudo-random inputs and measurements (xorshift), so the optimiser cannot fold
/// the steps together.
pub fn signals() -> (Vec<SVector<f64, 3>>, Vec<SVector<f64, 3>>) {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let u = (0..SEQUENCE)
        .map(|_| SVector::<f64, 3>::new(next(), next(), next()) * 0.1)
        .collect();
    let y = (0..SEQUENCE)
        .map(|_| SVector::<f64, 3>::new(next(), next(), next()) * 0.1)
        .collect();
    (u, y)
}

/// The filters and signals of the benches.
pub struct Setup {
    pub fixed: FixedKalmanFilter<6, 3, 3>,
    pub dynamic: KalmanFilter,
    pub u: Vec<SVector<f64, 3>>,
    pub y: Vec<SVector<f64, 3>>,
    pub u_dyn: Vec<DVector<f64>>,
    pub y_dyn: Vec<DVector<f64>>,
}

/// The paper's model sampled at 1 kHz (ZOH), W = 0.1 I and V = 0.02 I as the discrete
/// covariances, P0 = 0.01 I, x0 = 0.
pub fn setup() -> Setup {
    let (a, b, c) = paper_model();
    let (ad, bd) = c2d(&a, &b, 1e-3).expect("c2d");
    let (w, v) = (paper_w(), paper_v());
    let p0 = DMatrix::<f64>::identity(6, 6) * 1e-2;
    let fixed_filter = FixedKalmanFilter::<6, 3, 3>::new(
        fixed(&ad),
        fixed(&bd),
        fixed(&c),
        fixed(&w),
        fixed(&v),
        SVector::zeros(),
        fixed(&p0),
    )
    .expect("fixed filter");
    let dynamic = KalmanFilter::new(ad, bd, c, w, v, None, Some(p0)).expect("dynamic filter");
    let (u, y) = signals();
    let u_dyn = u
        .iter()
        .map(|v| DVector::from_column_slice(v.as_slice()))
        .collect();
    let y_dyn = y
        .iter()
        .map(|v| DVector::from_column_slice(v.as_slice()))
        .collect();
    Setup {
        fixed: fixed_filter,
        dynamic,
        u,
        y,
        u_dyn,
        y_dyn,
    }
}
