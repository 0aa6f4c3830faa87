//! Bindings of the Monte Carlo sampling (`excavator_sim::uncertainty`): one run's draw, and a batch of a study's
//! runs in parallel with the GIL released, each returned as a row whether it succeeded or not. Conversion and
//! error mapping only.

use excavator_sim::uncertainty::{self, Value};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::PyConfig;
use crate::errors::{status_of, IntoPyResult};
use crate::sim::{closed_loop, result_dict, ReferenceArrays};

fn values_dict<'py>(py: Python<'py>, values: Vec<(String, Value)>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in values {
        match v {
            Value::Number(x) => d.set_item(k, x)?,
            Value::Text(s) => d.set_item(k, s)?,
        }
    }
    Ok(d)
}

/// Run `index` of the study of seed `seed`: a dict with `config` (the drawn configuration), `noise_seed`,
/// `strength` (the soil-force factor at each terrain node, or None) and `values` (what was drawn, by name).
#[pyfunction]
fn uncertainty_draw<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyConfig>,
    seed: u64,
    index: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let d = uncertainty::draw(&config.get().inner, seed, index).py_result(py)?;
    let out = PyDict::new(py);
    out.set_item("config", PyConfig::wrap(d.config))?;
    out.set_item("noise_seed", d.noise_seed)?;
    out.set_item("strength", d.strength.map(|s| s.into_pyarray(py)))?;
    out.set_item("values", values_dict(py, d.values)?)?;
    Ok(out)
}

/// The runs `indices` of the study of seed `seed` over a reference (the tuple `(t, q, qd, qdd)`), in parallel on
/// `threads` threads (0: all cores) with the GIL released. One dict per run, in order: `index`, `noise_seed`,
/// `values`, `status` (`ok`, `stalled`: finished, but the machine could not follow the reference, `diverged`,
/// `failed`), `error` (None if ok; what stalled, or the error) and `run` (the time series, None unless the run
/// finished).
#[pyfunction]
#[pyo3(signature = (config, reference, controller, seed, indices, threads=0))]
fn run_study<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyConfig>,
    reference: ReferenceArrays<'py>,
    controller: &Bound<'py, PyDict>,
    seed: u64,
    indices: Vec<u64>,
    threads: usize,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let (cfg, reference, spec) = closed_loop(py, config, reference, controller)?;
    let runs = py
        .detach(|| uncertainty::run_study(&cfg, &reference, &spec, seed, &indices, threads))
        .py_result(py)?;
    let mut out = Vec::with_capacity(runs.len());
    for r in runs {
        let d = PyDict::new(py);
        d.set_item("index", r.index)?;
        d.set_item("noise_seed", r.noise_seed)?;
        d.set_item("values", values_dict(py, r.values)?)?;
        d.set_item("wall_time_s", r.wall_time_s)?;
        match r.result {
            Ok(run) => {
                match &r.stall {
                    None => {
                        d.set_item("status", "ok")?;
                        d.set_item("error", py.None())?;
                    }
                    Some(stall) => {
                        d.set_item("status", "stalled")?;
                        d.set_item("error", stall.to_string())?;
                    }
                }
                d.set_item("run", result_dict(py, r.noise_seed.unwrap_or(0), run)?)?;
            }
            Err(e) => {
                let (status, error) = status_of(&e);
                d.set_item("status", status)?;
                d.set_item("error", error)?;
                d.set_item("run", py.None())?;
            }
        }
        out.push(d);
    }
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(uncertainty_draw, m)?)?;
    m.add_function(wrap_pyfunction!(run_study, m)?)?;
    Ok(())
}
