//! `excavator._core`: the Python bindings. Conversion and error mapping only; no numerics.

use pyo3::prelude::*;

mod config;
mod controller;
mod convert;
mod delay;
mod design;
mod errors;
mod lqg;
mod sim;
mod study;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    config::register(m)?;
    design::register(m)?;
    delay::register(m)?;
    lqg::register(m)?;
    sim::register(m)?;
    study::register(m)?;
    Ok(())
}
