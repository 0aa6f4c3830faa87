//! The one place where core errors become Python exceptions. The exception classes live in
//! `excavator.errors` (so that `RiccatiError` can subclass `numpy.linalg.LinAlgError`):
//! malformed input -> `ValueError`; no stabilising solution -> `RiccatiError`.

use lqg_core::LqgError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// Raise `excavator.errors.<class_name>(message)`, falling back to `fallback` if the module
/// cannot be imported (which only a broken installation causes).
fn python_exception(py: Python<'_>, class_name: &str, message: String) -> PyErr {
    let instance = py
        .import("excavator.errors")
        .and_then(|module| module.getattr(class_name))
        .and_then(|class| class.call1((message.clone(),)));
    match instance {
        Ok(instance) => PyErr::from_value(instance),
        Err(_) => PyRuntimeError::new_err(message),
    }
}

pub fn lqg_error(py: Python<'_>, error: LqgError) -> PyErr {
    match error {
        LqgError::NoStabilizingSolution(_) => {
            python_exception(py, "RiccatiError", error.to_string())
        }
        other => PyValueError::new_err(other.to_string()),
    }
}

/// Map a core result into a Python one.
pub trait IntoPyResult<T> {
    fn py_result(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, LqgError> {
    fn py_result(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| lqg_error(py, e))
    }
}
