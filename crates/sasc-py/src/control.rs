//! Python wrapper of `sasc_core::shared::SharedController`: `SafetyController`.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use sasc_core::allocator::OnDisagree;
use sasc_core::sac::Nominal;
use sasc_core::shared::{ControllerConfig, SharedController, PRESETS};
use sasc_core::{Circle, SafetyContext, SascError};

use crate::error::{to_py, IntoPyResult};
use crate::koopman::{action_arg, state_arg, F64Array, PyKoopmanModel};

const KEYS: &[&str] = &[
    "horizon",
    "gamma",
    "r",
    "beta",
    "max_duration",
    "backtracks",
    "omega",
    "nominal",
    "search_window",
    "w_theta",
    "w_vx",
    "w_vy",
    "w_omega",
    "barrier_weight",
    "order",
    "obstacle_scale",
    "obstacle_speed_scale",
    "ground_scale",
    "ground_speed_scale",
    "edge_scale",
    "body_radius",
    "ground_margin",
    "min_clearance",
    "hull",
    "obstacle_distance",
    "obstacle_clearance",
    "ground_distance",
    "edge_distance",
    "tilt",
    "edge_tilt",
    "edge_tilt_distance",
    "lookahead",
    "obstacle_lookahead",
    "recover",
    "recover_horizon",
    "recover_margin",
    "on_disagree",
];

fn bad(name: &str, expected: &str, got: String) -> PyErr {
    to_py(SascError::arg(name, expected, got))
}

fn opt_f64(v: &Bound<'_, PyAny>, k: &str) -> PyResult<Option<f64>> {
    if v.is_none() {
        Ok(None)
    } else {
        Ok(Some(
            v.extract()
                .map_err(|_| bad(k, "a number or None", v.to_string()))?,
        ))
    }
}

/// Fills `ctx` from the env's ``info["safety_context"]`` dict, reusing its
/// obstacle buffer.
pub fn fill_context<'py>(d: &Bound<'py, PyAny>, ctx: &mut SafetyContext) -> PyResult<()> {
    let d = d.cast::<PyDict>().map_err(|_| {
        bad(
            "context",
            "a dict with ground_y, bounds, obstacles",
            d.get_type().to_string(),
        )
    })?;
    // Interned keys: a fresh Python string per lookup (decode + hash) was a
    // tenth of a Python decide() call.
    let py = d.py();
    let get = |k: &Bound<'py, PyString>| -> PyResult<Bound<'py, PyAny>> {
        d.get_item(k)?.ok_or_else(|| {
            bad(
                "context",
                "keys ground_y, bounds, obstacles",
                format!("missing {:?}", k.to_string()),
            )
        })
    };
    let g = get(intern!(py, "ground_y"))?;
    ctx.ground_y = g.extract().map_err(|_| {
        bad(
            "context.ground_y",
            "a number",
            g.repr().map_or_else(|_| "?".into(), |r| r.to_string()),
        )
    })?;
    let b = F64Array::new(&get(intern!(py, "bounds"))?, "context.bounds")?;
    b.expect_1d("context.bounds", 4)?;
    let bv = b.to_vec();
    ctx.bounds = [bv[0], bv[1], bv[2], bv[3]];
    ctx.obstacles.clear();
    let obs = get(intern!(py, "obstacles"))?;
    if !obs.is_none() {
        let o = F64Array::new(&obs, "context.obstacles")?;
        if !(o.shape.len() == 2 && o.shape[1] == 5
            || o.shape.len() == 2 && o.shape[0] == 0
            || o.shape == [0])
        {
            return Err(bad(
                "context.obstacles",
                "an array of shape (k, 5): cx, cy, r, vx, vy",
                format!("shape {:?}", o.shape),
            ));
        }
        o.with_slice(|v| {
            for c in v.chunks_exact(5) {
                ctx.obstacles.push(Circle {
                    center: [c[0], c[1]],
                    radius: c[2],
                    velocity: [c[3], c[4]],
                });
            }
        });
    }
    // Optional: whether a leg's contact is a crash (default False).
    ctx.legs_crash = match d.get_item(intern!(py, "legs_crash"))? {
        None => false,
        Some(v) if v.is_none() => false,
        Some(v) => v.extract::<bool>().map_err(|_| {
            bad(
                "context.legs_crash",
                "a bool",
                v.repr().map_or_else(|_| "?".into(), |r| r.to_string()),
            )
        })?,
    };
    let mut all = vec![ctx.ground_y];
    all.extend_from_slice(&ctx.bounds);
    sasc_core::error::ensure_finite("context", &all).py()?;
    for c in &ctx.obstacles {
        sasc_core::error::ensure_finite(
            "context.obstacles",
            &[
                c.center[0],
                c.center[1],
                c.radius,
                c.velocity[0],
                c.velocity[1],
            ],
        )
        .py()?;
    }
    Ok(())
}

/// The core controller of `preset` with `config`'s options laid over it.
fn build(
    model: &PyKoopmanModel,
    preset: &str,
    config: Option<&Bound<'_, PyDict>>,
) -> PyResult<SharedController> {
    let mut c = ControllerConfig::preset(preset).py()?;
    if let Some(cfg) = config {
        for (k, v) in cfg.iter() {
            let k: String = k.extract()?;
            set_option(&mut c, &k, &v)?;
        }
    }
    SharedController::from_config(model.inner.clone(), c).py()
}

/// A look-ahead in s; None (off) is 0.
fn lookahead(v: &Bound<'_, PyAny>, k: &str) -> PyResult<f64> {
    Ok(opt_f64(v, k)?.unwrap_or(0.0))
}

/// Sets one option by name (the names of `KEYS`).
fn set_option(c: &mut ControllerConfig, k: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
    let num = |v: &Bound<'_, PyAny>| -> PyResult<f64> {
        v.extract::<f64>()
            .map_err(|_| bad(k, "a number", v.to_string()))
    };
    let (sac, cost, pred, alloc) = (&mut c.sac, &mut c.cost, &mut c.predicate, &mut c.allocator);
    match k {
        "horizon" => sac.horizon = num(v)?,
        "gamma" => sac.gamma = num(v)?,
        "r" => {
            let r: Vec<f64> = v
                .extract()
                .map_err(|_| bad("r", "two numbers", v.to_string()))?;
            if r.len() != 2 {
                return Err(bad("r", "two numbers", format!("{} values", r.len())));
            }
            sac.r = [r[0], r[1]];
        }
        "beta" => sac.beta = num(v)?,
        "max_duration" => sac.max_duration = num(v)?,
        "backtracks" => {
            sac.backtracks = v
                .extract()
                .map_err(|_| bad("backtracks", "an integer >= 0", v.to_string()))?
        }
        "omega" => sac.omega = num(v)?,
        "search_window" => sac.search_window = num(v)?,
        "nominal" => sac.nominal = Nominal::parse(&v.extract::<String>()?).py()?,
        "w_theta" => cost.w_theta = num(v)?,
        "w_vx" => cost.w_vx = num(v)?,
        "w_vy" => cost.w_vy = num(v)?,
        "w_omega" => cost.w_omega = num(v)?,
        "barrier_weight" => cost.barrier_weight = num(v)?,
        "order" => {
            cost.order = v
                .extract()
                .map_err(|_| bad("order", "an integer", v.to_string()))?
        }
        "obstacle_scale" => cost.obstacle_scale = num(v)?,
        "obstacle_speed_scale" => cost.obstacle_speed_scale = num(v)?,
        "ground_scale" => cost.ground_scale = num(v)?,
        "ground_speed_scale" => cost.ground_speed_scale = num(v)?,
        "edge_scale" => cost.edge_scale = num(v)?,
        "body_radius" => cost.body_radius = num(v)?,
        "ground_margin" => cost.ground_margin = num(v)?,
        "min_clearance" => cost.min_clearance = num(v)?,
        "hull" => {
            cost.hull = v
                .extract()
                .map_err(|_| bad("hull", "a bool", v.to_string()))?
        }
        "obstacle_clearance" => pred.obstacle_clearance = opt_f64(v, k)?,
        "obstacle_lookahead" => pred.obstacle_lookahead = lookahead(v, k)?,
        "obstacle_distance" => pred.obstacle_distance = opt_f64(v, k)?,
        "ground_distance" => pred.ground_distance = opt_f64(v, k)?,
        "edge_distance" => pred.edge_distance = opt_f64(v, k)?,
        "tilt" => pred.tilt = opt_f64(v, k)?,
        "edge_tilt" => pred.edge_tilt = opt_f64(v, k)?,
        "edge_tilt_distance" => pred.edge_tilt_distance = num(v)?,
        "lookahead" => pred.lookahead = lookahead(v, k)?,
        "recover" => pred.recover = opt_f64(v, k)?,
        "recover_horizon" => pred.recover_horizon = num(v)?,
        "recover_margin" => pred.recover_margin = num(v)?,
        "on_disagree" => alloc.on_disagree = OnDisagree::parse(&v.extract::<String>()?).py()?,
        other => {
            return Err(bad(
                other,
                &format!("one of {}", KEYS.join(", ")),
                "an unknown option".into(),
            ));
        }
    }
    Ok(())
}

/// SaSC: SAC on a Koopman model with the safety-only cost, allocated against
/// the operator by Sa-MDA.
///
/// Args:
///     model: a fitted KoopmanModel.
///     preset: "default" (sasc's defaults) or "paper" (the paper's method,
///         docs/control.md); ``config`` is laid over it.
///     **config: SAC (horizon, gamma, r, beta, max_duration, backtracks, omega,
///         nominal = "zero" | "hover" | "operator" | "stabilize"), cost (w_theta, w_vx, w_vy,
///         w_omega, barrier_weight, order, obstacle_scale, ground_scale,
///         obstacle_speed_scale, ground_speed_scale, edge_scale, body_radius, ground_margin,
///         min_clearance, hull: bool),
///         unsafe predicate (obstacle_distance, obstacle_clearance,
///         ground_distance, edge_distance, tilt, edge_tilt: number or None;
///         edge_tilt_distance in m; lookahead,
///         obstacle_lookahead in s or None for off; recover: s of the
///         applied action before the backup, or None; recover_horizon in s,
///         recover_margin in m) and on_disagree = "zero" |
///         "autonomy" | "project". Defaults in docs/control.md.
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
        let d = PyDict::new(py);
        let s = self.inner.sac().config();
        let c = self.inner.sac().cost();
        let p = self.inner.predicate();
        d.set_item("horizon", s.horizon)?;
        d.set_item("gamma", s.gamma)?;
        d.set_item("r", s.r.to_vec())?;
        d.set_item("beta", s.beta)?;
        d.set_item("max_duration", s.max_duration)?;
        d.set_item("backtracks", s.backtracks)?;
        d.set_item("omega", s.omega)?;
        d.set_item("search_window", s.search_window)?;
        d.set_item("nominal", s.nominal.as_str())?;
        for (k, v) in [
            ("w_theta", c.w_theta),
            ("w_vx", c.w_vx),
            ("w_vy", c.w_vy),
            ("w_omega", c.w_omega),
            ("barrier_weight", c.barrier_weight),
            ("obstacle_scale", c.obstacle_scale),
            ("obstacle_speed_scale", c.obstacle_speed_scale),
            ("ground_scale", c.ground_scale),
            ("ground_speed_scale", c.ground_speed_scale),
            ("edge_scale", c.edge_scale),
            ("body_radius", c.body_radius),
            ("ground_margin", c.ground_margin),
            ("min_clearance", c.min_clearance),
        ] {
            d.set_item(k, v)?;
        }
        d.set_item("order", c.order)?;
        d.set_item("hull", c.hull)?;
        // A look-ahead of 0 is off: reported as None, the value that says so.
        let off = |v: f64| (v > 0.0).then_some(v);
        d.set_item("obstacle_clearance", p.obstacle_clearance)?;
        d.set_item("obstacle_lookahead", off(p.obstacle_lookahead))?;
        d.set_item("obstacle_distance", p.obstacle_distance)?;
        d.set_item("ground_distance", p.ground_distance)?;
        d.set_item("edge_distance", p.edge_distance)?;
        d.set_item("tilt", p.tilt)?;
        d.set_item("edge_tilt", p.edge_tilt)?;
        d.set_item("edge_tilt_distance", p.edge_tilt_distance)?;
        d.set_item("lookahead", off(p.lookahead))?;
        d.set_item("recover", p.recover)?;
        d.set_item("recover_horizon", p.recover_horizon)?;
        d.set_item("recover_margin", p.recover_margin)?;
        d.set_item("on_disagree", self.inner.allocator().on_disagree.as_str())?;
        Ok(d)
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

    /// Many decisions in one call (GIL released while deciding).
    ///
    /// Args:
    ///     states: (n, 6).
    ///     contexts: one context dict for all rows, or a list of n dicts.
    ///     u_h: (n, 2).
    ///
    /// Returns:
    ///     dict(u (n, 2), u_a (n, 2), mode (n,) int8 codes 0/1/2, reason list of str).
    fn decide_batch<'py>(
        &mut self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
        contexts: &Bound<'py, PyAny>,
        u_h: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = F64Array::new(states, "states")?;
        let a = F64Array::new(u_h, "u_h")?;
        let n = s.expect_2d("states", 6)?;
        let m = a.expect_2d("u_h", 2)?;
        if n != m {
            return Err(bad(
                "u_h",
                &format!("{n} rows like states"),
                format!("{m} rows"),
            ));
        }
        let mut ctxs = Vec::new();
        if let Ok(list) = contexts.cast::<PyList>() {
            if list.len() != n {
                return Err(bad(
                    "contexts",
                    &format!("one dict or a list of {n} dicts"),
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
        let res = py.detach(|| -> sasc_core::Result<_> {
            let mut u = Vec::with_capacity(2 * n);
            let mut ua = Vec::with_capacity(2 * n);
            let mut mode = Vec::with_capacity(n);
            let mut why = Vec::with_capacity(n);
            for i in 0..n {
                let x = sv[i * 6..i * 6 + 6].try_into().expect("6");
                let c = &ctxs[if ctxs.len() == 1 { 0 } else { i }];
                let dcs = inner.decide(&x, c, [av[2 * i], av[2 * i + 1]])?;
                u.extend_from_slice(&dcs.u);
                ua.extend_from_slice(&dcs.u_a);
                mode.push(dcs.mode.code() as i8);
                why.push(dcs.reason.as_str());
            }
            Ok((u, ua, mode, why))
        });
        let (u, ua, mode, why) = res.py()?;
        let d = PyDict::new(py);
        d.set_item(
            "u",
            Array2::from_shape_vec((n, 2), u)
                .expect("shape")
                .into_pyarray(py),
        )?;
        d.set_item(
            "u_a",
            Array2::from_shape_vec((n, 2), ua)
                .expect("shape")
                .into_pyarray(py),
        )?;
        d.set_item("mode", PyArray1::from_vec(py, mode))?;
        d.set_item("reason", why)?;
        Ok(d)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySafetyController>()?;
    Ok(())
}
