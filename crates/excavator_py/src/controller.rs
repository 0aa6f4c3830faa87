//! The controller of a closed-loop run from its Python description (a dict with `kind` and the kind's gains,
//! models or matrices, as `excavator.sim`'s constructors build it) to the runner's `ControllerSpec`. Conversion
//! only: a missing or malformed entry is a `ValueError` naming it; the PID's defaults are the core's.

use excavator_sim::config::JointModel;
use excavator_sim::controller::{ControllerSpec, LqgKind, PidGains, PID_DEFAULTS};
use lqg_core::lqg::{ContinuousLqg, DiscreteLqg};
use nalgebra::DMatrix;
use numpy::PyReadonlyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{joint_models, matrix, three};
use crate::errors::ToPyErr;

fn models_of(d: &Bound<'_, PyDict>) -> PyResult<Option<[JointModel; 3]>> {
    let Some(v) = d.get_item("models")? else {
        return Ok(None);
    };
    if v.is_none() {
        return Ok(None);
    }
    let m: Vec<(f64, f64, f64)> = v.extract()?;
    joint_models(&m, "controller 'models'").map(Some)
}

fn item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("controller needs '{key}'")))
}

fn get3(d: &Bound<'_, PyDict>, key: &str, default: [f64; 3]) -> PyResult<[f64; 3]> {
    match d.get_item(key)? {
        Some(v) => {
            let x: Vec<f64> = v.extract()?;
            three(&x, key)
        }
        None => Ok(default),
    }
}

/// The matrices `keys` of a controller description, in order.
fn matrices<const N: usize>(d: &Bound<'_, PyDict>, keys: [&str; N]) -> PyResult<[DMatrix<f64>; N]> {
    let mut out: [DMatrix<f64>; N] = std::array::from_fn(|_| DMatrix::zeros(0, 0));
    for (slot, key) in out.iter_mut().zip(keys) {
        let v = d
            .get_item(key)?
            .ok_or_else(|| PyValueError::new_err(format!("controller needs matrix '{key}'")))?;
        let a: PyReadonlyArray2<'_, f64> = v.extract()?;
        *slot = matrix(&a);
    }
    Ok(out)
}

/// Controller description: a dict with "kind" in feedforward | pid | paper_lqg | continuous_lqg | discrete_lqg.
pub(crate) fn controller_spec(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<ControllerSpec> {
    let kind: String = item(d, "kind")?.extract()?;
    let period: f64 = item(d, "period")?.extract()?;
    let lqg = |e: lqg_core::LqgError| e.to_py_err(py);
    Ok(match kind.as_str() {
        "feedforward" => ControllerSpec::Feedforward {
            period,
            models: models_of(d)?,
        },
        "pid" => ControllerSpec::Pid {
            gains: PidGains {
                period,
                kp: get3(d, "kp", PID_DEFAULTS.kp)?,
                ki: get3(d, "ki", PID_DEFAULTS.ki)?,
                kd: get3(d, "kd", PID_DEFAULTS.kd)?,
                tau_d: d
                    .get_item("tau_d")?
                    .map(|v| v.extract())
                    .transpose()?
                    .unwrap_or(PID_DEFAULTS.tau_d),
            },
            models: models_of(d)?,
        },
        "paper_lqg" => ControllerSpec::PaperLqg {
            discrete: item(d, "discrete")?.extract()?,
            period,
        },
        "continuous_lqg" => {
            let [a, b, c, k, l] = matrices(d, ["a", "b", "c", "k", "l"])?;
            let controller = ContinuousLqg::new(&a, &b, &c, &k, &l, period).map_err(lqg)?;
            ControllerSpec::Lqg(LqgKind::Continuous(controller))
        }
        "discrete_lqg" => {
            let [ad, bd, c, k, m] = matrices(d, ["ad", "bd", "c", "k", "m"])?;
            let controller = DiscreteLqg::new(&ad, &bd, &c, &k, &m, period).map_err(lqg)?;
            ControllerSpec::Lqg(LqgKind::Discrete(controller))
        }
        "lqi" => {
            let models = models_of(d)?
                .ok_or_else(|| PyValueError::new_err("controller 'lqi' needs 'models'"))?;
            let tau: Vec<f64> = item(d, "tau")?.extract()?;
            let sensor_delay: Option<f64> = match d.get_item("sensor_delay")? {
                Some(v) if !v.is_none() => Some(v.extract()?),
                _ => None,
            };
            ControllerSpec::Lqi {
                period,
                models,
                tau: three(&tau, "tau")?,
                sensor_delay,
            }
        }
        other => {
            return Err(PyValueError::new_err(format!(
                "unknown controller kind '{other}'; allowed: feedforward, pid, paper_lqg, continuous_lqg, discrete_lqg, lqi"
            )))
        }
    })
}
