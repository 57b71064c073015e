//! The one map from `SascError` to Python exceptions.
//!
//! The exception classes are defined in Python (`sasc/errors.py`) so that the
//! argument errors can be both `SascError` and `ValueError` (multiple bases);
//! this file looks them up by name when an error crosses the boundary.

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sasc_core::SascError as CoreError;

fn class_name(err: &CoreError) -> &'static str {
    match err {
        CoreError::InvalidArgument { .. } => "InvalidArgumentError",
        CoreError::InvalidLayout(_) => "LayoutError",
        CoreError::Fit(_) => "FitError",
        CoreError::Format(_) => "ModelFormatError",
        CoreError::State(_) => "StateError",
    }
}

/// Converts a core error into the matching `sasc.errors` exception.
pub fn to_py(err: CoreError) -> PyErr {
    let msg = err.to_string();
    Python::attach(|py| {
        match py
            .import("sasc.errors")
            .and_then(|m| m.getattr(class_name(&err)))
        {
            Ok(cls) => match cls.call1((msg.clone(),)) {
                Ok(inst) => PyErr::from_value(inst),
                Err(e) => e,
            },
            // Only if the Python package is broken: still a clear message.
            Err(_) => PyRuntimeError::new_err(msg),
        }
    })
}

/// An `InvalidArgumentError` naming the argument, what it takes and what it got.
pub fn arg_err(name: &str, expected: impl Into<String>, got: impl Into<String>) -> PyErr {
    to_py(CoreError::arg(name, expected, got))
}

/// `?`-friendly conversion: `core_call().py()?`.
pub trait IntoPyResult<T> {
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for sasc_core::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

/// limits() -> dict[str, float]: the documented input limits of the core
/// (`sasc_core::limits`, docs/limits.md), by name.
#[pyfunction]
fn limits(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for (name, v) in sasc_core::limits::all() {
        d.set_item(name, v)?;
    }
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(limits, m)?)?;
    Ok(())
}
