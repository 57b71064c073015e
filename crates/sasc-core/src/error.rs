//! The one error type of sasc-core. The binding maps each variant to a Python
//! exception (see `crates/sasc-py/src/error.rs`); nothing here panics on bad input.

use thiserror::Error;

/// Everything that can go wrong in sasc-core.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SascError {
    /// An argument had the wrong shape, was not finite, or was out of range.
    #[error("invalid argument `{name}`: expected {expected}, got {got}")]
    InvalidArgument {
        name: String,
        expected: String,
        got: String,
    },
    /// A layout (world, obstacles, start region, finish line) is inconsistent.
    #[error("invalid layout: {0}")]
    InvalidLayout(String),
    /// A model could not be fitted (no data, rank deficient, non-finite result).
    #[error("model fit failed: {0}")]
    Fit(String),
    /// A saved model or weight file could not be parsed.
    #[error("bad model file: {0}")]
    Format(String),
    /// An operation was called in the wrong state (e.g. step before reset).
    #[error("invalid state: {0}")]
    State(String),
}

impl SascError {
    /// Shorthand for [`SascError::InvalidArgument`].
    pub fn arg(name: &str, expected: impl Into<String>, got: impl Into<String>) -> Self {
        SascError::InvalidArgument {
            name: name.to_string(),
            expected: expected.into(),
            got: got.into(),
        }
    }
}

/// Result alias used across the crate.
pub type Result<T> = std::result::Result<T, SascError>;

/// Checks that every value is finite; names the argument otherwise.
pub fn ensure_finite(name: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(SascError::arg(
            name,
            "finite values",
            format!("{:?} at index {i}", values[i]),
        )),
    }
}
