//! Discrete Kalman filters for x+ = A x + B u + w, y = C x + v, E[ww'] = W, E[vv'] = V:
//! a time-varying filter on dynamic matrices, the same filter on fixed-size matrices with no heap
//! allocation per step (`fixed`: for the paper's 6 states, 3 inputs, 3 outputs), and a
//! steady-state filter.
//! Covariance updates use Joseph's form, which keeps P symmetric positive semidefinite.

use nalgebra::{DMatrix, DVector};

use crate::error::{LqgError, Result};
use crate::linalg::symmetrize;
use crate::validate;

mod fixed;
pub use fixed::FixedKalmanFilter;

/// The checked model shared by the filters: returns the state order n.
pub(crate) fn validate_model(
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
