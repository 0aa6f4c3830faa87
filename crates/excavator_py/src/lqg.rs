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

#[allow(clippy::too_many_arguments)]
fn riccati<'py>(
    py: Python<'py>,
    discrete: bool,
    a: Matrix<'py>,
    b: Matrix<'py>,
    q: Matrix<'py>,
    r: Matrix<'py>,
    s: Option<Matrix<'py>>,
    e: Option<Matrix<'py>>,
    condition: bool,
    allow_marginal: bool,
) -> PyResult<SolutionTuple<'py>> {
    let (a, b, q, r, s, e) = (
        matrix(&a),
        matrix(&b),
        matrix(&q),
        matrix(&r),
        optional(&s),
        optional(&e),
    );
    let options = core::SolveOptions {
        condition_estimate: condition,
        allow_marginal,
    };
    let solution = solve(py, a.nrows(), || {
        let solver = if discrete {
            core::solve_dare
        } else {
            core::solve_care
        };
        solver(&a, &b, &q, &r, s.as_ref(), e.as_ref(), &options)
    })
    .py_result(py)?;
    solution_tuple(py, solution)
}

/// (X, K, closed-loop eigenvalues, info) of the CARE.
#[pyfunction]
#[pyo3(signature = (a, b, q, r, s=None, e=None, condition=false, allow_marginal=false))]
#[allow(clippy::too_many_arguments)]
fn solve_care<'py>(
    py: Python<'py>,
    a: Matrix<'py>,
    b: Matrix<'py>,
    q: Matrix<'py>,
    r: Matrix<'py>,
    s: Option<Matrix<'py>>,
    e: Option<Matrix<'py>>,
    condition: bool,
    allow_marginal: bool,
) -> PyResult<SolutionTuple<'py>> {
    riccati(py, false, a, b, q, r, s, e, condition, allow_marginal)
}

/// (X, K, closed-loop eigenvalues, info) of the DARE.
#[pyfunction]
#[pyo3(signature = (a, b, q, r, s=None, e=None, condition=false, allow_marginal=false))]
#[allow(clippy::too_many_arguments)]
fn solve_dare<'py>(
    py: Python<'py>,
    a: Matrix<'py>,
    b: Matrix<'py>,
    q: Matrix<'py>,
    r: Matrix<'py>,
    s: Option<Matrix<'py>>,
    e: Option<Matrix<'py>>,
    condition: bool,
    allow_marginal: bool,
) -> PyResult<SolutionTuple<'py>> {
    riccati(py, true, a, b, q, r, s, e, condition, allow_marginal)
}

type GainTuple<'py> = (PyMatrix<'py>, PyMatrix<'py>, PyComplexVector<'py>);

fn gain_tuple<'py>(py: Python<'py>, g: core::Gain) -> GainTuple<'py> {
    (
        to_numpy(py, &g.gain),
        to_numpy(py, &g.solution),
        eigenvalues_to_numpy(py, &g.eigenvalues),
    )
}

fn regulator<'py>(
    py: Python<'py>,
    discrete: bool,
    a: Matrix<'py>,
    b: Matrix<'py>,
    q: Matrix<'py>,
    r: Matrix<'py>,
    n: Option<Matrix<'py>>,
) -> PyResult<GainTuple<'py>> {
    let (a, b, q, r, n) = (matrix(&a), matrix(&b), matrix(&q), matrix(&r), optional(&n));
    let gain = solve(py, a.nrows(), || {
        let design = if discrete { core::dlqr } else { core::lqr };
        design(&a, &b, &q, &r, n.as_ref())
    })
    .py_result(py)?;
    Ok(gain_tuple(py, gain))
}

#[pyfunction]
#[pyo3(signature = (a, b, q, r, n=None))]
fn lqr<'py>(
    py: Python<'py>,
    a: Matrix<'py>,
    b: Matrix<'py>,
    q: Matrix<'py>,
    r: Matrix<'py>,
    n: Option<Matrix<'py>>,
) -> PyResult<GainTuple<'py>> {
    regulator(py, false, a, b, q, r, n)
}

#[pyfunction]
#[pyo3(signature = (a, b, q, r, n=None))]
fn dlqr<'py>(
    py: Python<'py>,
    a: Matrix<'py>,
    b: Matrix<'py>,
    q: Matrix<'py>,
    r: Matrix<'py>,
    n: Option<Matrix<'py>>,
) -> PyResult<GainTuple<'py>> {
    regulator(py, true, a, b, q, r, n)
}

#[pyfunction]
#[pyo3(signature = (a, g, c, w, v, n=None))]
fn lqe<'py>(
    py: Python<'py>,
    a: Matrix<'py>,
    g: Matrix<'py>,
    c: Matrix<'py>,
    w: Matrix<'py>,
    v: Matrix<'py>,
    n: Option<Matrix<'py>>,
) -> PyResult<GainTuple<'py>> {
    let (a, g, c, w, v, n) = (
        matrix(&a),
        matrix(&g),
        matrix(&c),
        matrix(&w),
        matrix(&v),
        optional(&n),
    );
    let gain = solve(py, a.nrows(), || core::lqe(&a, &g, &c, &w, &v, n.as_ref())).py_result(py)?;
    Ok(gain_tuple(py, gain))
}

type EstimatorTuple<'py> = (
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyMatrix<'py>,
    PyComplexVector<'py>,
);

/// (filter gain M, predictor gain L, prior P, posterior covariance, eig(A - L C)).
#[pyfunction]
#[pyo3(signature = (a, g, c, w, v, n=None))]
fn dlqe<'py>(
    py: Python<'py>,
    a: Matrix<'py>,
    g: Matrix<'py>,
    c: Matrix<'py>,
    w: Matrix<'py>,
    v: Matrix<'py>,
    n: Option<Matrix<'py>>,
) -> PyResult<EstimatorTuple<'py>> {
    let (a, g, c, w, v, n) = (
        matrix(&a),
        matrix(&g),
        matrix(&c),
        matrix(&w),
        matrix(&v),
        optional(&n),
    );
    let e = solve(py, a.nrows(), || core::dlqe(&a, &g, &c, &w, &v, n.as_ref())).py_result(py)?;
    Ok((
        to_numpy(py, &e.filter_gain),
        to_numpy(py, &e.predictor_gain),
        to_numpy(py, &e.prior_covariance),
        to_numpy(py, &e.posterior_covariance),
        eigenvalues_to_numpy(py, &e.eigenvalues),
    ))
}

#[pyfunction]
#[pyo3(signature = (a, b, c, q, r, n=None, dt=None))]
#[allow(clippy::too_many_arguments)]
fn lqi<'py>(
    py: Python<'py>,
    a: Matrix<'py>,
    b: Matrix<'py>,
    c: Matrix<'py>,
    q: Matrix<'py>,
    r: Matrix<'py>,
    n: Option<Matrix<'py>>,
    dt: Option<f64>,
) -> PyResult<GainTuple<'py>> {
    let (a, b, c, q, r, n) = (
        matrix(&a),
        matrix(&b),
        matrix(&c),
        matrix(&q),
        matrix(&r),
        optional(&n),
    );
    let gain = solve(py, a.nrows(), || {
        core::lqi(&a, &b, &c, &q, &r, n.as_ref(), dt)
    })
    .py_result(py)?;
    Ok(gain_tuple(py, gain))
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

#[pyfunction]
fn c2d<'py>(
    py: Python<'py>,
    a: Matrix<'py>,
    b: Matrix<'py>,
    dt: f64,
) -> PyResult<(PyMatrix<'py>, PyMatrix<'py>)> {
    let (a, b) = (matrix(&a), matrix(&b));
    let (ad, bd) = interruptible(py, |cancel| core::c2d_cancellable(&a, &b, dt, cancel))?;
    Ok((to_numpy(py, &ad), to_numpy(py, &bd)))
}

#[pyfunction]
fn c2d_noise<'py>(
    py: Python<'py>,
    a: Matrix<'py>,
    w: Matrix<'py>,
    dt: f64,
) -> PyResult<PyMatrix<'py>> {
    let (a, w) = (matrix(&a), matrix(&w));
    let wd = interruptible(py, |cancel| core::c2d_noise_cancellable(&a, &w, dt, cancel))?;
    Ok(to_numpy(py, &wd))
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
        let inner = core::KalmanFilter::new(
            matrix(&a),
            matrix(&b),
            matrix(&c),
            matrix(&w),
            matrix(&v),
            x0.as_ref().map(vector),
            optional(&p0),
        )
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
