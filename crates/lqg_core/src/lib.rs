//! `lqg_core`: stabilising solutions of the algebraic Riccati equations, LQR / LQI / Kalman
//! gains, zero-order-hold discretisation, Kalman filters and LQG tracking controllers, on
//! nalgebra. Pure Rust; the Python bindings live in a separate crate.
//!
//! Conventions follow SciPy (`solve_continuous_are`, `solve_discrete_are`) for the Riccati
//! equations and python-control / MATLAB for the gains (`K, S, E`).

pub mod controller_file;
pub mod delay;
pub mod discretize;
pub mod error;
pub mod expm;
pub mod gains;
pub mod kalman;
mod linalg;
pub mod lqg;
mod lu;
pub mod margins;
pub mod riccati;
mod schur;
mod tolerances;
mod validate;

pub use delay::{c2d_delayed, dlqi_delayed, DelayedLqi, DelayedModel};
pub use discretize::{c2d, c2d_cancellable, c2d_noise, c2d_noise_cancellable};
pub use error::{LqgError, NoSolution, Result};
pub use gains::{dlqe, dlqr, lqe, lqi, lqr, DiscreteEstimator, Gain};
pub use kalman::{FixedKalmanFilter, KalmanFilter, SteadyStateKalmanFilter};
pub use lqg::{ContinuousLqg, DiscreteDesign, DiscreteLqg};
pub use margins::{loop_margins, Margins};
pub use riccati::{Problem, RiccatiSolution, Roles, SolveInfo, SolveOptions};

use nalgebra::DMatrix;

/// `riccati::$name` on SciPy's argument list (A, B, Q, R, S, E) with the generic role names.
macro_rules! riccati_solver {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        pub fn $name(
            a: &DMatrix<f64>,
            b: &DMatrix<f64>,
            q: &DMatrix<f64>,
            r: &DMatrix<f64>,
            s: Option<&DMatrix<f64>>,
            e: Option<&DMatrix<f64>>,
            options: &SolveOptions,
        ) -> Result<RiccatiSolution> {
            riccati::$name(&Problem { a, b, q, r, s, e }, &Roles::RICCATI, options)
        }
    };
}

riccati_solver!(
    /// Solve the CARE `A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S') + Q = 0` (SciPy's conventions).
    solve_care
);
riccati_solver!(
    /// Solve the DARE `A'XA - E'XE - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q = 0` (SciPy's conventions).
    solve_dare
);
