//! Owns `SimError`, the one error type of the simulator: configuration, TOML parsing, kinematics, divergence,
//! shape, LQG (the core's error inside) and thread-pool errors. Every fallible public function returns it, so nothing in the crate panics on bad input.

use thiserror::Error;

/// Everything that can go wrong while building or running the plant.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A configuration value is missing, out of range or inconsistent. `key` is the dotted TOML key.
    #[error("configuration error at `{key}`: {message}")]
    Config { key: String, message: String },

    /// The TOML text could not be parsed (syntax error, wrong type, unknown key).
    #[error("TOML error: {0}")]
    Toml(String),

    /// A file could not be read.
    #[error("I/O error reading `{path}`: {message}")]
    Io { path: String, message: String },

    /// A pose or cylinder length is unreachable or outside the limits.
    #[error("kinematics error: {0}")]
    Kinematics(String),

    /// The simulation produced a non-finite or unphysical state.
    #[error("simulation diverged at t = {t:.6} s: {state}")]
    Diverged { t: f64, state: String },

    /// A sampled controller's period is not a whole number of physics steps, so it could not hold
    /// its output for the period it was designed for.
    #[error(
        "controller period {period:e} s is not a whole number of physics steps (simulation.dt = {dt:e} s); \
         choose simulation.dt = period / k for an integer k >= 1"
    )]
    ControllerPeriod { period: f64, dt: f64 },

    /// Input arrays with inconsistent lengths or non-finite entries.
    #[error("shape error: {0}")]
    Shape(String),

    /// The LQG controller's design or estimator failed in `lqg_core` (a Riccati equation without a stabilising
    /// solution, a weight that is not definite), kept whole so that its kind reaches the caller.
    #[error("LQG: {0}")]
    Lqg(#[from] lqg_core::LqgError),

    /// The worker threads of a batch could not be started.
    #[error("cannot build a thread pool: {0}")]
    ThreadPool(String),
}

impl SimError {
    pub(crate) fn config(key: impl Into<String>, message: impl Into<String>) -> Self {
        SimError::Config {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// Result alias used across the crate.
pub type Result<T> = std::result::Result<T, SimError>;
