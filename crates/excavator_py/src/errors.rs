//! The one place where core errors become Python exceptions. The exception classes live in
//! `excavator.errors` (so that `RiccatiError` can subclass `numpy.linalg.LinAlgError`):
//!
//! | core error | Python |
//! |---|---|
//! | `LqgError::NoStabilizingSolution` | `excavator.RiccatiError` (a `numpy.linalg.LinAlgError`) |
//! | `LqgError::Overflow` (an exponential or a filter step out of range) | `OverflowError` |
//! | `LqgError::Interrupted` (a cancelled computation) | `KeyboardInterrupt` |
//! | other `LqgError` (shapes, finiteness, definiteness) | `ValueError` |
//! | `SimError::Config`, `Toml`, `Io` | `excavator.ConfigError` (a `ValueError`) |
//! | `SimError::Diverged` | `excavator.SimulationError` (a `RuntimeError`) |
//! | `SimError::Kinematics`, `ControllerPeriod`, `Shape` | `ValueError` |
//! | `SimError::Lqg(e)` | as `e` above (a Riccati failure inside a run is an `excavator.RiccatiError`) |
//! | `SimError::ThreadPool` | `RuntimeError` |
//!
//! A run of a study that fails is not raised but becomes its row: `status` `diverged` for `SimError::Diverged`,
//! `failed` for any other error, and `error` the message prefixed with the class above (`status_of`).

use excavator_sim::SimError;
use lqg_core::LqgError;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOverflowError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// `excavator.errors.<class_name>(message)`; if that module cannot be imported (a broken
/// installation), the built-in base class the package's class derives from.
fn package_exception(
    py: Python<'_>,
    class_name: &str,
    message: String,
    is_value_error: bool,
) -> PyErr {
    let instance = py
        .import("excavator.errors")
        .and_then(|module| module.getattr(class_name))
        .and_then(|class| class.call1((message.clone(),)));
    match instance {
        Ok(instance) => PyErr::from_value(instance),
        Err(_) if is_value_error => PyValueError::new_err(message),
        Err(_) => PyRuntimeError::new_err(message),
    }
}

pub trait ToPyErr {
    fn to_py_err(self, py: Python<'_>) -> PyErr;
}

impl ToPyErr for LqgError {
    fn to_py_err(self, py: Python<'_>) -> PyErr {
        match self {
            LqgError::NoStabilizingSolution(_) => {
                package_exception(py, "RiccatiError", self.to_string(), true)
            }
            LqgError::Overflow { .. } => PyOverflowError::new_err(self.to_string()),
            LqgError::Interrupted => PyKeyboardInterrupt::new_err(self.to_string()),
            other => PyValueError::new_err(other.to_string()),
        }
    }
}

impl ToPyErr for SimError {
    fn to_py_err(self, py: Python<'_>) -> PyErr {
        match self {
            SimError::Config { .. } | SimError::Toml(_) | SimError::Io { .. } => {
                package_exception(py, "ConfigError", self.to_string(), true)
            }
            SimError::Diverged { .. } => {
                package_exception(py, "SimulationError", self.to_string(), false)
            }
            SimError::Kinematics(_) | SimError::ControllerPeriod { .. } | SimError::Shape(_) => {
                PyValueError::new_err(self.to_string())
            }
            SimError::Lqg(e) => e.to_py_err(py),
            SimError::ThreadPool(_) => PyRuntimeError::new_err(self.to_string()),
        }
    }
}

/// The study row of a failed run: (`status`, `error`), the error prefixed with the class it would raise.
pub fn status_of(e: &SimError) -> (&'static str, String) {
    let class = match e {
        SimError::Config { .. } | SimError::Toml(_) | SimError::Io { .. } => "ConfigError",
        SimError::Diverged { .. } => "SimulationError",
        SimError::Kinematics(_) | SimError::ControllerPeriod { .. } | SimError::Shape(_) => {
            "ValueError"
        }
        SimError::Lqg(LqgError::NoStabilizingSolution(_)) => "RiccatiError",
        SimError::Lqg(_) => "ValueError",
        SimError::ThreadPool(_) => "RuntimeError",
    };
    let status = match e {
        SimError::Diverged { .. } => "diverged",
        _ => "failed",
    };
    (status, format!("{class}: {e}"))
}

/// Map a core result into a Python one.
pub trait IntoPyResult<T> {
    fn py_result(self, py: Python<'_>) -> PyResult<T>;
}

impl<T, E: ToPyErr> IntoPyResult<T> for Result<T, E> {
    fn py_result(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| e.to_py_err(py))
    }
}
