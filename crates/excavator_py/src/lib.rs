//! `excavator._core`: the Python bindings. Conversion and error mapping only; no numerics.

use pyo3::prelude::*;

mod errors;
mod lqg;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    lqg::register(m)?;
    Ok(())
}
