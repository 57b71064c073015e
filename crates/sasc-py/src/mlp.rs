//! `sasc._sasc.MlpPolicy`: the Rust forward pass of a behaviour-cloned policy.

use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use sasc_core::mlp::{Head, Mlp};
use sasc_core::{ACTION_DIM, STATE_DIM};

use crate::arrays::{array2, read_f64, F64Array};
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

/// States `(n, 6)` as a flat row-major vector.
fn read_states(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let a = F64Array::new(obj, "states")?;
    a.expect_2d("states", STATE_DIM)?;
    Ok(a.to_vec())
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
        // An OSError naming the path: a file problem, not a sasc error.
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
        let s = read_f64(state, "state", &[STATE_DIM])?;
        let a = self.inner.act(&to_state(&s)).py()?;
        Ok(a.to_vec().into_pyarray(py))
    }

    /// Actions `(n, 2)` for states `(n, 6)`; runs without the GIL.
    fn act_batch<'py>(
        &self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat = read_states(states)?;
        let n = flat.len() / STATE_DIM;
        let out = py.detach(|| self.inner.act_batch(&flat)).py()?;
        Ok(array2(py, n, ACTION_DIM, &out))
    }

    /// Logits (pre-softmax) `(n_outputs,)` for a state `(6,)`, or
    /// `(n, n_outputs)` for states `(n, 6)`.
    fn logits<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Py<PyAny>> {
        let k = self.inner.n_outputs();
        let a = F64Array::new(states, "states")?;
        if a.shape.len() == 1 {
            a.expect_shape("state", &[STATE_DIM])?;
            let l = self.inner.logits(&to_state(&a.to_vec())).py()?;
            return Ok(l.into_pyarray(py).into_any().unbind());
        }
        let n = a.expect_2d("states", STATE_DIM)?;
        let flat = a.to_vec();
        let out = py.detach(|| self.inner.logits_batch(&flat)).py()?;
        Ok(array2(py, n, k, &out).into_any().unbind())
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

/// A checked-length slice as a state.
fn to_state(v: &[f64]) -> sasc_core::State {
    let mut s = [0.0; STATE_DIM];
    s.copy_from_slice(v);
    s
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<MlpPolicy>()
}
