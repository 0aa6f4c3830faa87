//! `excavator._core`: the Python bindings. Conversion and error mapping only; no numerics.

use pyo3::prelude::*;

mod convert;
mod errors;
mod lqg;
mod sim;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    lqg::register(m)?;
    sim::register(m)?;
    Ok(())
}
