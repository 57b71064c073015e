//! Python wrapper of `sasc_core::shared::SharedController`: `SafetyController`.

use numpy::PyArray1;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use sasc_core::shared::{ControllerConfig, SharedController, PRESETS};
use sasc_core::SafetyContext;

use crate::arrays::{action_arg, array2, state_arg, states_and_inputs};
use crate::error::{arg_err, IntoPyResult};
use crate::koopman::PyKoopmanModel;
use crate::scene::fill_context;
use crate::values;

/// The core controller of `preset` with `config`'s options laid over it
/// (converted through the core's serde schema, `sasc_core::options`).
fn build(
    model: &PyKoopmanModel,
    preset: &str,
    config: Option<&Bound<'_, PyDict>>,
) -> PyResult<SharedController> {
    let mut c = ControllerConfig::preset(preset).py()?;
    if let Some(cfg) = config {
        c = c.with_options(&values::to_map(cfg)?).py()?;
    }
    SharedController::from_config(model.inner.clone(), c).py()
}

/// SaSC: SAC on a Koopman model with the safety-only cost, allocated against
/// the operator by Sa-MDA.
///
/// Args:
///     model: a fitted KoopmanModel.
///     preset: "default" (sasc's defaults) or "paper" (the paper's method,
///         docs/control.md); ``config`` is laid over it.
///     **config: SAC (horizon, gamma, r, beta, max_duration, backtracks, omega,
///         nominal = "zero" | "hover" | "operator" | "stabilize", search_window,
///         dodge_retreat: bool, dodge_standoff and rescue_standoff in m), cost (w_theta, w_vx, w_vy,
///         w_omega, barrier_weight, order, obstacle_scale, ground_scale,
///         obstacle_speed_scale, ground_speed_scale, edge_scale, top_scale, body_radius,
///         ground_margin, min_clearance, hull: bool),
///         unsafe predicate (obstacle_distance, obstacle_clearance,
///         ground_distance, edge_distance, tilt, edge_tilt: number or None;
///         edge_tilt_distance in m; lookahead,
///         obstacle_lookahead in s or None for off; recover: s of the
///         applied action before the backup, or None; recover_horizon in s,
///         recover_margin in m, recover_feasible: bool, recover_tilt in rad
///         or None), on_disagree = "zero" | "autonomy" | "project",
///         on_unsafe = "autonomy" | "certified" and rescue_pulse: bool.
///         Names and defaults: ``SafetyController.options()``
///         (docs/control.md).
#[pyclass(name = "SafetyController", module = "sasc._sasc")]
pub struct PySafetyController {
    inner: SharedController,
    ctx: SafetyContext,
    model: PyKoopmanModel,
    preset: String,
}

impl PySafetyController {
    /// The core controller, for the fused stepping of `LanderCore.step_record`.
    pub(crate) fn inner_mut(&mut self) -> &mut SharedController {
        &mut self.inner
    }
}

#[pymethods]
impl PySafetyController {
    #[new]
    #[pyo3(signature = (model, preset = None, **config))]
    fn new(
        model: PyRef<'_, PyKoopmanModel>,
        preset: Option<&str>,
        config: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let model: PyKoopmanModel = (*model).clone();
        let preset = preset.unwrap_or(PRESETS[0]);
        let inner = build(&model, preset, config)?;
        Ok(PySafetyController {
            inner,
            ctx: SafetyContext {
                legs_crash: false,
                ground_y: 0.0,
                bounds: [0.0; 4],
                obstacles: Vec::with_capacity(16),
            },
            model,
            preset: preset.to_owned(),
        })
    }

    /// Names accepted by ``preset`` ("default", "paper").
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        PRESETS.to_vec()
    }

    /// The preset the options were laid over.
    #[getter]
    fn preset(&self) -> &str {
        &self.preset
    }

    /// Pickling: the model and every option (``config``), rebuilt by
    /// ``__setstate__``.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (PyKoopmanModel,), Bound<'py, PyDict>)> {
        let me = slf.borrow();
        let state = me.config(slf.py())?;
        state.set_item("preset", &me.preset)?;
        Ok((slf.get_type().into_any(), (me.model.clone(),), state))
    }

    /// Rebuilds the controller from ``__reduce__``'s state (preset and options).
    fn __setstate__(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let config = state.copy()?;
        let preset: String = match config.get_item("preset")? {
            Some(p) => p.extract()?,
            None => PRESETS[0].to_owned(),
        };
        config.del_item("preset").ok();
        self.inner = build(&self.model, &preset, Some(&config))?;
        self.preset = preset;
        Ok(())
    }

    /// The model this controller plans on.
    #[getter]
    fn model(&self) -> PyKoopmanModel {
        self.model.clone()
    }

    /// The full configuration (every option, defaults included).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        values::to_py_dict(py, &self.inner.controller_config().options().py()?)
    }

    /// Every option name with its value in ``preset`` (default "default"),
    /// in the core's order: the one list of the options.
    #[staticmethod]
    #[pyo3(signature = (preset = None))]
    fn options<'py>(py: Python<'py>, preset: Option<&str>) -> PyResult<Bound<'py, PyDict>> {
        let c = ControllerConfig::preset(preset.unwrap_or(PRESETS[0])).py()?;
        values::to_py_dict(py, &c.options().py()?)
    }

    /// One shared-control decision.
    ///
    /// Args:
    ///     state: physical state (6,).
    ///     context: dict with ground_y, bounds (4,), obstacles (k, 5).
    ///     u_h: operator action (2,).
    ///
    /// Returns:
    ///     dict(u, u_a: arrays (2,), mode: "accepted" | "blocked" | "replaced", reason: str).
    fn decide<'py>(
        &mut self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        context: &Bound<'py, PyAny>,
        u_h: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let x = state_arg(state, "state")?;
        let uh = action_arg(u_h, "u_h")?;
        fill_context(context, &mut self.ctx)?;
        let dcs = self.inner.decide(&x, &self.ctx, uh).py()?;
        let d = PyDict::new(py);
        d.set_item(intern!(py, "u"), PyArray1::from_slice(py, &dcs.u))?;
        d.set_item(intern!(py, "u_a"), PyArray1::from_slice(py, &dcs.u_a))?;
        d.set_item(intern!(py, "mode"), dcs.mode.as_str())?;
        d.set_item(intern!(py, "reason"), dcs.reason.as_str())?;
        Ok(d)
    }

    /// The autonomy alone (pi_sa-a).
    ///
    /// Returns:
    ///     u_a, array (2,).
    fn autonomy<'py>(
        &mut self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        context: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = state_arg(state, "state")?;
        fill_context(context, &mut self.ctx)?;
        let out = self.inner.autonomy(&x, &self.ctx).py()?;
        Ok(PyArray1::from_slice(py, &out.u_a))
    }

    /// Many decisions in one call (GIL released while deciding; rows spread
    /// over the cores, results as if decided one by one).
    ///
    /// Args:
    ///     states: (n, 6).
    ///     contexts: one context dict for all rows, or a list of n dicts.
    ///     u_h: (n, 2).
    ///     threads: at most this many threads (None: every core).
    ///
    /// Returns:
    ///     dict(u (n, 2), u_a (n, 2), mode (n,) int8 codes 0/1/2, reason list of str).
    #[pyo3(signature = (states, contexts, u_h, threads = None))]
    fn decide_batch<'py>(
        &mut self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
        contexts: &Bound<'py, PyAny>,
        u_h: &Bound<'py, PyAny>,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if threads == Some(0) {
            return Err(arg_err("threads", "an int >= 1 or None (every core)", "0"));
        }
        let (s, a, n) = states_and_inputs((states, "states"), (u_h, "u_h"), 0)?;
        let mut ctxs = Vec::new();
        if let Ok(list) = contexts.cast::<PyList>() {
            if list.len() != n {
                return Err(arg_err(
                    "contexts",
                    format!("one dict or a list of {n} dicts"),
                    format!("a list of {}", list.len()),
                ));
            }
            for item in list.iter() {
                let mut c = self.ctx.clone();
                fill_context(&item, &mut c)?;
                ctxs.push(c);
            }
        } else {
            let mut c = self.ctx.clone();
            fill_context(contexts, &mut c)?;
            ctxs.push(c);
        }
        let (sv, av) = (s.to_vec(), a.to_vec());
        let inner = &mut self.inner;
        let cores = std::thread::available_parallelism().map_or(1, |p| p.get());
        let threads = threads.unwrap_or(cores).min(cores);
        let res = py.detach(|| -> sasc_core::Result<_> {
            let ds = inner.decide_many(&sv, &ctxs, &av, threads)?;
            let mut u = Vec::with_capacity(2 * n);
            let mut ua = Vec::with_capacity(2 * n);
            let mut mode = Vec::with_capacity(n);
            let mut why = Vec::with_capacity(n);
            for d in &ds {
                u.extend_from_slice(&d.u);
                ua.extend_from_slice(&d.u_a);
                mode.push(d.mode.code() as i8);
                why.push(d.reason.as_str());
            }
            Ok((u, ua, mode, why))
        });
        let (u, ua, mode, why) = res.py()?;
        let d = PyDict::new(py);
        d.set_item("u", array2(py, n, 2, &u))?;
        d.set_item("u_a", array2(py, n, 2, &ua))?;
        d.set_item("mode", PyArray1::from_vec(py, mode))?;
        d.set_item("reason", why)?;
        Ok(d)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySafetyController>()?;
    Ok(())
}
