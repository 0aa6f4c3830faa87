//! Bindings of `lqg_core`: Riccati solvers, gains, discretisation, Kalman filters, LQG.
//! Arrays arrive as float64 2-D arrays (the Python layer coerces array-likes) and leave as
//! new numpy arrays; every check happens in the core.

use lqg_core as core;
use nalgebra::{Complex, DMatrix};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{matrix, to_numpy, vector, vector_to_numpy, PyMatrix, PyVector};
use crate::errors::IntoPyResult;

/// Problems of this order or larger release the GIL while they are solved.
const DETACH_ORDER: usize = 24;

type Matrix<'py> = PyReadonlyArray2<'py, f64>;
type PyComplexVector<'py> = Bound<'py, PyArray1<Complex<f64>>>;

fn optional(array: &Option<Matrix<'_>>) -> Option<DMatrix<f64>> {
    array.as_ref().map(matrix)
}

fn eigenvalues_to_numpy<'py>(py: Python<'py>, e: &[Complex<f64>]) -> PyComplexVector<'py> {
    e.to_vec().into_pyarray(py)
}

/// Run `f` without the GIL when the problem is large enough for that to pay.
fn solve<T: Send>(py: Python<'_>, order: usize, f: impl FnOnce() -> T + Send) -> T {
    if order >= DETACH_ORDER {
        py.detach(f)
    } else {
        f()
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

/// The owned nalgebra copies of numpy arguments, shadowing them: `matrices!(a, b; n)` for the
/// required `a`, `b` and the optional `n`.
macro_rules! matrices {
    ($($required:ident),+ $(; $($optional:ident),+)?) => {
        $(let $required = matrix(&$required);)+
        $($(let $optional = optional(&$optional);)+)?
    };
}

/// A binding of a core function of float64 matrices: `fn name(py; a, b; n) with (dt: f64, flag:
/// bool = false) -> Out { body }` takes the required matrices `a`, `b`, the optional `n` (default
/// None) and the further arguments (with their defaults, if any), and runs `body` on the
/// matrices' nalgebra copies (`matrices!`).
macro_rules! matrix_function {
    (
        $(#[$attr:meta])*
        fn $name:ident($py:ident; $($m:ident),+ $(; $($o:ident),+)?)
            $(with ($($arg:ident: $ty:ty $(= $default:tt)?),+))? -> $out:ty $body:block
    ) => {
        $(#[$attr])*
        #[pyfunction]
        #[pyo3(signature = ($($m,)+ $($($o = None,)+)? $($($arg $(= $default)?,)+)?))]
        #[allow(clippy::too_many_arguments)]
        fn $name<'py>(
            $py: Python<'py>,
            $($m: Matrix<'py>,)+
            $($($o: Option<Matrix<'py>>,)+)?
            $($($arg: $ty,)+)?
        ) -> PyResult<$out> {
            matrices!($($m),+ $(; $($o),+)?);
            $body
        }
    };
}

/// `solve_care` and `solve_dare`: (X, K, closed-loop eigenvalues, info).
macro_rules! riccati_function {
    ($name:ident) => {
        matrix_function! {
            #[doc = concat!("(X, K, closed-loop eigenvalues, info) of `", stringify!($name), "`.")]
            fn $name(py; a, b, q, r; s, e)
                with (condition: bool = false, allow_marginal: bool = false) -> SolutionTuple<'py>
            {
                let options = core::SolveOptions {
                    condition_estimate: condition,
                    allow_marginal,
                };
                let solution = solve(py, a.nrows(), || {
                    core::$name(&a, &b, &q, &r, s.as_ref(), e.as_ref(), &options)
                });
                solution_tuple(py, solution.py_result(py)?)
            }
        }
    };
}

riccati_function!(solve_care);
riccati_function!(solve_dare);

/// `lqr`, `dlqr` (K, S, E), `lqe` (K, P, E) and `dlqe` (filter gain M, predictor gain L, prior P,
/// posterior covariance, eig(A - L C)): the core function of the same name on the matrices and an
/// optional cross term `n`, with its conversion of the result.
macro_rules! gain_function {
    ($name:ident($first:ident $(, $m:ident)+) -> $out:ty, $convert:ident) => {
        matrix_function! {
            fn $name(py; $first $(, $m)+; n) -> $out {
                let result = solve(py, $first.nrows(), || {
                    core::$name(&$first $(, &$m)+, n.as_ref())
                });
                Ok($convert(py, result.py_result(py)?))
            }
        }
    };
}

type GainTuple<'py> = (PyMatrix<'py>, PyMatrix<'py>, PyComplexVector<'py>);

fn gain_tuple<'py>(py: Python<'py>, g: core::Gain) -> GainTuple<'py> {
    (
        to_numpy(py, &g.gain),
        to_numpy(py, &g.solution),
        eigenvalues_to_numpy(py, &g.eigenvalues),
    )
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

gain_function!(lqr(a, b, q, r) -> GainTuple<'py>, gain_tuple);
gain_function!(dlqr(a, b, q, r) -> GainTuple<'py>, gain_tuple);
gain_function!(lqe(a, g, c, w, v) -> GainTuple<'py>, gain_tuple);
gain_function!(dlqe(a, g, c, w, v) -> EstimatorTuple<'py>, estimator_tuple);

matrix_function! {
    fn lqi(py; a, b, c, q, r; n) with (dt: Option<f64> = None) -> GainTuple<'py> {
        let gain = solve(py, a.nrows(), || core::lqi(&a, &b, &c, &q, &r, n.as_ref(), dt));
        Ok(gain_tuple(py, gain.py_result(py)?))
    }
}

/// Run a cancellable core computation with Python's signal handlers polled as its cancellation
/// check, so that Ctrl-C stops it; the handler's exception (KeyboardInterrupt) is re-raised.
fn interruptible<T>(
    py: Python<'_>,
    f: impl FnOnce(&mut dyn FnMut() -> bool) -> core::Result<T>,
) -> PyResult<T> {
    let mut pending: Option<PyErr> = None;
    let result = f(&mut || match py.check_signals() {
        Ok(()) => false,
        Err(e) => {
            pending = Some(e);
            true
        }
    });
    match (result, pending) {
        (Err(core::LqgError::Interrupted), Some(e)) => Err(e),
        (result, _) => result.py_result(py),
    }
}

matrix_function! {
    fn c2d(py; a, b) with (dt: f64) -> (PyMatrix<'py>, PyMatrix<'py>) {
        let (ad, bd) = interruptible(py, |cancel| core::c2d_cancellable(&a, &b, dt, cancel))?;
        Ok((to_numpy(py, &ad), to_numpy(py, &bd)))
    }
}

matrix_function! {
    fn c2d_noise(py; a, w) with (dt: f64) -> PyMatrix<'py> {
        let wd = interruptible(py, |cancel| core::c2d_noise_cancellable(&a, &w, dt, cancel))?;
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
        matrices!(a, b, c, w, v; p0);
        let inner =
            core::KalmanFilter::new(a, b, c, w, v, x0.as_ref().map(vector), p0).py_result(py)?;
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
