//! Owns the paper's LQG design, the one path both the simulator's controllers and Python's `excavator.design` take:
//! the decoupled joint models stacked into the arm model (state q1, qd1, q2, qd2, q3, qd3; input the desired joint
//! angles; output the measured angles), the weights Q, R, W, V of the configuration's `[paper.design]`, the
//! continuous gains (K from the CARE, L from the filter CARE) and, at a sample period, the discrete design (ZOH
//! model, K from the DARE with Q, R per sample, M from the discrete Kalman filter with W discretised by Van Loan's
//! method and V per sample).

use lqg_core::lqg::{continuous_gains, DiscreteDesign, DiscreteLqg};
use nalgebra::{Complex, DMatrix, DVector};

use crate::config::{Config, JointModel, Paper};
use crate::controller::positive_period;
use crate::error::{Result, SimError};

/// The paper's design and what it was made of.
#[derive(Debug, Clone)]
pub struct PaperDesign {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    pub w: DMatrix<f64>,
    pub v: DMatrix<f64>,
    /// Continuous regulator gain (u = u_ff - K (x_hat - x_ref)) and Kalman-Bucy gain.
    pub k: DMatrix<f64>,
    pub l: DMatrix<f64>,
    /// Eigenvalues of A - B K and of A - L C.
    pub regulator_eigenvalues: Vec<Complex<f64>>,
    pub estimator_eigenvalues: Vec<Complex<f64>>,
    /// The discrete design at `period`, when one was asked for.
    pub discrete: Option<(f64, DiscreteDesign)>,
}

/// A, B, C of the paper's decoupled joint models theta_i = u_i / (m s^2 + b s + c) (state q1, qd1, q2, qd2, q3, qd3).
pub fn paper_model(m: &[JointModel; 3]) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::zeros(6, 6);
    let mut b = DMatrix::zeros(6, 3);
    let mut c = DMatrix::zeros(3, 6);
    for i in 0..3 {
        a[(2 * i, 2 * i + 1)] = 1.0;
        a[(2 * i + 1, 2 * i)] = -m[i].c / m[i].m;
        a[(2 * i + 1, 2 * i + 1)] = -m[i].b / m[i].m;
        b[(2 * i + 1, i)] = 1.0 / m[i].m;
        c[(i, 2 * i)] = 1.0;
    }
    (a, b, c)
}

fn paper_section(cfg: &Config) -> Result<&Paper> {
    cfg.paper
        .as_ref()
        .ok_or_else(|| SimError::config("paper", "section required for the paper's LQG design"))
}

fn check_models(models: &[JointModel; 3]) -> Result<()> {
    for (joint, m) in ["boom", "stick", "bucket"].iter().zip(models) {
        for (name, value) in [("m", m.m), ("b", m.b), ("c", m.c)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SimError::Shape(format!(
                    "joint model {joint}.{name} must be a finite positive number, got {value}"
                )));
            }
        }
    }
    Ok(())
}

fn diagonal(values: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(values))
}

/// The paper's design on `models` (Table 1 of `cfg` if `None`) with `cfg`'s `[paper.design]` weights; with
/// `period = Some(dt)` also the discrete design at that sample period.
pub fn paper_design(
    cfg: &Config,
    models: Option<&[JointModel; 3]>,
    period: Option<f64>,
) -> Result<PaperDesign> {
    let p = paper_section(cfg)?;
    let table = [p.table1.boom, p.table1.stick, p.table1.bucket];
    let models = models.unwrap_or(&table);
    check_models(models)?;
    let d = &p.design;
    let (a, b, c) = paper_model(models);
    let (q, r) = (diagonal(&d.Q_diag), diagonal(&d.R_diag));
    let (w, v) = (diagonal(&d.W_diag), diagonal(&d.V_diag));
    let (regulator, estimator) = continuous_gains([&a, &b, &c], [&q, &r, &w, &v])?;
    let discrete = match period {
        None => None,
        Some(dt) => {
            positive_period(dt)?;
            let (_, design) = DiscreteLqg::design(&a, &b, &c, &q, &r, &w, &v, dt)?;
            Some((dt, design))
        }
    };
    Ok(PaperDesign {
        a,
        b,
        c,
        q,
        r,
        w,
        v,
        k: regulator.gain,
        l: estimator.gain,
        regulator_eigenvalues: regulator.eigenvalues,
        estimator_eigenvalues: estimator.eigenvalues,
        discrete,
    })
}
