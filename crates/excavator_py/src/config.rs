//! Bindings of the configuration: `excavator._core.Config`, a validated `excavator_sim::Config` that every
//! binding taking a configuration receives (parsed and validated once, in Rust), its conversions to and from
//! Python values, and the presets. Conversion and error mapping only.

use std::sync::Arc;

use excavator_sim::config::schema::{join, Key, Kind};
use excavator_sim::config::{self as core, Set, SCHEMA};
use excavator_sim::SimError;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::errors::{IntoPyResult, ToPyErr};

/// A validated configuration. Immutable: `replace` and `with_sets` return new ones.
#[pyclass(name = "Config", module = "excavator._core", frozen)]
pub struct PyConfig {
    pub inner: Arc<core::Config>,
}

impl PyConfig {
    fn new(inner: core::Config) -> Self {
        PyConfig {
            inner: Arc::new(inner),
        }
    }

    /// A configuration built in Rust (validated where it is used).
    pub(crate) fn wrap(inner: core::Config) -> Self {
        PyConfig::new(inner)
    }
}

fn parse_sets(sets: &[String]) -> Result<Vec<Set>, SimError> {
    sets.iter().map(|s| s.parse()).collect()
}

#[pymethods]
impl PyConfig {
    /// A shipped preset by name.
    #[staticmethod]
    fn preset(py: Python<'_>, name: &str) -> PyResult<Self> {
        core::Config::preset(name).map(PyConfig::new).py_result(py)
    }

    /// A preset name or a TOML file, then the assignments `sets` (`KEY=VALUE`), validated once.
    #[staticmethod]
    #[pyo3(signature = (name_or_path, sets=Vec::new()))]
    fn load(py: Python<'_>, name_or_path: &str, sets: Vec<String>) -> PyResult<Self> {
        parse_sets(&sets)
            .and_then(|sets| core::Config::load_with(name_or_path, &sets))
            .map(PyConfig::new)
            .py_result(py)
    }

    /// A TOML document (a `base` it names that is a path is relative to the working directory).
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: &str) -> PyResult<Self> {
        core::Config::from_toml_str(text)
            .map(PyConfig::new)
            .py_result(py)
    }

    /// This configuration with the assignments `sets` (`KEY=VALUE`) applied.
    fn with_sets(&self, py: Python<'_>, sets: Vec<String>) -> PyResult<Self> {
        parse_sets(&sets)
            .and_then(|sets| self.inner.with_sets(&sets))
            .map(PyConfig::new)
            .py_result(py)
    }

    /// This configuration with `overrides` (a dict of plain Python values) merged in. A value that TOML cannot
    /// hold raises TypeError naming its key.
    fn replace(&self, py: Python<'_>, overrides: &Bound<'_, PyAny>) -> PyResult<Self> {
        let Ok(dict) = overrides.cast::<PyDict>() else {
            return Err(PyTypeError::new_err(format!(
                "overrides must be a dict of configuration keys, got {}",
                type_name(overrides)
            )));
        };
        let table = table_from_py(dict, "")?;
        self.inner
            .with_overrides(table)
            .map(PyConfig::new)
            .py_result(py)
    }

    /// The canonical TOML text.
    fn to_toml(&self, py: Python<'_>) -> PyResult<String> {
        self.inner.to_toml_string().py_result(py)
    }

    /// TOML with every key's documentation, unit and allowed values as comments.
    fn annotated_toml(&self, py: Python<'_>) -> PyResult<String> {
        self.inner.to_annotated_toml().py_result(py)
    }

    /// The configuration as nested dicts, keys in the order of the schema (the order of the preset files).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let table = self.inner.to_table().py_result(py)?;
        table_to_py(py, SCHEMA, &table)
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyConfig>()
            .is_ok_and(|o| *o.get().inner == *self.inner)
    }
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "an unknown type".into())
}

fn table_from_py(dict: &Bound<'_, PyDict>, prefix: &str) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for (k, v) in dict.iter() {
        let Ok(name) = k.cast::<PyString>() else {
            return Err(PyTypeError::new_err(format!(
                "configuration keys are strings; `{prefix}` has the key {} ({})",
                k.repr()?,
                type_name(&k)
            )));
        };
        let name = name.to_str()?.to_string();
        let key = join(prefix, &name);
        table.insert(name, value_from_py(&v, &key)?);
    }
    Ok(table)
}

/// A plain Python value as TOML; `key` names it in the error.
fn value_from_py(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if v.cast::<PyInt>().is_ok() {
        return match v.extract::<i64>() {
            Ok(i) => Ok(toml::Value::Integer(i)),
            Err(_) => Err(SimError::Config {
                key: key.to_string(),
                message: format!("integer {} does not fit in 64 bits", v.repr()?),
            }
            .to_py_err(v.py())),
        };
    }
    if let Ok(f) = v.cast::<PyFloat>() {
        return Ok(toml::Value::Float(f.value()));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_string()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return table_from_py(d, key).map(toml::Value::Table);
    }
    let items: Option<Vec<Bound<'_, PyAny>>> = if let Ok(l) = v.cast::<PyList>() {
        Some(l.iter().collect())
    } else if let Ok(t) = v.cast::<PyTuple>() {
        Some(t.iter().collect())
    } else {
        None
    };
    match items {
        Some(items) => items
            .iter()
            .enumerate()
            .map(|(i, item)| value_from_py(item, &format!("{key}[{i}]")))
            .collect::<PyResult<Vec<_>>>()
            .map(toml::Value::Array),
        None => Err(PyTypeError::new_err(format!(
            "configuration value at `{key}` must be a number, string, boolean, list or dict, got {}",
            type_name(v)
        ))),
    }
}

fn table_to_py<'py>(
    py: Python<'py>,
    keys: &[Key],
    table: &toml::Table,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    // Schema order first; a key the schema lacks cannot pass validation, but would still be shown.
    for key in keys {
        if let Some(v) = table.get(key.name) {
            let sub = match key.kind {
                Kind::Table(sub) => sub,
                _ => &[],
            };
            d.set_item(key.name, value_to_py(py, sub, v)?)?;
        }
    }
    for (name, v) in table {
        if !d.contains(name)? {
            d.set_item(name, value_to_py(py, &[], v)?)?;
        }
    }
    Ok(d)
}

fn value_to_py<'py>(py: Python<'py>, keys: &[Key], v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(value_to_py(py, &[], item)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(t) => table_to_py(py, keys, t)?.into_any(),
    })
}

/// The names of the shipped presets.
#[pyfunction]
fn preset_names() -> Vec<String> {
    core::PRESET_NAMES.iter().map(|s| s.to_string()).collect()
}

/// The shipped preset's TOML text as written (with its comments).
#[pyfunction]
fn preset_text(py: Python<'_>, name: &str) -> PyResult<String> {
    core::preset_text(name).map(str::to_string).py_result(py)
}

/// The reference of every configuration key (Markdown; the content of docs/configuration.md).
#[pyfunction]
fn config_reference() -> String {
    core::reference_markdown()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyConfig>()?;
    m.add_function(wrap_pyfunction!(preset_names, m)?)?;
    m.add_function(wrap_pyfunction!(preset_text, m)?)?;
    m.add_function(wrap_pyfunction!(config_reference, m)?)?;
    Ok(())
}
