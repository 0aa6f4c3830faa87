//! Bindings of `lqg_core`: Riccati solvers, gains, discretisation, Kalman filters, LQG.
//! Arrays arrive as float64 2-D arrays (the Python layer coerces array-likes) and leave as
//! new numpy arrays; every check happens in the core.

use std::sync::Mutex;

use lqg_core as core;
use nalgebra::{Complex, DMatrix};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{matrix, to_numpy, vector, vector_to_numpy, PyMatrix, PyVector};
use crate::errors::IntoPyResult;

/// Problems of this order or larger release the GIL while they are solved.
const DETACH_ORDER: usize = 24;

type Matrix<'py> = PyReadonlyArray2<'py, f64>;
type PyComplexVector<'py> = Bound<'py, PyArray1<Complex<f64>>>;

/// An argument as the core takes it: a float64 array as an owned nalgebra matrix, an optional one
/// as an optional matrix, a number as it is.
pub trait CoreArg {
    type Core;
    fn core(&self) -> Self::Core;
}

impl CoreArg for Matrix<'_> {
    type Core = DMatrix<f64>;
    fn core(&self) -> DMatrix<f64> {
        matrix(self)
    }
}

impl<T: CoreArg> CoreArg for Option<T> {
    type Core = Option<T::Core>;
    fn core(&self) -> Self::Core {
        self.as_ref().map(T::core)
    }
}

impl CoreArg for f64 {
    type Core = f64;
    fn core(&self) -> f64 {
        *self
    }
}

impl CoreArg for bool {
    type Core = bool;
    fn core(&self) -> bool {
        *self
    }
}

/// A Python function on matrices: the pyfunction `name(py, args...) -> PyResult<out>` whose body
/// sees every argument already converted by its `CoreArg` (shadowing the numpy one); the
/// attributes (doc, `#[pyo3(signature = ...)]`) are the Python-visible signature and docstring.
macro_rules! matrix_function {
    (
        $(#[$attr:meta])*
        fn $name:ident($py:ident $(, $arg:ident: $ty:ty)* $(,)?) -> $out:ty $body:block
    ) => {
        #[pyfunction]
        $(#[$attr])*
        #[allow(clippy::too_many_arguments)]
        fn $name<'py>($py: Python<'py>, $($arg: $ty),*) -> PyResult<$out> {
            $(let $arg = $crate::lqg::CoreArg::core(&$arg);)*
            $body
        }
    };
}
pub(crate) use matrix_function;

fn eigenvalues_to_numpy<'py>(py: Python<'py>, e: &[Complex<f64>]) -> PyComplexVector<'py> {
    e.to_vec().into_pyarray(py)
}

/// Run a cancellable core computation with Python's signal handlers as its cancellation check,
/// so that Ctrl-C stops it and its exception (KeyboardInterrupt) is raised; without the GIL when
/// the problem is large enough for that to pay (the check then takes the GIL for each poll).
/// The check stays `true` once a handler has raised (the core polls it again as it stops).
fn interruptible<T: Send>(
    py: Python<'_>,
    order: usize,
    f: impl FnOnce(core::error::Cancel) -> core::Result<T> + Send,
) -> PyResult<T> {
    let pending: Mutex<Option<PyErr>> = Mutex::new(None);
    let check = || {
        let mut pending = pending
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if pending.is_some() {
            return true;
        }
        match Python::attach(|py| py.check_signals()) {
            Ok(()) => false,
            Err(e) => {
                *pending = Some(e);
                true
            }
        }
    };
    let result = if order >= DETACH_ORDER {
        py.detach(|| f(&check))
    } else {
        f(&check)
    };
    let pending = pending
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    match pending {
        Some(e) => Err(e),
        None => result.py_result(py),
    }
}

fn info_dict<'py>(py: Python<'py>, info: &core::SolveInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("relative_residual", info.relative_residual)?;
    d.set_item("condition_estimate", info.condition_estimate)?;
    d.set_item("iterations", info.iterations)?;
    d.set_item("refinement_steps", info.refinement_steps)?;
    Ok(d)
}

type SolutionTuple<'py> = (
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyComplexVector<'py>,
    Bound<'py, PyDict>,
);

fn solution_tuple<'py>(py: Python<'py>, s: core::RiccatiSolution) -> PyResult<SolutionTuple<'py>> {
    Ok((
        to_numpy(py, &s.x),
        to_numpy(py, &s.gain),
        eigenvalues_to_numpy(py, &s.closed_loop_eigenvalues),
        info_dict(py, &s.info)?,
    ))
}

/// `solve_care` and `solve_dare` by `$solver`: (X, K, closed-loop eigenvalues, info).
macro_rules! riccati_function {
    ($name:ident, $solver:path) => {
        matrix_function! {
            #[doc = concat!("(X, K, closed-loop eigenvalues, info) of `", stringify!($name), "`.")]
            #[pyo3(signature = (a, b, q, r, s=None, e=None, condition=false, allow_marginal=false))]
            fn $name(
                py, a: Matrix<'py>, b: Matrix<'py>, q: Matrix<'py>, r: Matrix<'py>,
                s: Option<Matrix<'py>>, e: Option<Matrix<'py>>, condition: bool, allow_marginal: bool,
            ) -> SolutionTuple<'py> {
                let options = core::SolveOptions {
                    condition_estimate: condition,
                    allow_marginal,
                };
                let solution = interruptible(py, a.nrows(), |cancel| {
                    let (s, e) = (s.as_ref(), e.as_ref());
                    let problem = core::Problem { a: &a, b: &b, q: &q, r: &r, s, e };
                    $solver(&problem, &core::Roles::RICCATI, &options, cancel)
                })?;
                solution_tuple(py, solution)
            }
        }
    };
}

riccati_function!(solve_care, core::riccati::solve_care_cancellable);
riccati_function!(solve_dare, core::riccati::solve_dare_cancellable);

type GainTuple<'py> = (PyMatrix<'py>, PyMatrix<'py>, PyComplexVector<'py>);

fn gain_tuple<'py>(py: Python<'py>, g: core::Gain) -> GainTuple<'py> {
    (
        to_numpy(py, &g.gain),
        to_numpy(py, &g.solution),
        eigenvalues_to_numpy(py, &g.eigenvalues),
    )
}

type Array<'py> = Bound<'py, PyArray2<f64>>;

/// An owned copy of a float64 array taken at once under the GIL, without numpy's borrow
/// tracking (which guards views that outlive a call; its registry, a hash map, costs a few per
/// cent of a paper-model `lqr`).
fn copied(array: &Array<'_>) -> DMatrix<f64> {
    let owned = array.to_owned_array();
    let (rows, cols) = owned.dim();
    match owned.as_slice() {
        Some(row_major) => DMatrix::from_row_slice(rows, cols, row_major),
        None => DMatrix::from_fn(rows, cols, |i, j| owned[[i, j]]),
    }
}

/// `lqr` and `dlqr`: (K, S, E).
macro_rules! regulator_function {
    ($name:ident, $core:ident) => {
        #[pyfunction]
        #[pyo3(signature = (a, b, q, r, n=None))]
        fn $name<'py>(
            py: Python<'py>,
            a: Array<'py>,
            b: Array<'py>,
            q: Array<'py>,
            r: Array<'py>,
            n: Option<Array<'py>>,
        ) -> PyResult<GainTuple<'py>> {
            let (a, b, q, r) = (copied(&a), copied(&b), copied(&q), copied(&r));
            let n = n.as_ref().map(copied);
            let gain = interruptible(py, a.nrows(), |cancel| {
                core::gains::$core(&a, &b, &q, &r, n.as_ref(), cancel)
            })?;
            Ok(gain_tuple(py, gain))
        }
    };
}

regulator_function!(lqr, lqr_cancellable);
regulator_function!(dlqr, dlqr_cancellable);

/// `lqe` (K, P, E) and `dlqe` (filter gain M, predictor gain L, prior P, posterior covariance,
/// eig(A - L C)), each with its conversion of the result.
macro_rules! estimator_function {
    ($name:ident, $core:ident -> $out:ty, $convert:expr) => {
        matrix_function! {
            #[pyo3(signature = (a, g, c, w, v, n=None))]
            fn $name(
                py, a: Matrix<'py>, g: Matrix<'py>, c: Matrix<'py>, w: Matrix<'py>, v: Matrix<'py>,
                n: Option<Matrix<'py>>,
            ) -> $out {
                let result = interruptible(py, a.nrows(), |cancel| {
                    core::gains::$core(&a, &g, &c, &w, &v, n.as_ref(), cancel)
                })?;
                Ok($convert(py, result))
            }
        }
    };
}

type EstimatorTuple<'py> = (
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyComplexVector<'py>,
);

fn estimator_tuple<'py>(py: Python<'py>, e: core::DiscreteEstimator) -> EstimatorTuple<'py> {
    (
        to_numpy(py, &e.filter_gain),
        to_numpy(py, &e.predictor_gain),
        to_numpy(py, &e.prior_covariance),
        to_numpy(py, &e.posterior_covariance),
        eigenvalues_to_numpy(py, &e.eigenvalues),
    )
}

estimator_function!(lqe, lqe_cancellable -> GainTuple<'py>, gain_tuple);
estimator_function!(dlqe, dlqe_cancellable -> EstimatorTuple<'py>, estimator_tuple);

matrix_function! {
    #[pyo3(signature = (a, b, c, q, r, n=None, dt=None))]
    fn lqi(
        py, a: Matrix<'py>, b: Matrix<'py>, c: Matrix<'py>, q: Matrix<'py>, r: Matrix<'py>,
        n: Option<Matrix<'py>>, dt: Option<f64>,
    ) -> GainTuple<'py> {
        let gain = interruptible(py, a.nrows(), |cancel| {
            core::gains::lqi_cancellable(&a, &b, &c, &q, &r, n.as_ref(), dt, cancel)
        })?;
        Ok(gain_tuple(py, gain))
    }
}

matrix_function! {
    fn c2d(py, a: Matrix<'py>, b: Matrix<'py>, dt: f64) -> (PyMatrix<'py>, PyMatrix<'py>) {
        let (ad, bd) = interruptible(py, a.nrows(), |cancel| {
            core::c2d_cancellable(&a, &b, dt, cancel)
        })?;
        Ok((to_numpy(py, &ad), to_numpy(py, &bd)))
    }
}

matrix_function! {
    fn c2d_noise(py, a: Matrix<'py>, w: Matrix<'py>, dt: f64) -> PyMatrix<'py> {
        let wd = interruptible(py, a.nrows(), |cancel| {
            core::c2d_noise_cancellable(&a, &w, dt, cancel)
        })?;
        Ok(to_numpy(py, &wd))
    }
}

/// Discrete Kalman filter (Joseph-form covariance update).
#[pyclass(name = "KalmanFilter", module = "excavator._core")]
struct PyKalmanFilter {
    inner: core::KalmanFilter,
}

#[pymethods]
impl PyKalmanFilter {
    #[new]
    #[pyo3(signature = (a, b, c, w, v, x0=None, p0=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        a: Matrix<'_>,
        b: Matrix<'_>,
        c: Matrix<'_>,
        w: Matrix<'_>,
        v: Matrix<'_>,
        x0: Option<PyReadonlyArray1<'_, f64>>,
        p0: Option<Matrix<'_>>,
    ) -> PyResult<Self> {
        let [a, b, c, w, v] = [a, b, c, w, v].map(|m| m.core());
        let inner = core::KalmanFilter::new(a, b, c, w, v, x0.as_ref().map(vector), p0.core())
            .py_result(py)?;
        Ok(PyKalmanFilter { inner })
    }

    fn predict(&mut self, py: Python<'_>, u: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        self.inner.predict(&vector(&u)).py_result(py)
    }

    fn update<'py>(
        &mut self,
        py: Python<'py>,
        y: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<PyVector<'py>> {
        let innovation = self.inner.update(&vector(&y)).py_result(py)?;
        Ok(vector_to_numpy(py, &innovation))
    }

    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> PyVector<'py> {
        vector_to_numpy(py, self.inner.x())
    }

    #[getter(P)]
    fn covariance<'py>(&self, py: Python<'py>) -> PyMatrix<'py> {
        to_numpy(py, self.inner.p())
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_care, m)?)?;
    m.add_function(wrap_pyfunction!(solve_dare, m)?)?;
    m.add_function(wrap_pyfunction!(lqr, m)?)?;
    m.add_function(wrap_pyfunction!(dlqr, m)?)?;
    m.add_function(wrap_pyfunction!(lqe, m)?)?;
    m.add_function(wrap_pyfunction!(dlqe, m)?)?;
    m.add_function(wrap_pyfunction!(lqi, m)?)?;
    m.add_function(wrap_pyfunction!(c2d, m)?)?;
    m.add_function(wrap_pyfunction!(c2d_noise, m)?)?;
    m.add_class::<PyKalmanFilter>()?;
    Ok(())
}
