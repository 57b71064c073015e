//! The `sasc._sasc` extension module. This file only registers; each wrapped
//! core type lives in the file named after its core room.

use pyo3::prelude::*;

mod arrays;
mod env;
mod error;
mod koopman;
mod layout;
mod mlp;
mod sac;
mod scene;
mod shared;
mod values;

#[pymodule]
fn _sasc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    error::register(m)?;
    layout::register(m)?;
    env::register(m)?;
    koopman::register(m)?;
    sac::register(m)?;
    shared::register(m)?;
    mlp::register(m)?;
    Ok(())
}
