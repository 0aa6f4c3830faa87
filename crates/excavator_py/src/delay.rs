//! Bindings of `lqg_core::delay` and `lqg_core::margins`: the delay-augmented ZOH model, the delay-aware discrete
//! LQI with its Kalman filter, and the margins of a discrete loop. Conversion and error mapping only.

use lqg_core::delay::{c2d_delayed as core_c2d_delayed, dlqi_delayed as core_dlqi, DelayedModel};
use lqg_core::margins::{loop_margins as core_margins, Margins};
use nalgebra::DMatrix;
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{matrix, to_numpy, PyMatrix};
use crate::errors::ToPyErr;
use crate::lqg::{matrix_function, CoreArg};

type Matrix<'py> = PyReadonlyArray2<'py, f64>;

pub fn model_dict<'py>(py: Python<'py>, m: &DelayedModel) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("A", to_numpy(py, &m.a))?;
    d.set_item("B", to_numpy(py, &m.b))?;
    d.set_item("C", to_numpy(py, &m.c))?;
    d.set_item("dt", m.dt)?;
    d.set_item("input_samples", m.input_samples)?;
    d.set_item("output_samples", m.output_samples)?;
    Ok(d)
}

pub fn margins_dict<'py>(py: Python<'py>, m: &Margins) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("gain_margin", m.gain_margin)?;
    d.set_item("phase_crossover", m.phase_crossover)?;
    d.set_item("phase_margin_deg", m.phase_margin_deg)?;
    d.set_item("gain_crossover", m.gain_crossover)?;
    d.set_item("delay_margin", m.delay_margin)?;
    Ok(d)
}

/// The continuous plant and the loop's delays as one tuple `(A, B, C, dt, input_delay, output_delay)`: what both
/// the delayed model and the delay-aware design are made of.
#[derive(FromPyObject)]
struct DelayedPlant<'py>(Matrix<'py>, Matrix<'py>, Matrix<'py>, f64, f64, f64);

/// The plant as the core takes it: the continuous A and the ZOH model with the delays as states.
impl CoreArg for DelayedPlant<'_> {
    type Core = lqg_core::Result<(DMatrix<f64>, DelayedModel)>;
    fn core(&self) -> Self::Core {
        let DelayedPlant(a, b, c, dt, input_delay, output_delay) = self;
        let a = matrix(a);
        let m = core_c2d_delayed(&a, &matrix(b), &matrix(c), *dt, *input_delay, *output_delay)?;
        Ok((a, m))
    }
}

matrix_function! {
    /// The ZOH model of the plant (A, B, C, dt, input_delay, output_delay) with its delays as states: dict A, B, C, dt,
    /// input_samples, output_samples.
    fn c2d_delayed(py, plant: DelayedPlant<'py>) -> Bound<'py, PyDict> {
        let (_, model) = plant.map_err(|e| e.to_py_err(py))?;
        model_dict(py, &model)
    }
}

/// (K_x, K_i, M, A_L, B_L, C_L).
type LoopDesign<'py> = (
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyMatrix<'py>,
);

matrix_function! {
    /// The delay-aware discrete LQI on the plant (A, B, C, dt, input_delay, output_delay): returns
    /// (K_x, K_i, M, A_L, B_L, C_L) with the loop broken at the plant input; with `w_d` the filter also estimates the
    /// input-equivalent disturbances (M is then on the state extended by them).
    #[pyo3(signature = (plant, q, q_i, r, w, v, w_d=None))]
    fn dlqi_delayed(
        py, plant: DelayedPlant<'py>, q: Matrix<'py>, q_i: Matrix<'py>, r: Matrix<'py>, w: Matrix<'py>,
        v: Matrix<'py>, w_d: Option<Matrix<'py>>,
    ) -> LoopDesign<'py> {
        let (ac, model) = plant.map_err(|e| e.to_py_err(py))?;
        let qa = model.plant_weight(&q).map_err(|e| e.to_py_err(py))?;
        let d = core_dlqi(&model, &qa, &q_i, &r, &ac, &w, &v, w_d.as_ref()).map_err(|e| e.to_py_err(py))?;
        let (al, bl, cl) = d.loop_at_input();
        Ok((
            to_numpy(py, &d.k_x),
            to_numpy(py, &d.k_i),
            to_numpy(py, &d.filter_gain),
            to_numpy(py, &al),
            to_numpy(py, &bl),
            to_numpy(py, &cl),
        ))
    }
}

matrix_function! {
    /// Margins of the SISO discrete loop C (zI - A)^-1 B at dt.
    fn loop_margins(py, a: Matrix<'py>, b: Matrix<'py>, c: Matrix<'py>, dt: f64) -> Bound<'py, PyDict> {
        let m = core_margins(&a, &b, &c, dt).map_err(|e| e.to_py_err(py))?;
        margins_dict(py, &m)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(c2d_delayed, m)?)?;
    m.add_function(wrap_pyfunction!(dlqi_delayed, m)?)?;
    m.add_function(wrap_pyfunction!(loop_margins, m)?)?;
    Ok(())
}
