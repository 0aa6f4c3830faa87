//! The controller file: everything a controller on the machine needs, as JSON (written by
//! `excavator design --out controller.json`; the format is documented in `docs/logs.md`), and a
//! discrete LQG that runs from it step by step without allocating.
//!
//! The model is in deviations from the operating point the identification found: the
//! controller's input is `u - u_op` and its measurement `y - y_op`, the reference is taken from
//! `y_op` too, and `u_op` is added back to its output. With `x` the state
//! `[th1, w1, th2, w2, th3, w3]` (rad, rad/s) of those deviations, each sample runs
//! `x[k|k] = x[k|k-1] + M (y[k] - C x[k|k-1])`, `u[k] = u_ff[k] - K (x[k|k] - x_ref[k])` with
//! `u_ff[k] = Bd^+ (x_ref[k+1] - Ad x_ref[k])`, and `x[k+1|k] = Ad x[k|k] + Bd u[k]`.
//! The dead times of the joints are carried (`delays_s`) for a design that accounts for them;
//! this controller does not use them.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::LqgError;
use crate::lqg::{controller_shapes, Tracking};

/// The `format` field of a controller file.
pub const FORMAT: &str = "excavator-controller";
/// The version this crate reads.
pub const VERSION: u32 = 1;

/// Why a controller file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ControllerFileError {
    #[error("controller file: {0}")]
    Json(#[from] serde_json::Error),
    #[error("controller file: {0}")]
    Format(String),
    #[error("controller file: {0}")]
    Lqg(#[from] LqgError),
}

/// The operating point of the model (rad): the command `u` and the equilibrium measurement `y`
/// under it, per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingPoint {
    pub u: Vec<f64>,
    pub y: Vec<f64>,
}

/// One joint's model `1/(m s^2 + b s + c)` (the feedforward model) and its dead time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointModel {
    pub joint: String,
    pub m: f64,
    pub b: f64,
    pub c: f64,
    pub tau: f64,
}

/// A design section: matrices as lists of rows, each under its name in the file.
macro_rules! matrix_section {
    ($(#[$doc:meta])* $name:ident { $($field:ident: $key:literal),+ }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $(
                #[serde(rename = $key)]
                pub $field: Vec<Vec<f64>>,
            )+
        }
    };
}

matrix_section! {
    /// The continuous design (for reference and for a controller that integrates its estimator).
    Continuous { a: "A", b: "B", c: "C", k: "K", l: "L" }
}

matrix_section! {
    /// The discrete design at `rate_hz`: ZOH model, regulator gain, filter gain.
    Discrete { ad: "Ad", bd: "Bd", c: "C", k: "K", m: "M" }
}

/// A controller file (version 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerFile {
    pub format: String,
    pub version: u32,
    pub joints: Vec<String>,
    pub rate_hz: f64,
    pub period_s: f64,
    pub models: Vec<JointModel>,
    pub delays_s: Vec<f64>,
    pub operating_point: OperatingPoint,
    pub continuous: Continuous,
    pub discrete: Discrete,
    /// Anything else the writer recorded (weights, provenance); not needed to run.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

fn matrix(name: &str, rows: &[Vec<f64>]) -> Result<DMatrix<f64>, ControllerFileError> {
    let n = rows.len();
    let m = rows.first().map_or(0, Vec::len);
    if n == 0 || m == 0 || rows.iter().any(|r| r.len() != m) {
        return Err(ControllerFileError::Format(format!(
            "{name} must be a non-empty list of equal-length rows"
        )));
    }
    Ok(DMatrix::from_fn(n, m, |i, j| rows[i][j]))
}

impl ControllerFile {
    /// Parse and check the format, version, and the lengths of the per-joint lists.
    pub fn from_json(text: &str) -> Result<Self, ControllerFileError> {
        let file: ControllerFile = serde_json::from_str(text)?;
        if file.format != FORMAT || file.version != VERSION {
            return Err(ControllerFileError::Format(format!(
                "expected format {FORMAT:?} version {VERSION}, got {:?} version {}",
                file.format, file.version
            )));
        }
        let p = file.joints.len();
        for (name, len) in [
            ("models", file.models.len()),
            ("delays_s", file.delays_s.len()),
            ("operating_point.u", file.operating_point.u.len()),
            ("operating_point.y", file.operating_point.y.len()),
        ] {
            if len != p {
                return Err(ControllerFileError::Format(format!(
                    "{name} has {len} entries for {p} joints"
                )));
            }
        }
        if !(file.rate_hz > 0.0 && (file.rate_hz * file.period_s - 1.0).abs() < 1e-9) {
            return Err(ControllerFileError::Format(format!(
                "rate_hz {} and period_s {} disagree",
                file.rate_hz, file.period_s
            )));
        }
        Ok(file)
    }

    /// The discrete controller, its buffers allocated once here.
    pub fn discrete_controller(&self) -> Result<FileController, ControllerFileError> {
        let d = &self.discrete;
        let (ad, bd, c) = (
            matrix("Ad", &d.ad)?,
            matrix("Bd", &d.bd)?,
            matrix("C", &d.c)?,
        );
        let (k, m) = (matrix("K", &d.k)?, matrix("M", &d.m)?);
        let (n, inputs, outputs) =
            controller_shapes(["Ad", "Bd", "M"], [&ad, &bd, &c], &k, &m, self.period_s)?;
        if inputs != self.joints.len() || outputs != self.joints.len() || n != 2 * outputs {
            return Err(ControllerFileError::Format(format!(
                "{} joints (angle and rate each) but Ad has {n} states, Bd {inputs} inputs and \
                 C {outputs} outputs",
                self.joints.len()
            )));
        }
        Ok(FileController {
            tracking: Tracking::new(&ad, ("Bd", &bd), &k, self.period_s)?,
            bd,
            c,
            m,
            u_op: DVector::from_column_slice(&self.operating_point.u),
            y_op: DVector::from_column_slice(&self.operating_point.y),
            x_prior: DVector::zeros(n),
            x_post: DVector::zeros(n),
            innovation: DVector::zeros(outputs),
            error: DVector::zeros(n),
            u: DVector::zeros(inputs),
            scratch: DVector::zeros(n),
        })
    }
}

/// The discrete LQG of a controller file, with every buffer preallocated: [`FileController::step`]
/// does not touch the heap.
#[derive(Debug, Clone)]
pub struct FileController {
    /// Ad, Bd^+, K and the sample period.
    tracking: Tracking,
    bd: DMatrix<f64>,
    c: DMatrix<f64>,
    m: DMatrix<f64>,
    u_op: DVector<f64>,
    y_op: DVector<f64>,
    x_prior: DVector<f64>,
    x_post: DVector<f64>,
    innovation: DVector<f64>,
    error: DVector<f64>,
    u: DVector<f64>,
    scratch: DVector<f64>,
}

impl FileController {
    /// Start from the estimate `x` (deviations from the operating point).
    pub fn reset(&mut self, x: &[f64]) {
        self.x_prior.copy_from_slice(x);
        self.x_post.copy_from_slice(x);
    }

    /// The estimate x[k|k] of the last sample.
    pub fn x_hat(&self) -> &DVector<f64> {
        &self.x_post
    }

    /// One sample: the measured angles `y` (rad, absolute), the reference state now and at the
    /// next sample (`[q1, qd1, q2, qd2, q3, qd3]`, absolute angles), the command written to `u`
    /// (rad, absolute).
    pub fn step(&mut self, y: &[f64], x_ref: &[f64], x_ref_next: &[f64], u: &mut [f64]) {
        let n = self.x_prior.len();
        // innovation = (y - y_op) - C x_prior
        for (i, value) in self.innovation.iter_mut().enumerate() {
            *value = y[i] - self.y_op[i];
        }
        self.innovation.gemv(-1.0, &self.c, &self.x_prior, 1.0);
        self.x_post.copy_from(&self.x_prior);
        self.x_post.gemv(1.0, &self.m, &self.innovation, 1.0);
        // scratch = x_ref_next - Ad x_ref, error = x_post - x_ref (both in deviations: the
        // operating point's angle is subtracted from the angle rows).
        for i in 0..n {
            let op = if i % 2 == 0 { self.y_op[i / 2] } else { 0.0 };
            self.error[i] = x_ref[i] - op;
            self.scratch[i] = x_ref_next[i] - op;
        }
        let law = &self.tracking;
        self.scratch.gemv(-1.0, &law.a, &self.error, 1.0);
        self.u.gemv(1.0, &law.b_pinv, &self.scratch, 0.0);
        self.error.axpy(1.0, &self.x_post, -1.0);
        self.u.gemv(-1.0, &law.k, &self.error, 1.0);
        // x_prior = Ad x_post + Bd u (deviations)
        self.x_prior.gemv(1.0, &law.a, &self.x_post, 0.0);
        self.x_prior.gemv(1.0, &self.bd, &self.u, 1.0);
        for (i, value) in u.iter_mut().enumerate() {
            *value = self.u[i] + self.u_op[i];
        }
    }
}
