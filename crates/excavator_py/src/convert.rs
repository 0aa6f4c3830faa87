//! numpy <-> nalgebra / fixed-array conversions shared by the bindings.

use excavator_sim::config::JointModel;
use nalgebra::{DMatrix, DVector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

pub type PyMatrix<'py> = Bound<'py, PyArray2<f64>>;
pub type PyVector<'py> = Bound<'py, PyArray1<f64>>;

pub fn matrix(array: &PyReadonlyArray2<'_, f64>) -> DMatrix<f64> {
    let view = array.as_array();
    let (rows, cols) = view.dim();
    DMatrix::from_fn(rows, cols, |i, j| view[[i, j]])
}

pub fn vector(array: &PyReadonlyArray1<'_, f64>) -> DVector<f64> {
    let view = array.as_array();
    DVector::from_iterator(view.len(), view.iter().copied())
}

pub fn to_numpy<'py>(py: Python<'py>, m: &DMatrix<f64>) -> PyMatrix<'py> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

pub fn vector_to_numpy<'py>(py: Python<'py>, v: &DVector<f64>) -> PyVector<'py> {
    v.as_slice().to_vec().into_pyarray(py)
}

/// Rows of fixed length as an (n, N) array.
pub fn rows<'py, const N: usize>(py: Python<'py>, v: &[[f64; N]]) -> PyMatrix<'py> {
    Array2::from_shape_fn((v.len(), N), |(i, j)| v[i][j]).into_pyarray(py)
}

/// An (n, 3) array as rows; `name` is the argument's name for the error.
pub fn rows3(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<[f64; 3]>> {
    let view = a.as_array();
    let (n, m) = view.dim();
    if m != 3 {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (n, 3), got ({n}, {m})"
        )));
    }
    Ok((0..n)
        .map(|i| [view[[i, 0]], view[[i, 1]], view[[i, 2]]])
        .collect())
}

/// Three joint models (boom, stick, bucket) from (m, b, c) tuples; `name` is the argument's name for the error.
pub fn joint_models(models: &[(f64, f64, f64)], name: &str) -> PyResult<[JointModel; 3]> {
    match models {
        &[boom, stick, bucket] => Ok([boom, stick, bucket].map(|(m, b, c)| JointModel { m, b, c })),
        _ => Err(PyValueError::new_err(format!(
            "{name} needs three (m, b, c) tuples (boom, stick, bucket), got {}",
            models.len()
        ))),
    }
}

/// Exactly three values (one per joint or cylinder).
pub fn three(v: &[f64], name: &str) -> PyResult<[f64; 3]> {
    match v {
        [a, b, c] => Ok([*a, *b, *c]),
        _ => Err(PyValueError::new_err(format!(
            "{name} needs 3 values, got {}",
            v.len()
        ))),
    }
}
