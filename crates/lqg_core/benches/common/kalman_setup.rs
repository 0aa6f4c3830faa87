//! The Kalman benches' shared setup: the paper's filter at 1 kHz, input/measurement sequences and
//! two bench-only prototypes of the step (not the library's code).

use lqg_core::{FixedKalmanFilter, KalmanFilter};
use nalgebra::{DVector, SVector};

use super::paper_filter;

pub const SEQUENCE: usize = 1024;

/// One predict + update on the fixed filter's public fields; false if S lost definiteness.
pub type Step = fn(&mut FixedKalmanFilter<6, 3, 3>, &SVector<f64, 3>, &SVector<f64, 3>) -> bool;

/// The bench-only prototypes of the step (not the library's code): the same predict and
/// Joseph-form update on the filter's public fields, with the innovation covariance
/// S = C P C' + V tested by Sylvester's criterion (leading minors; no square roots) and the gain
/// K = P C' S^-1 through the closed-form 3 x 3 inverse (one division instead of nalgebra's
/// Cholesky and per-column solves); the result is symmetrised as the library does. False if S is
/// not positive definite.
///
/// * Prototype A, `EXPANDED = false`: the products regrouped so that no 6 x 6 x 6 product is
///   formed in the update: (I - K C) P = P - K (P C')' and (I - K C) P (I - K C)' = M - (M C') K'
///   with M = (I - K C) P. Same Joseph form, fewer multiply-adds and far fewer divisions.
/// * Prototype B, `EXPANDED = true`: the Joseph form expanded,
///   (I - KC) P (I - KC)' + K V K' = P - K (PC')' - (PC') K' + (K S) K', which is the same matrix
///   for any K (so it keeps Joseph's insensitivity to errors in K) but is formed as a sum with
///   cancellation, so it does not keep the factored form's rounding-level guarantee that P stays
///   positive semidefinite.
pub fn step_prototype<const EXPANDED: bool>(
    f: &mut FixedKalmanFilter<6, 3, 3>,
    u: &SVector<f64, 3>,
    y: &SVector<f64, 3>,
) -> bool {
    f.x = f.a * f.x + f.b * u;
    f.p = f.a * f.p * f.a.transpose() + f.w;
    let pct = f.p * f.c.transpose();
    let s = f.c * pct + f.v;
    let minor2 = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
    if !(s[(0, 0)] > 0.0 && minor2 > 0.0 && s.determinant() > 0.0) {
        return false;
    }
    let Some(s_inv) = s.try_inverse() else {
        return false;
    };
    let k = pct * s_inv;
    f.x += k * (y - f.c * f.x);
    let p = if EXPANDED {
        let n = k * pct.transpose();
        f.p - n - n.transpose() + (k * s) * k.transpose()
    } else {
        let m = f.p - k * pct.transpose();
        m - (m * f.c.transpose()) * k.transpose() + k * (f.v * k.transpose())
    };
    f.p = (p + p.transpose()) * 0.5;
    true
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
    let (fixed_filter, [ad, bd, c, w, v, p0]) = paper_filter();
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
