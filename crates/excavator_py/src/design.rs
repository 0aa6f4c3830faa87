//! Bindings of the simulator's controller design: the paper's LQG (`excavator_sim::design`) and the PID's
//! defaults, so that Python designs and defaults come from the one Rust source. Conversion only.

use excavator_sim::controller::{PID_DEFAULTS, PID_DEFAULTS_RATIONALE};
use excavator_sim::design::paper_design;
use excavator_sim::lqi;
use nalgebra::Complex;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::PyConfig;
use crate::convert::{joint_models, to_numpy};
use crate::errors::IntoPyResult;

fn poles<'py>(py: Python<'py>, e: &[Complex<f64>]) -> Bound<'py, PyArray1<Complex<f64>>> {
    e.to_vec().into_pyarray(py)
}

/// The paper's LQG on `models` (three (m, b, c); Table 1 if None) with the configuration's `[paper.design]`
/// weights, and with `period` (s) the discrete design: a dict of numpy arrays (A, B, C, Q, R, W, V, K, L,
/// regulator_poles, estimator_poles and, if discrete, Ad, Bd, Kd, M, discrete_regulator_poles,
/// discrete_estimator_poles).
#[pyfunction]
#[pyo3(signature = (config, models=None, period=None))]
fn paper_lqg_design<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyConfig>,
    models: Option<Vec<(f64, f64, f64)>>,
    period: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let models = models.map(|m| joint_models(&m, "models")).transpose()?;
    let cfg = &config.get().inner;
    let d = py
        .detach(|| paper_design(cfg, models.as_ref(), period))
        .py_result(py)?;
    let out = PyDict::new(py);
    for (name, m) in [
        ("A", &d.a),
        ("B", &d.b),
        ("C", &d.c),
        ("Q", &d.q),
        ("R", &d.r),
        ("W", &d.w),
        ("V", &d.v),
        ("K", &d.k),
        ("L", &d.l),
    ] {
        out.set_item(name, to_numpy(py, m))?;
    }
    out.set_item("regulator_poles", poles(py, &d.regulator_eigenvalues))?;
    out.set_item("estimator_poles", poles(py, &d.estimator_eigenvalues))?;
    if let Some((dt, z)) = &d.discrete {
        out.set_item("period", *dt)?;
        out.set_item("Ad", to_numpy(py, &z.ad))?;
        out.set_item("Bd", to_numpy(py, &z.bd))?;
        out.set_item("Kd", to_numpy(py, &z.k))?;
        out.set_item("M", to_numpy(py, &z.filter_gain))?;
        out.set_item(
            "discrete_regulator_poles",
            poles(py, &z.regulator_eigenvalues),
        )?;
        out.set_item(
            "discrete_estimator_poles",
            poles(py, &z.estimator_eigenvalues),
        )?;
    }
    Ok(out)
}

/// The delay-aware LQI of `lqi-discrete` (`excavator_sim::lqi`) from joint models, dead times tau (s) and the
/// configuration's [timing] and [lqi], at `period` (s): one dict per joint with the augmented model, the filter's
/// model (A_e, B_e, C_e: the augmented model, extended by the disturbance estimate if any), the gains (M on the
/// filter's state, K_d on the disturbance estimate), the loop broken at the plant input (A_L, B_L, C_L) and its
/// margins (`lqi::loop_set`: with `coordination = "task"` loop at a time, the other joints' loops closed).
#[pyfunction]
fn lqi_design<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyConfig>,
    models: Vec<(f64, f64, f64)>,
    tau: Vec<f64>,
    period: f64,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let models = joint_models(&models, "models")?;
    let tau = crate::convert::three(&tau, "tau")?;
    let cfg = &config.get().inner;
    let joints = lqi::design(cfg, &models, &tau, None, period).py_result(py)?;
    let loops = lqi::loop_set(cfg, &joints).py_result(py)?;
    let mut out = Vec::new();
    for (j, ((al, bl, cl), m)) in joints.iter().zip(loops.iter()) {
        let d = crate::delay::model_dict(py, &j.design.model)?;
        d.set_item("K_x", to_numpy(py, &j.design.k_x))?;
        d.set_item("K_i", to_numpy(py, &j.design.k_i))?;
        d.set_item("K_d", to_numpy(py, &j.design.k_d))?;
        d.set_item("A_e", to_numpy(py, &j.design.estimator.a))?;
        d.set_item("B_e", to_numpy(py, &j.design.estimator.b))?;
        d.set_item("C_e", to_numpy(py, &j.design.estimator.c))?;
        d.set_item("M", to_numpy(py, &j.design.filter_gain))?;
        d.set_item("A_L", to_numpy(py, al))?;
        d.set_item("B_L", to_numpy(py, bl))?;
        d.set_item("C_L", to_numpy(py, cl))?;
        d.set_item("input_delay", j.input_delay)?;
        d.set_item("regulator_radius", j.design.regulator_radius)?;
        d.set_item("estimator_radius", j.design.estimator_radius)?;
        d.set_item("margins", crate::delay::margins_dict(py, m)?)?;
        out.push(d);
    }
    Ok(out)
}

/// The PID's default gains (period, kp, ki, kd, tau_d) and why they are what they are (`rationale`).
#[pyfunction]
fn pid_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PID_DEFAULTS;
    let out = PyDict::new(py);
    out.set_item("period", d.period)?;
    out.set_item("kp", d.kp.to_vec())?;
    out.set_item("ki", d.ki.to_vec())?;
    out.set_item("kd", d.kd.to_vec())?;
    out.set_item("tau_d", d.tau_d)?;
    out.set_item("rationale", PID_DEFAULTS_RATIONALE)?;
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(paper_lqg_design, m)?)?;
    m.add_function(wrap_pyfunction!(pid_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(lqi_design, m)?)?;
    Ok(())
}
