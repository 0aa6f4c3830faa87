//! Bindings of `excavator_sim`: the `Simulator` (the plant stepped from Python; one plant behind a lock, so that
//! threads sharing it take turns, and long steps in chunks that look at Python's signals in between) and the
//! closed-loop runner (whole manoeuvres and seeded batches in Rust, with the GIL released), each built from a
//! validated `excavator._core.Config` (`config.rs`). Conversion and error mapping only: configuration problems ->
//! `excavator.errors.ConfigError`, divergence -> `excavator.errors.SimulationError`, malformed input ->
//! `ValueError`.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};

use excavator_sim as core;
use excavator_sim::config::Config;
use excavator_sim::controller::ControllerSpec;
use excavator_sim::kinematics::Kinematics;
use excavator_sim::runner::{RunOptions, RunResult, SIGNALS};
use excavator_sim::trajectory::Reference;
use excavator_sim::{Plant, SimError};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::PyConfig;
use crate::controller::controller_spec;
use crate::convert::{rows, rows3, three};
use crate::errors::{IntoPyResult, ToPyErr};

/// Most physics steps one `step` call may ask for: 1e9 is a day of machine time at the 0.1 ms step, hours of
/// computing; a larger `n` is a slip (a time in place of a count), not a run.
pub const MAX_STEPS: u64 = 1_000_000_000;
/// Physics steps between two looks at Python's signals during a long `step` (milliseconds of computing), so that
/// Ctrl-C and `signal.alarm` stop it.
const SIGNAL_CHECK_STEPS: u64 = 4096;

/// The nonlinear backhoe, stepped from Python. Threads that share one take turns: a call waits, without the
/// GIL, until the plant is free.
#[pyclass(name = "Simulator", module = "excavator._core", frozen)]
pub struct Simulator {
    plant: Mutex<Plant>,
    /// The thread inside `step` ([`thread_token`]; 0: none). A signal handler that the step runs on that thread
    /// and that calls the simulator would wait for itself; it gets an error instead.
    stepping: AtomicUsize,
}

/// A number that tells the live threads apart: the address of a thread-local.
fn thread_token() -> usize {
    thread_local!(static TOKEN: u8 = const { 0 });
    TOKEN.with(|t| t as *const u8 as usize)
}

/// Marks the calling thread as inside `step` for as long as it lives.
struct Stepping<'a>(&'a AtomicUsize);

impl<'a> Stepping<'a> {
    fn enter(flag: &'a AtomicUsize) -> Self {
        flag.store(thread_token(), Ordering::Release);
        Stepping(flag)
    }
}

impl Drop for Stepping<'_> {
    fn drop(&mut self) {
        self.0.store(0, Ordering::Release);
    }
}

impl Simulator {
    /// The plant, once no other thread uses it. The wait releases the GIL, which the thread holding the plant
    /// may need to finish.
    fn plant(&self, py: Python<'_>) -> PyResult<MutexGuard<'_, Plant>> {
        if self.stepping.load(Ordering::Acquire) == thread_token() {
            return Err(PyRuntimeError::new_err(
                "the simulator is in a step on this thread: a signal handler cannot use it until the step \
                 returns or raises",
            ));
        }
        loop {
            match self.plant.try_lock() {
                Ok(plant) => return Ok(plant),
                // A call that panicked leaves the plant as it was at the panic; later calls see that state.
                Err(TryLockError::Poisoned(poisoned)) => return Ok(poisoned.into_inner()),
                Err(TryLockError::WouldBlock) => py.detach(|| drop(self.plant.lock())),
            }
        }
    }

    /// Three values (one per joint or cylinder) through the plant's kinematics.
    fn through_kinematics(
        &self,
        py: Python<'_>,
        values: &[f64],
        name: &str,
        map: impl Fn(&Kinematics, &[f64; 3]) -> core::Result<[f64; 3]>,
    ) -> PyResult<Vec<f64>> {
        let v = three(values, name)?;
        Ok(map(self.plant(py)?.kinematics(), &v)
            .py_result(py)?
            .to_vec())
    }
}

#[pymethods]
impl Simulator {
    #[new]
    #[pyo3(signature = (config, seed=0, passive=false))]
    fn new(
        py: Python<'_>,
        config: &Bound<'_, PyConfig>,
        seed: u64,
        passive: bool,
    ) -> PyResult<Self> {
        let plant = Plant::new(&config.get().inner, seed, passive).py_result(py)?;
        Ok(Simulator {
            plant: Mutex::new(plant),
            stepping: AtomicUsize::new(0),
        })
    }

    #[getter]
    fn dt(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.plant(py)?.dt())
    }
    #[getter]
    fn t(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.plant(py)?.t())
    }
    #[getter]
    fn passive(&self, py: Python<'_>) -> PyResult<bool> {
        Ok(self.plant(py)?.passive())
    }
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.plant(py)?.q().to_vec().into_pyarray(py))
    }
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.plant(py)?.qd().to_vec().into_pyarray(py))
    }

    /// Put the arm at q (rad), rates qd (default zero); pressures hold the pose; fresh terrain; t = 0.
    #[pyo3(signature = (q, qd=None))]
    fn reset(&self, py: Python<'_>, q: Vec<f64>, qd: Option<Vec<f64>>) -> PyResult<()> {
        let q = three(&q, "q")?;
        let qd = qd.map(|v| three(&v, "qd")).transpose()?;
        self.plant(py)?.reset(&q, qd.as_ref()).py_result(py)
    }

    /// Advance n physics steps (1 to `MAX_STEPS`) holding u (desired cylinder lengths, m; default: the last
    /// command). The GIL is released while stepping; every `SIGNAL_CHECK_STEPS` steps Python's signal handlers
    /// run, and an exception they raise (KeyboardInterrupt) stops the call there, the plant at that step.
    #[pyo3(signature = (u=None, n=1))]
    fn step(&self, py: Python<'_>, u: Option<Vec<f64>>, n: u64) -> PyResult<()> {
        if !(1..=MAX_STEPS).contains(&n) {
            return Err(PyValueError::new_err(format!(
                "n must be a whole number of steps in [1, {MAX_STEPS}], got {n}"
            )));
        }
        let mut u = u.map(|v| three(&v, "u")).transpose()?;
        let mut plant = self.plant(py)?;
        let _stepping = Stepping::enter(&self.stepping);
        let mut left = n;
        while left > 0 {
            let chunk = left.min(SIGNAL_CHECK_STEPS);
            let (plant, command) = (&mut *plant, u.take());
            // Later chunks hold the command the first one applied, as one call of `n` steps would.
            py.detach(|| plant.step(command.as_ref(), chunk as usize))
                .py_result(py)?;
            left -= chunk;
            if left > 0 {
                py.check_signals()?;
            }
        }
        Ok(())
    }

    /// Desired joint angles (rad) -> desired rod lengths through the kinematics, applied from the next step.
    fn set_joint_command(&self, py: Python<'_>, q_des: Vec<f64>) -> PyResult<()> {
        let q = three(&q_des, "q_des")?;
        self.plant(py)?.set_joint_command(&q).py_result(py)
    }

    /// Noisy joint angles (one sensor sample).
    fn measure<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.plant(py)?.measure().to_vec().into_pyarray(py))
    }

    /// Tooth tip (x, z), m.
    fn tip<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.plant(py)?.tip().to_vec().into_pyarray(py))
    }

    fn cylinder_lengths<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let lengths = self.plant(py)?.cylinder_lengths().py_result(py)?;
        Ok(lengths.to_vec().into_pyarray(py))
    }

    /// The applied desired rod lengths, m.
    fn command<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.plant(py)?.command().to_vec().into_pyarray(py))
    }

    /// (p_A, p_B) of boom, stick, bucket, Pa, as a (3, 2) array.
    fn pressures<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.plant(py)?.pressures();
        Ok(rows(py, &[[p[0], p[1]], [p[2], p[3]], [p[4], p[5]]]))
    }

    fn rod_forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.plant(py)?.rod_forces().to_vec().into_pyarray(py))
    }

    /// Soil force on the tooth tip (x, z), N.
    fn soil_force<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.plant(py)?.soil_force().to_vec().into_pyarray(py))
    }

    /// Kinetic plus potential energy of the arm, J.
    fn energy(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.plant(py)?.energy())
    }

    /// Tip (x, z) and bucket angle -> joint angles (elbow-down branch), checked against the limits.
    fn inverse_kinematics<'py>(
        &self,
        py: Python<'py>,
        x: f64,
        z: f64,
        phi: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self
            .plant(py)?
            .kinematics()
            .inverse([x, z], phi)
            .py_result(py)?;
        Ok(q.to_vec().into_pyarray(py))
    }

    /// Joint angles -> cylinder lengths.
    fn lengths_of(&self, py: Python<'_>, q: Vec<f64>) -> PyResult<Vec<f64>> {
        self.through_kinematics(py, &q, "q", Kinematics::cylinder_lengths)
    }

    /// Cylinder lengths -> joint angles.
    fn angles_of(&self, py: Python<'_>, lengths: Vec<f64>) -> PyResult<Vec<f64>> {
        self.through_kinematics(py, &lengths, "lengths", |k, l| {
            k.joint_angles_from_lengths(l)
        })
    }

    /// The arm as URDF text.
    fn to_urdf(&self, py: Python<'_>) -> PyResult<String> {
        Ok(self.plant(py)?.to_urdf())
    }
}

/// A reference trajectory as the tuple of its arrays `(t, q, qd, qdd)`: times (n,), angles, rates and
/// accelerations (n, 3).
#[derive(FromPyObject)]
pub(crate) struct ReferenceArrays<'py>(
    PyReadonlyArray1<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
);

/// What every closed-loop binding starts from: the validated configuration, the reference and the controller.
pub(crate) fn closed_loop(
    py: Python<'_>,
    config: &Bound<'_, PyConfig>,
    reference: ReferenceArrays<'_>,
    controller: &Bound<'_, PyDict>,
) -> PyResult<(Arc<Config>, Reference, ControllerSpec)> {
    let ReferenceArrays(t, q, qd, qdd) = reference;
    let reference = Reference::new(
        t.as_array().to_vec(),
        rows3(&q, "q")?,
        rows3(&qd, "qd")?,
        rows3(&qdd, "qdd")?,
    )
    .py_result(py)?;
    let spec = controller_spec(py, controller)?;
    Ok((Arc::clone(&config.get().inner), reference, spec))
}

/// One run's series as a dict of numpy arrays, one per entry of the runner's signal table (the buffers move into
/// numpy).
pub(crate) fn result_dict(py: Python<'_>, seed: u64, r: RunResult) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("seed", seed)?;
    d.set_item("dt", r.dt)?;
    d.set_item("substeps", r.substeps)?;
    let n = r.len();
    for (signal, values) in r.into_columns() {
        let array = values.into_pyarray(py);
        if signal.columns == 0 {
            d.set_item(signal.name, array)?;
        } else {
            d.set_item(signal.name, array.reshape([n, signal.columns])?)?;
        }
    }
    Ok(d)
}

/// The recorded signals of a closed-loop run, in order: (name, columns (0 = an (n,) series), documentation).
#[pyfunction]
fn signals() -> Vec<(&'static str, usize, &'static str)> {
    SIGNALS.iter().map(|s| (s.name, s.columns, s.doc)).collect()
}

/// Closed-loop runs over a reference (the tuple `(t, q, qd, qdd)`), one per seed, in parallel with the GIL
/// released. Returns one dict of numpy arrays per seed; a diverged run raises SimulationError (naming its seed,
/// time and state).
#[pyfunction]
#[pyo3(signature = (config, reference, controller, seeds, q0=None, passive=false))]
fn run_closed_loop<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyConfig>,
    reference: ReferenceArrays<'py>,
    controller: &Bound<'py, PyDict>,
    seeds: Vec<u64>,
    q0: Option<Vec<f64>>,
    passive: bool,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let (cfg, reference, spec) = closed_loop(py, config, reference, controller)?;
    let opts = RunOptions {
        seed: 0,
        q0: q0.map(|v| three(&v, "q0")).transpose()?,
        passive,
        ..Default::default()
    };
    let results = py.detach(|| core::run_batch(&cfg, &reference, &spec, &seeds, &opts));
    let mut out = Vec::with_capacity(results.len());
    for (seed, r) in seeds.iter().zip(results) {
        match r {
            Ok(r) => out.push(result_dict(py, *seed, r)?),
            Err(SimError::Diverged { t, state }) => {
                let error = SimError::Diverged {
                    t,
                    state: format!("seed {seed}: {state}"),
                };
                return Err(error.to_py_err(py));
            }
            Err(e) => return Err(e.to_py_err(py)),
        }
    }
    Ok(out)
}

/// Every point of the arm at joint angles q (rad), in the world frame (m): a dict of (x, z) pairs
/// (`o`, `a`, `l`, `tip`, `j`, `k`), `cylinder_pins` (3 x 2 pairs), `phi` (rad) and
/// `cylinder_lengths` (m).
#[pyfunction]
fn arm_pose<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyConfig>,
    q: Vec<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let kin = core::kinematics::Kinematics::from_config(&config.get().inner).py_result(py)?;
    let pose = kin.forward(&three(&q, "q")?).py_result(py)?;
    let point = |v: [f64; 2]| (v[0], v[1]);
    let d = PyDict::new(py);
    d.set_item("o", point(pose.o))?;
    d.set_item("a", point(pose.a))?;
    d.set_item("l", point(pose.l))?;
    d.set_item("tip", point(pose.tip))?;
    d.set_item("j", point(pose.j))?;
    d.set_item("k", point(pose.k))?;
    let pins: Vec<_> = pose
        .cylinder_pins
        .iter()
        .map(|[base, rod]| (point(*base), point(*rod)))
        .collect();
    d.set_item("cylinder_pins", pins)?;
    d.set_item("phi", pose.phi)?;
    d.set_item("cylinder_lengths", pose.cylinder_lengths.to_vec())?;
    Ok(d)
}

/// Along joint angles q (n, 3) in rad: tooth-tip positions (n, 2) and, if `lengths`, cylinder lengths (n, 3), m
/// (None otherwise: a path may pass where the tip is defined but a cylinder length is not asked for).
#[pyfunction]
#[pyo3(signature = (config, q, lengths=true))]
#[allow(clippy::type_complexity)]
fn path_points<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyConfig>,
    q: PyReadonlyArray2<'py, f64>,
    lengths: bool,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Option<Bound<'py, PyArray2<f64>>>)> {
    let kin = core::kinematics::Kinematics::from_config(&config.get().inner).py_result(py)?;
    let qs = rows3(&q, "q")?;
    let tips: Vec<[f64; 2]> = qs.iter().map(|qk| kin.tip(qk).0).collect();
    let lengths = if lengths {
        let l = qs
            .iter()
            .map(|qk| kin.cylinder_lengths(qk))
            .collect::<core::Result<Vec<[f64; 3]>>>()
            .py_result(py)?;
        Some(rows(py, &l))
    } else {
        None
    };
    Ok((rows(py, &tips), lengths))
}

/// The paper's levelling reference from a configuration, sampled every dt: (t, q, qd, qdd).
#[pyfunction]
#[allow(clippy::type_complexity)]
fn levelling_reference<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyConfig>,
    dt: f64,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
)> {
    let r = Reference::levelling(&config.get().inner, dt).py_result(py)?;
    Ok((
        r.t.clone().into_pyarray(py),
        rows(py, &r.q),
        rows(py, &r.qd),
        rows(py, &r.qdd),
    ))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Simulator>()?;
    m.add("MAX_STEPS", MAX_STEPS)?;
    m.add_function(wrap_pyfunction!(run_closed_loop, m)?)?;
    m.add_function(wrap_pyfunction!(signals, m)?)?;
    m.add_function(wrap_pyfunction!(levelling_reference, m)?)?;
    m.add_function(wrap_pyfunction!(arm_pose, m)?)?;
    m.add_function(wrap_pyfunction!(path_points, m)?)?;
    Ok(())
}
