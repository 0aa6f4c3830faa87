//! Discrete Kalman filters for x+ = A x + B u + w, y = C x + v, E[ww'] = W, E[vv'] = V:
//! a time-varying filter on dynamic matrices, the same filter on fixed-size matrices with no heap
//! allocation per step (for the paper's 6 states, 3 inputs, 3 outputs), and a steady-state filter.
//! Covariance updates use Joseph's form, which keeps P symmetric positive semidefinite.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use crate::error::{LqgError, Result};
use crate::linalg::symmetrize;
use crate::validate;

/// The checked model shared by the filters: returns (n, m, p).
fn validate_model(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    w: &DMatrix<f64>,
    v: &DMatrix<f64>,
) -> Result<(usize, usize, usize)> {
    let n = validate::square("A", a)?;
    let m = validate::with_rows("B", b, n)?;
    if c.ncols() != n || c.nrows() == 0 {
        return Err(LqgError::Shape {
            name: "C",
            expected: format!("(p, {n}) with p >= 1"),
            rows: c.nrows(),
            cols: c.ncols(),
        });
    }
    validate::finite("C", c)?;
    validate::positive_semidefinite("W", w, n)?;
    validate::positive_definite("V", v, c.nrows())?;
    Ok((n, m, c.nrows()))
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

/// Time-varying discrete Kalman filter.
#[derive(Debug, Clone)]
pub struct KalmanFilter {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    w: DMatrix<f64>,
    v: DMatrix<f64>,
    x: DVector<f64>,
    p: DMatrix<f64>,
}

impl KalmanFilter {
    /// `x0` defaults to zero; `p0` defaults to the steady-state prior covariance (the filter
    /// starts converged), which requires (C, A) detectable — pass `p0` otherwise.
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        w: DMatrix<f64>,
        v: DMatrix<f64>,
        x0: Option<DVector<f64>>,
        p0: Option<DMatrix<f64>>,
    ) -> Result<Self> {
        let (n, _, _) = validate_model(&a, &b, &c, &w, &v)?;
        let x = match x0 {
            Some(x0) => {
                vector("x0", &x0, n)?;
                x0
            }
            None => DVector::zeros(n),
        };
        let p = match p0 {
            Some(p0) => {
                validate::positive_semidefinite("P0", &p0, n)?;
                p0
            }
            None => {
                let identity = DMatrix::identity(n, n);
                crate::gains::dlqe(&a, &identity, &c, &w, &v, None)?.prior_covariance
            }
        };
        Ok(KalmanFilter {
            a,
            b,
            c,
            w,
            v,
            x,
            p,
        })
    }

    pub fn x(&self) -> &DVector<f64> {
        &self.x
    }

    pub fn p(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Time update: x <- A x + B u, P <- A P A' + W.
    pub fn predict(&mut self, u: &DVector<f64>) -> Result<()> {
        vector("u", u, self.b.ncols())?;
        self.x = &self.a * &self.x + &self.b * u;
        self.p = &self.a * &self.p * self.a.transpose() + &self.w;
        symmetrize(&mut self.p);
        Ok(())
    }

    /// Measurement update with Joseph's form; returns the innovation y - C x (before the update).
    pub fn update(&mut self, y: &DVector<f64>) -> Result<DVector<f64>> {
        vector("y", y, self.c.nrows())?;
        let innovation = y - &self.c * &self.x;
        let mut s = &self.c * &self.p * self.c.transpose() + &self.v;
        symmetrize(&mut s);
        let chol = s
            .cholesky()
            .ok_or(LqgError::NotPositiveDefinite { name: "C P C' + V" })?;
        let k = chol.solve(&(&self.c * &self.p)).transpose();
        self.x += &k * &innovation;
        let n = self.x.len();
        let i_kc = DMatrix::identity(n, n) - &k * &self.c;
        self.p = &i_kc * &self.p * i_kc.transpose() + &k * &self.v * k.transpose();
        symmetrize(&mut self.p);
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

    #[inline]
    pub fn predict(&mut self, u: &SVector<f64, M>) {
        self.x = self.a * self.x + self.b * u;
        self.p = self.a * self.p * self.a.transpose() + self.w;
    }

    /// Measurement update; returns false (and leaves the state alone) if C P C' + V has lost
    /// definiteness, which only non-finite data can cause.
    #[inline]
    pub fn update(&mut self, y: &SVector<f64, P>) -> bool {
        let pct = self.p * self.c.transpose();
        let s = self.c * pct + self.v;
        let Some(chol) = s.cholesky() else {
            return false;
        };
        let k = chol.solve(&pct.transpose()).transpose();
        self.x += k * (y - self.c * self.x);
        let i_kc = SMatrix::<f64, N, N>::identity() - k * self.c;
        let p = i_kc * self.p * i_kc.transpose() + k * self.v * k.transpose();
        self.p = (p + p.transpose()) * 0.5;
        true
    }
}

/// The steady-state filter: fixed gain M from `dlqe`, x[k|k] = x[k|k-1] + M (y - C x[k|k-1]).
#[derive(Debug, Clone)]
pub struct SteadyStateKalmanFilter {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    filter_gain: DMatrix<f64>,
    x: DVector<f64>,
}

impl SteadyStateKalmanFilter {
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        w: DMatrix<f64>,
        v: DMatrix<f64>,
        x0: Option<DVector<f64>>,
    ) -> Result<Self> {
        let (n, _, _) = validate_model(&a, &b, &c, &w, &v)?;
        let identity = DMatrix::identity(n, n);
        let filter_gain = crate::gains::dlqe(&a, &identity, &c, &w, &v, None)?.filter_gain;
        let x = match x0 {
            Some(x0) => {
                vector("x0", &x0, n)?;
                x0
            }
            None => DVector::zeros(n),
        };
        Ok(SteadyStateKalmanFilter {
            a,
            b,
            c,
            filter_gain,
            x,
        })
    }

    pub fn x(&self) -> &DVector<f64> {
        &self.x
    }

    pub fn filter_gain(&self) -> &DMatrix<f64> {
        &self.filter_gain
    }

    pub fn predict(&mut self, u: &DVector<f64>) -> Result<()> {
        vector("u", u, self.b.ncols())?;
        self.x = &self.a * &self.x + &self.b * u;
        Ok(())
    }

    pub fn update(&mut self, y: &DVector<f64>) -> Result<DVector<f64>> {
        vector("y", y, self.c.nrows())?;
        let innovation = y - &self.c * &self.x;
        self.x += &self.filter_gain * &innovation;
        Ok(innovation)
    }
}
