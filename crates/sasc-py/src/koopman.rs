//! Python wrappers of `sasc_core::koopman`: `Edmd` and `KoopmanModel`.

use std::sync::Arc;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use sasc_core::koopman::{basis_by_name, Edmd, KoopmanModel, ModelInput};
use sasc_core::{SascError, State};

use crate::arrays::{action_arg, array2, state_arg, states_and_inputs, F64Array};
use crate::error::{arg_err, IntoPyResult};

/// Two arrays returned together (A, B).
type Pair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Streaming EDMD fitter: add whole trajectories, then `fit`.
///
/// Args:
///     dt: sampling period of the data (s).
///     basis: observables; only ``"paper"`` (25 terms) is built in.
///     input: ``"action"`` (commanded actions) or ``"engine"`` (applied engine commands).
#[pyclass(name = "Edmd", module = "sasc._sasc")]
pub struct PyEdmd {
    inner: Edmd,
}

#[pymethods]
impl PyEdmd {
    #[new]
    #[pyo3(signature = (dt, basis = "paper", input = "action"))]
    fn new(dt: f64, basis: &str, input: &str) -> PyResult<Self> {
        let b = basis_by_name(basis)
            .ok_or_else(|| SascError::arg("basis", "\"paper\"", format!("{basis:?}")))
            .py()?;
        let input = ModelInput::parse(input).py()?;
        Ok(PyEdmd {
            inner: Edmd::new(b, dt, input).py()?,
        })
    }

    /// Adds one trajectory (no transition crosses trajectories).
    ///
    /// Args:
    ///     states: array (T+1, 6) of physical states.
    ///     actions: array (T, 2) of inputs (actions or engine commands).
    fn add_trajectory(
        &mut self,
        py: Python<'_>,
        states: &Bound<'_, PyAny>,
        actions: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let (s, a, _) = states_and_inputs((states, "states"), (actions, "actions"), 1)?;
        let inner = &mut self.inner;
        s.with_slice(|sv| a.with_slice(|av| py.detach(|| inner.add_trajectory(sv, av))))
            .py()
    }

    /// Number of transitions accumulated.
    #[getter]
    fn n_samples(&self) -> usize {
        self.inner.n_samples()
    }

    /// Number of trajectories accumulated.
    #[getter]
    fn n_trajectories(&self) -> usize {
        self.inner.n_trajectories()
    }

    /// Least-squares fit (GIL released).
    ///
    /// Args:
    ///     ridge: Tikhonov term added to the normalised Gram matrix (0: plain
    ///         least squares; rank-deficient data then raise FitError).
    ///
    /// Returns:
    ///     KoopmanModel.
    #[pyo3(signature = (ridge = 0.0))]
    fn fit(&self, py: Python<'_>, ridge: f64) -> PyResult<PyKoopmanModel> {
        let e = &self.inner;
        let m = py.detach(|| e.fit(ridge)).py()?;
        Ok(PyKoopmanModel { inner: Arc::new(m) })
    }

    /// Sparse fit by sequentially thresholded least squares.
    ///
    /// Args:
    ///     threshold: a term is dropped from a state row when its RMS
    ///         contribution to that state's rate falls below this (units/s).
    ///     ridge: as in ``fit``.
    ///     iterations: maximum thresholding rounds.
    ///
    /// Returns:
    ///     (KoopmanModel, report) with report = {"terms": [...], "kept": {state: [terms]}}.
    #[pyo3(signature = (threshold, ridge = 0.0, iterations = 10))]
    fn fit_sparse<'py>(
        &self,
        py: Python<'py>,
        threshold: f64,
        ridge: f64,
        iterations: usize,
    ) -> PyResult<(PyKoopmanModel, Bound<'py, PyDict>)> {
        let e = &self.inner;
        let (m, rep) = py
            .detach(|| e.fit_sparse(ridge, threshold, iterations))
            .py()?;
        let d = PyDict::new(py);
        d.set_item("terms", PyList::new(py, &rep.terms)?)?;
        let kept = PyDict::new(py);
        for (i, name) in ["x", "y", "theta", "vx", "vy", "omega"].iter().enumerate() {
            let terms: Vec<&str> = rep
                .terms
                .iter()
                .zip(&rep.kept[i])
                .filter(|(_, k)| **k)
                .map(|(t, _)| t.as_str())
                .collect();
            kept.set_item(name, terms)?;
        }
        d.set_item("kept", kept)?;
        Ok((PyKoopmanModel { inner: Arc::new(m) }, d))
    }
}

/// A fitted model x' = x + W psi(x, u) (see docs/control.md).
#[pyclass(name = "KoopmanModel", module = "sasc._sasc", frozen)]
#[derive(Clone)]
pub struct PyKoopmanModel {
    pub inner: Arc<KoopmanModel>,
}

#[pymethods]
impl PyKoopmanModel {
    /// Sampling period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }

    /// ``"action"`` or ``"engine"``: what the model's input is.
    #[getter]
    fn input(&self) -> &'static str {
        self.inner.input().as_str()
    }

    /// Basis name.
    #[getter]
    fn basis(&self) -> String {
        self.inner.basis().name().to_string()
    }

    /// Names of the basis terms.
    #[getter]
    fn term_names(&self) -> Vec<String> {
        self.inner.basis().term_names()
    }

    /// Number of transitions the model was fitted on.
    #[getter]
    fn n_samples(&self) -> usize {
        self.inner.meta().n_samples
    }

    /// Coefficients W, array (6, dim): x' = x + W psi(x, u).
    #[getter]
    fn coefficients<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let d = self.inner.basis().dim();
        array2(py, 6, d, self.inner.coefficients())
    }

    /// One-step prediction.
    ///
    /// Args:
    ///     state: (6,) or (n, 6).
    ///     u: (2,) or (n, 2).
    ///
    /// Returns:
    ///     next state(s), same leading shape.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if F64Array::new(state, "state")?.shape.len() == 1 {
            let x = state_arg(state, "state")?;
            let uu = action_arg(u, "u")?;
            let n = self.inner.predict(&x, &uu);
            return Ok(PyArray1::from_vec(py, n.to_vec()).into_any());
        }
        let (s, a, n) = states_and_inputs((state, "state"), (u, "u"), 0)?;
        let (sv, av) = (s.to_vec(), a.to_vec());
        sasc_core::error::ensure_finite("state", &sv).py()?;
        sasc_core::error::ensure_finite("u", &av).py()?;
        let model = &self.inner;
        let out = py.detach(|| {
            let mut ws = model.workspace();
            let mut out = Vec::with_capacity(n * 6);
            for i in 0..n {
                let x: State = sv[i * 6..i * 6 + 6].try_into().expect("6");
                out.extend_from_slice(&model.step_ws(&x, &[av[2 * i], av[2 * i + 1]], &mut ws));
            }
            out
        });
        Ok(array2(py, n, 6, &out).into_any())
    }

    /// Open-loop rollout.
    ///
    /// Args:
    ///     state: initial state (6,).
    ///     actions: inputs (T, 2).
    ///
    /// Returns:
    ///     states (T+1, 6).
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = state_arg(state, "state")?;
        let a = F64Array::new(actions, "actions")?;
        let t = a.expect_2d("actions", 2)?;
        let av = a.to_vec();
        sasc_core::error::ensure_finite("actions", &av).py()?;
        let us: Vec<[f64; 2]> = av.chunks(2).map(|c| [c[0], c[1]]).collect();
        let xs = self.inner.rollout(&x, &us);
        Ok(array2(py, t + 1, 6, &xs.concat()))
    }

    /// Jacobians of F at (state, u).
    ///
    /// Returns:
    ///     (A (6, 6) = dF/dx, B (6, 2) = dF/du).
    fn jacobians<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Pair<'py>> {
        let x = state_arg(state, "state")?;
        let uu = action_arg(u, "u")?;
        let (a, b) = self.inner.jacobians(&x, &uu);
        Ok((array2(py, 6, 6, &a.concat()), array2(py, 6, 2, &b.concat())))
    }

    /// Open-loop prediction RMSE per state dimension.
    ///
    /// Args:
    ///     trajectories: list of (states (T+1, 6), inputs (T, 2)).
    ///     steps: prediction horizon in model steps.
    ///
    /// Returns:
    ///     array (6,) of RMSE for x, y, theta, vx, vy, omega.
    fn prediction_error<'py>(
        &self,
        py: Python<'py>,
        trajectories: &Bound<'py, PyAny>,
        steps: usize,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut owned = Vec::new();
        for (k, item) in trajectories.try_iter()?.enumerate() {
            let item = item?;
            let (s, a): (Bound<PyAny>, Bound<PyAny>) = item.extract().map_err(|_| {
                arg_err(
                    "trajectories",
                    "a list of (states, actions) pairs",
                    format!("item {k}"),
                )
            })?;
            let s = F64Array::new(&s, "states")?;
            let a = F64Array::new(&a, "actions")?;
            s.expect_2d("states", 6)?;
            a.expect_2d("actions", 2)?;
            owned.push((s.to_vec(), a.to_vec()));
        }
        let refs: Vec<(&[f64], &[f64])> = owned
            .iter()
            .map(|(s, a)| (s.as_slice(), a.as_slice()))
            .collect();
        let model = &self.inner;
        let (rmse, _) = py.detach(|| model.prediction_rmse(&refs, steps)).py()?;
        Ok(PyArray1::from_vec(py, rmse.to_vec()))
    }

    /// The model as JSON text (format documented in docs/control.md).
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// Parses JSON text written by ``to_json``/``save``.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        Ok(PyKoopmanModel {
            inner: Arc::new(KoopmanModel::from_json(text).py()?),
        })
    }

    /// Pickling (and ``copy.deepcopy``) through the JSON text: floats
    /// round-trip bit-exactly.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = slf.get_type().getattr("from_json")?;
        Ok((from_json, (slf.get().inner.to_json(),)))
    }

    /// Writes the model to ``path`` as JSON (atomically).
    fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, self.inner.to_json())?;
        std::fs::rename(&tmp, &path)?;
        Ok(())
    }

    /// Reads a model saved with ``save``.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path)?;
        Self::from_json(&text)
    }

    fn __repr__(&self) -> String {
        let m = self.inner.meta();
        format!(
            "KoopmanModel(basis={:?}, input={:?}, dt={}, n_samples={}, ridge={})",
            self.inner.basis().name(),
            m.input.as_str(),
            self.inner.dt(),
            m.n_samples,
            m.ridge
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEdmd>()?;
    m.add_class::<PyKoopmanModel>()?;
    Ok(())
}
