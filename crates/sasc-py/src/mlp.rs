//! `sasc._sasc.MlpPolicy`: the Rust forward pass of a behaviour-cloned policy.

use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use sasc_core::mlp::{Head, Mlp};
use sasc_core::{State, ACTION_DIM, STATE_DIM};

use crate::error::IntoPyResult;

/// A learnt policy pi_il evaluated in Rust (dense layers + ReLU + argmax per head).
///
/// Load it from a `sasc-mlp` JSON export (`sasc.imitation.export.export_mlp`).
/// `act` maps one 6-D state to the discretised action `(2,)`; `act_batch` maps
/// `(n, 6)` states to `(n, 2)` actions with the GIL released.
#[pyclass(module = "sasc._sasc", frozen)]
pub struct MlpPolicy {
    inner: Mlp,
    /// The export it was parsed from (its pickled form).
    json: String,
}

/// One state as `[f64; 6]`, from a float64 array or any sequence of numbers.
fn extract_state(obj: &Bound<'_, PyAny>) -> PyResult<State> {
    let values: Vec<f64> = match obj.extract::<PyReadonlyArray1<f64>>() {
        Ok(a) => a.as_array().to_vec(),
        Err(_) => obj.extract::<Vec<f64>>().map_err(|_| {
            PyValueError::new_err("state: expected a sequence of 6 numbers (shape (6,))")
        })?,
    };
    values.as_slice().try_into().map_err(|_| {
        PyValueError::new_err(format!(
            "state: expected shape ({STATE_DIM},), got {} values",
            values.len()
        ))
    })
}

/// States `(n, 6)` as a flat row-major vector.
fn extract_states(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let arr: PyReadonlyArray2<f64> = match obj.extract() {
        Ok(a) => a,
        Err(_) => {
            // Lists, float32 arrays, ...: let numpy convert, then check the shape.
            let np = obj.py().import("numpy")?;
            let conv = np
                .call_method1("asarray", (obj, "float64"))
                .map_err(|_| PyValueError::new_err("states: expected an array of numbers"))?;
            conv.extract().map_err(|_| {
                PyValueError::new_err(format!("states: expected shape (n, {STATE_DIM})"))
            })?
        }
    };
    let shape = arr.shape();
    if shape[1] != STATE_DIM {
        return Err(PyValueError::new_err(format!(
            "states: expected shape (n, {STATE_DIM}), got ({}, {})",
            shape[0], shape[1]
        )));
    }
    Ok(match arr.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => arr.as_array().iter().copied().collect(),
    })
}

#[pymethods]
impl MlpPolicy {
    /// Parses a `sasc-mlp` JSON export.
    ///
    /// Args:
    ///     text: the JSON text of the export.
    ///
    /// Raises:
    ///     ModelFormatError: the text is not a valid export.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        Ok(MlpPolicy {
            inner: Mlp::from_json(text).py()?,
            json: text.to_owned(),
        })
    }

    /// Pickling (and ``copy.deepcopy``) through the export's JSON text.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = slf.get_type().getattr("from_json")?;
        Ok((from_json, (slf.get().json.clone(),)))
    }

    /// Loads a `sasc-mlp` JSON export from a file.
    ///
    /// Args:
    ///     path: path of the `.mlp.json` file.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display()))
        })?;
        Self::from_json(&text)
    }

    /// The discretised action `(2,)` = [main, side] for one state `(6,)`.
    fn act<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = extract_state(state)?;
        let a = self.inner.act(&s).py()?;
        Ok(a.to_vec().into_pyarray(py))
    }

    /// Actions `(n, 2)` for states `(n, 6)`; runs without the GIL.
    fn act_batch<'py>(
        &self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat = extract_states(states)?;
        let n = flat.len() / STATE_DIM;
        let out = py.detach(|| self.inner.act_batch(&flat)).py()?;
        let arr = Array2::from_shape_vec((n, ACTION_DIM), out).expect("act_batch gives (n, 2)");
        Ok(arr.into_pyarray(py))
    }

    /// Logits (pre-softmax) `(n_outputs,)` for a state `(6,)`, or
    /// `(n, n_outputs)` for states `(n, 6)`.
    fn logits<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Py<PyAny>> {
        let k = self.inner.n_outputs();
        if let Ok(s) = extract_state(states) {
            let l = self.inner.logits(&s).py()?;
            return Ok(l.into_pyarray(py).into_any().unbind());
        }
        let flat = extract_states(states)?;
        let n = flat.len() / STATE_DIM;
        let out = py.detach(|| self.inner.logits_batch(&flat)).py()?;
        let arr = Array2::from_shape_vec((n, k), out).expect("logits_batch gives (n, k)");
        Ok(arr.into_pyarray(py).into_any().unbind())
    }

    /// Number of logits per state (10 for two 5-way heads, 25 for a joint head).
    #[getter]
    fn n_outputs(&self) -> usize {
        self.inner.n_outputs()
    }

    /// The discrete values of each action axis.
    #[getter]
    fn values(&self) -> Vec<f64> {
        self.inner.values().to_vec()
    }

    /// "factored" (one head per axis) or "joint" (one head over pairs).
    #[getter]
    fn head(&self) -> &'static str {
        match self.inner.head() {
            Head::Factored => "factored",
            Head::Joint => "joint",
        }
    }

    /// Layer widths, input first, e.g. `[6, 32, 64, 64, 10]`.
    #[getter]
    fn widths(&self) -> Vec<usize> {
        self.inner.widths()
    }

    fn __repr__(&self) -> String {
        format!(
            "MlpPolicy(widths={:?}, head={:?})",
            self.inner.widths(),
            self.head()
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<MlpPolicy>()
}
