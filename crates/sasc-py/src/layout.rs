//! Layout functions: presets and validation of user JSON.

use pyo3::prelude::*;
use sasc_core::layout::Layout;

use crate::error::IntoPyResult;

/// preset_layout(name: str) -> str
///
/// JSON of a preset layout: "open", "moving" or "passage".
#[pyfunction]
fn preset_layout(name: &str) -> PyResult<String> {
    Ok(Layout::preset(name).py()?.to_json())
}

/// validate_layout(json: str) -> None
///
/// Parses and validates a layout JSON; raises `sasc.errors.LayoutError`
/// (a `ValueError`) saying what is wrong.
#[pyfunction]
fn validate_layout(json: &str) -> PyResult<()> {
    Layout::from_json(json).py()?;
    Ok(())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(preset_layout, m)?)?;
    m.add_function(wrap_pyfunction!(validate_layout, m)?)?;
    Ok(())
}
