//! The LQG tracking controller: a Kalman estimator plus an LQ regulator acting on the estimated
//! deviation from a reference trajectory, with a model-based feedforward.
//!
//! Control law (both forms): `u = u_ff - K (x_hat - x_ref)`, where `u_ff` makes the reference an
//! exact trajectory of the model — continuous: `u_ff = B^+ (dx_ref/dt - A x_ref)`, discrete:
//! `u_ff = Bd^+ (x_ref[k+1] - Ad x_ref[k])` — so that with a perfect model and no noise the
//! controller tracks exactly and the feedback acts only on the error.
//!
//! * `ContinuousLqg` is the paper's design (K from the CARE, L from the filter CARE). Its
//!   estimator dx_hat/dt = A x_hat + B u + L (y - C x_hat) is advanced by the exact zero-order-hold
//!   solution over the simulation step, so it is stable at any step; the closed loop through the
//!   plant is not, unless the step resolves the regulator's fast poles.
//! * `DiscreteLqg` runs at a sample period: K from the DARE on the ZOH model, the current-estimate
//!   Kalman filter (gain M from `dlqe`), i.e. at each sample
//!   `x[k|k] = x[k|k-1] + M (y[k] - C x[k|k-1])`, `u[k] = u_ff[k] - K (x[k|k] - x_ref[k])`,
//!   `x[k+1|k] = Ad x[k|k] + Bd u[k]`.

use nalgebra::{Complex, DMatrix, DVector};

use crate::discretize::{c2d, c2d_noise};
use crate::error::{LqgError, Result};
use crate::gains::{dlqe, dlqr, lqe, lqr, Gain};
use crate::kalman::vector as check_vector;
use crate::validate;

/// The regulator both controllers apply to their estimate: `u = u_ff - K (x_hat - x_ref)` with
/// the feedforward `u_ff = B^+ (target - A x_ref)` (target dx_ref/dt, or x_ref[k+1] for a
/// discrete model), B^+ the least-squares left inverse (pseudo-inverse) of B.
#[derive(Debug, Clone)]
pub(crate) struct Tracking {
    pub a: DMatrix<f64>,
    pub b_pinv: DMatrix<f64>,
    pub k: DMatrix<f64>,
    pub dt: f64,
}

impl Tracking {
    /// `b_name` is the caller's name of B, for the error when it has no left inverse.
    pub fn new(
        a: &DMatrix<f64>,
        (b_name, b): (&'static str, &DMatrix<f64>),
        k: &DMatrix<f64>,
        dt: f64,
    ) -> Result<Self> {
        let b_pinv = b
            .clone()
            .pseudo_inverse(1e-12 * b.norm().max(f64::MIN_POSITIVE))
            .map_err(|_| LqgError::Singular { name: b_name })?;
        Ok(Tracking {
            a: a.clone(),
            b_pinv,
            k: k.clone(),
            dt,
        })
    }

    pub fn feedforward(&self, x_ref: &DVector<f64>, target: &DVector<f64>) -> DVector<f64> {
        &self.b_pinv * (target - &self.a * x_ref)
    }

    pub fn control(
        &self,
        x_hat: &DVector<f64>,
        x_ref: &DVector<f64>,
        u_ff: &DVector<f64>,
    ) -> DVector<f64> {
        u_ff - &self.k * (x_hat - x_ref)
    }
}

/// The checks both controllers share: model (A, B, C), regulator gain K (m x n), estimator gain
/// (n x p) and step; `names` are the caller's names of A, B and the estimator gain.
pub(crate) fn controller_shapes(
    names: [&'static str; 3],
    [a, b, c]: [&DMatrix<f64>; 3],
    k: &DMatrix<f64>,
    estimator_gain: &DMatrix<f64>,
    dt: f64,
) -> Result<(usize, usize, usize)> {
    let (n, m, p) = validate::model([names[0], names[1], "C"], a, b, c)?;
    validate::shape("K", k, m, n)?;
    validate::shape(names[2], estimator_gain, n, p)?;
    validate::positive_scalar("dt", dt)?;
    Ok((n, m, p))
}

/// The continuous design's gains with their closed-loop eigenvalues: K = lqr(A, B, Q, R)
/// (eigenvalues of A - B K) and L = lqe(A, I, C, W, V) (eigenvalues of A - L C).
pub fn continuous_gains(
    [a, b, c]: [&DMatrix<f64>; 3],
    [q, r, w, v]: [&DMatrix<f64>; 4],
) -> Result<(Gain, Gain)> {
    let regulator = lqr(a, b, q, r, None)?;
    let identity = DMatrix::identity(a.nrows(), a.nrows());
    Ok((regulator, lqe(a, &identity, c, w, v, None)?))
}

/// A constructor on matrices and a step, as both controllers have two: `new` from a model and
/// gains, `design` from the continuous model (A, B, C), the weights Q, R and the noise W, V; the
/// step (or sample period) last.
macro_rules! constructor {
    ($(#[$doc:meta])* $name:ident($($m:ident),+; $dt:ident) -> $out:ty $body:block) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        pub fn $name($($m: &DMatrix<f64>,)+ $dt: f64) -> Result<$out> $body
    };
}

/// The accessors both controllers have: the regulator gain K and the step (or sample period)
/// of their `tracking`, their estimator gain (`$gain`, in the field `$gain_field`) and their
/// estimate (`x_hat`, in the field `$x_field`).
macro_rules! accessors {
    ($gain:ident -> $gain_field:ident, $(#[$doc:meta])* x_hat -> $x_field:ident) => {
        pub fn gain(&self) -> &DMatrix<f64> {
            &self.tracking.k
        }
        pub fn $gain(&self) -> &DMatrix<f64> {
            &self.$gain_field
        }
        pub fn dt(&self) -> f64 {
            self.tracking.dt
        }
        $(#[$doc])*
        pub fn x_hat(&self) -> &DVector<f64> {
            &self.$x_field
        }
    };
}

/// The paper's continuous-time LQG controller.
#[derive(Debug, Clone)]
pub struct ContinuousLqg {
    tracking: Tracking,
    l: DMatrix<f64>,
    /// Exact step of the estimator: x_hat <- phi x_hat + gamma_u u + gamma_y y.
    phi: DMatrix<f64>,
    gamma_u: DMatrix<f64>,
    gamma_y: DMatrix<f64>,
    x_hat: DVector<f64>,
}

impl ContinuousLqg {
    constructor! {
        /// From given gains K (m x n) and L (n x p); `dt` is the step at which `advance` is called.
        new(a, b, c, k, l; dt) -> Self {
            let (n, m, p) = controller_shapes(["A", "B", "L"], [a, b, c], k, l, dt)?;
            let estimator = a - l * c;
            let mut inputs = DMatrix::zeros(n, m + p);
            inputs.view_mut((0, 0), (n, m)).copy_from(b);
            inputs.view_mut((0, m), (n, p)).copy_from(l);
            let (phi, gamma) = c2d(&estimator, &inputs, dt)?;
            Ok(ContinuousLqg {
                tracking: Tracking::new(a, ("B", b), k, dt)?,
                l: l.clone(),
                phi,
                gamma_u: gamma.columns(0, m).into_owned(),
                gamma_y: gamma.columns(m, p).into_owned(),
                x_hat: DVector::zeros(n),
            })
        }
    }

    constructor! {
        /// Design from weights: K = lqr(A, B, Q, R), L = lqe(A, I, C, W, V).
        design(a, b, c, q, r, w, v; dt) -> Self {
            let (regulator, estimator) = continuous_gains([a, b, c], [q, r, w, v])?;
            Self::new(a, b, c, &regulator.gain, &estimator.gain, dt)
        }
    }

    accessors!(estimator_gain -> l, x_hat -> x_hat);

    pub fn reset(&mut self, x_hat: &DVector<f64>) -> Result<()> {
        check_vector("x_hat", x_hat, self.x_hat.len())?;
        self.x_hat.copy_from(x_hat);
        Ok(())
    }

    /// u_ff = B^+ (dx_ref/dt - A x_ref).
    pub fn feedforward(&self, x_ref: &DVector<f64>, xdot_ref: &DVector<f64>) -> DVector<f64> {
        self.tracking.feedforward(x_ref, xdot_ref)
    }

    /// u = u_ff - K (x_hat - x_ref).
    pub fn control(&self, x_ref: &DVector<f64>, u_ff: &DVector<f64>) -> DVector<f64> {
        self.tracking.control(&self.x_hat, x_ref, u_ff)
    }

    /// Advance the estimator by `dt` with u and y held.
    pub fn advance(&mut self, u: &DVector<f64>, y: &DVector<f64>) {
        self.x_hat = &self.phi * &self.x_hat + &self.gamma_u * u + &self.gamma_y * y;
    }
}

/// The discrete-time LQG controller at a fixed sample period.
#[derive(Debug, Clone)]
pub struct DiscreteLqg {
    /// Ad, Bd^+, K and the sample period.
    tracking: Tracking,
    bd: DMatrix<f64>,
    c: DMatrix<f64>,
    m: DMatrix<f64>,
    x_prior: DVector<f64>,
    x_post: DVector<f64>,
}

/// The discrete design, with what it was made of.
#[derive(Debug, Clone)]
pub struct DiscreteDesign {
    pub ad: DMatrix<f64>,
    pub bd: DMatrix<f64>,
    pub k: DMatrix<f64>,
    pub filter_gain: DMatrix<f64>,
    pub regulator_eigenvalues: Vec<Complex<f64>>,
    pub estimator_eigenvalues: Vec<Complex<f64>>,
}

impl DiscreteLqg {
    constructor! {
        /// From a discrete model and gains: K (m x n) and the filter gain M (n x p).
        new(ad, bd, c, k, filter_gain; dt) -> Self {
            let (n, _, _) = controller_shapes(["Ad", "Bd", "M"], [ad, bd, c], k, filter_gain, dt)?;
            Ok(DiscreteLqg {
                tracking: Tracking::new(ad, ("B", bd), k, dt)?,
                bd: bd.clone(),
                c: c.clone(),
                m: filter_gain.clone(),
                x_prior: DVector::zeros(n),
                x_post: DVector::zeros(n),
            })
        }
    }

    constructor! {
        /// The design from a continuous model: ZOH at `dt`, K = dlqr(Ad, Bd, Q, R) with the
        /// continuous weights applied per sample, the process noise intensity W discretised by
        /// Van Loan's method, V the covariance of one sample's measurement noise.
        design(a, b, c, q, r, w, v; dt) -> (Self, DiscreteDesign) {
            let (ad, bd) = c2d(a, b, dt)?;
            let regulator = dlqr(&ad, &bd, q, r, None)?;
            let wd = c2d_noise(a, w, dt)?;
            let identity = DMatrix::identity(a.nrows(), a.nrows());
            let estimator = dlqe(&ad, &identity, c, &wd, v, None)?;
            let controller = Self::new(&ad, &bd, c, &regulator.gain, &estimator.filter_gain, dt)?;
            let design = DiscreteDesign {
                ad,
                bd,
                k: regulator.gain,
                filter_gain: estimator.filter_gain,
                regulator_eigenvalues: regulator.eigenvalues,
                estimator_eigenvalues: estimator.eigenvalues,
            };
            Ok((controller, design))
        }
    }

    accessors!(
        filter_gain -> m,
        /// The current (posterior) estimate x[k|k] of the last sample.
        x_hat -> x_post
    );

    /// Set the prior estimate x[k|k-1] of the next sample.
    pub fn reset(&mut self, x_prior: &DVector<f64>) -> Result<()> {
        check_vector("x_hat", x_prior, self.x_prior.len())?;
        self.x_prior.copy_from(x_prior);
        self.x_post.copy_from(x_prior);
        Ok(())
    }

    /// u_ff = Bd^+ (x_ref[k+1] - Ad x_ref[k]).
    pub fn feedforward(&self, x_ref: &DVector<f64>, x_ref_next: &DVector<f64>) -> DVector<f64> {
        self.tracking.feedforward(x_ref, x_ref_next)
    }

    /// One sample: filter update with y, control, and prediction to the next sample.
    pub fn step(
        &mut self,
        y: &DVector<f64>,
        x_ref: &DVector<f64>,
        u_ff: &DVector<f64>,
    ) -> DVector<f64> {
        self.x_post = &self.x_prior + &self.m * (y - &self.c * &self.x_prior);
        let u = self.tracking.control(&self.x_post, x_ref, u_ff);
        self.x_prior = &self.tracking.a * &self.x_post + &self.bd * &u;
        u
    }
}
