//! `LanderCore` (one episode) and `BatchLander` (N episodes, GIL released).

use numpy::ndarray::Array2;
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};
use sasc_core::batch::{Autoreset, BatchEnv, BatchStep};
use sasc_core::env::{EnvConfig, LanderEnv};
use sasc_core::layout::Layout;
use sasc_core::rollout::Recorder;
use sasc_core::SascError;

use crate::arrays::{array2, array_nd, circle_row, circles_array, read_action, read_f64};
use crate::error::IntoPyResult;
use crate::scene::{context_dict, scene_dict};
use crate::shared::PySafetyController;

/// What `LanderCore.step_record` returns: (state, time, outcome, airborne,
/// u_main, u_side), plain floats so the Python loop builds no arrays.
type RecordedTuple = (
    (f64, f64, f64, f64, f64, f64),
    f64,
    Option<&'static str>,
    bool,
    f64,
    f64,
);

/// `LanderCore`'s constructor arguments: layout JSON, config JSON.
type CoreArgs = (String, Option<String>);
/// `BatchLander`'s: layout JSON, n, seed, config JSON, max_steps.
type BatchArgs = (String, usize, u64, Option<String>, u64);

/// LanderCore(layout_json: str, config_json: str | None = None)
///
/// One lander episode in a layout (the Rust core of `sasc.envs.LanderEnv`).
/// States are `[x, y, theta, vx, vy, omega]` of the hull's centre of mass.
#[pyclass(module = "sasc._sasc")]
pub struct LanderCore {
    env: LanderEnv,
    /// The layout name as a Python string (shared by every info dict).
    name: Py<PyString>,
    /// Per-step recorder of the study's fused loop (`step_record`).
    rec: Recorder,
    /// The constructor's `config_json` (its pickled form, with the layout).
    config_json: Option<String>,
}

impl LanderCore {
    /// Gymnasium's info dict (docs/CONTRACTS.md keys), every array fresh so
    /// that callers may keep infos. Built here rather than in Python, which
    /// is slower per step (docs/ecosystem.md, "Speed").
    fn info<'py>(
        &self,
        py: Python<'py>,
        outcome: Option<&'static str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let env = &self.env;
        let lay = env.layout();
        let obs = env.obstacles();
        let flat: Vec<f64> = obs.iter().flat_map(circle_row).collect();
        let lc = env.leg_contacts();
        let ctx = PyDict::new(py);
        ctx.set_item(intern!(py, "ground_y"), lay.ground_y)?;
        ctx.set_item(intern!(py, "bounds"), PyArray1::from_slice(py, &lay.bounds))?;
        ctx.set_item(intern!(py, "obstacles"), array2(py, obs.len(), 5, &flat))?;
        let d = PyDict::new(py);
        d.set_item(intern!(py, "outcome"), outcome)?;
        d.set_item(intern!(py, "time"), env.time())?;
        d.set_item(intern!(py, "obstacles"), array2(py, obs.len(), 5, &flat))?;
        d.set_item(
            intern!(py, "nearest_obstacle"),
            env.nearest_obstacle()
                .map(|c| PyArray1::from_slice(py, &circle_row(&c))),
        )?;
        d.set_item(intern!(py, "clearance"), env.clearance())?;
        d.set_item(intern!(py, "leg_contacts"), (lc[0], lc[1]))?;
        d.set_item(
            intern!(py, "engine"),
            PyArray1::from_slice(py, &env.engine()),
        )?;
        d.set_item(intern!(py, "safety_context"), ctx)?;
        d.set_item(intern!(py, "finish_x"), lay.finish_x)?;
        d.set_item(intern!(py, "layout"), self.name.bind(py))?;
        Ok(d)
    }

    fn obs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        // f64 -> f32 rounds to nearest, as numpy's astype(float32).
        PyArray1::from_slice(py, &self.env.state().map(|x| x as f32))
    }
}

#[pymethods]
impl LanderCore {
    #[new]
    #[pyo3(signature = (layout_json, config_json = None))]
    fn new(py: Python<'_>, layout_json: &str, config_json: Option<&str>) -> PyResult<Self> {
        let layout = Layout::from_json(layout_json).py()?;
        let cfg = EnvConfig::from_json(config_json).py()?;
        let env = LanderEnv::new(layout, cfg).py()?;
        let name = PyString::new(py, &env.layout().name).unbind();
        Ok(LanderCore {
            env,
            name,
            rec: Recorder::new(),
            config_json: config_json.map(str::to_owned),
        })
    }

    /// Pickling (and ``copy.deepcopy``) through the constructor's arguments:
    /// the copy is a fresh core (reset it; equal seeds give equal episodes).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, CoreArgs)> {
        let me = slf.borrow();
        let args = (me.env.layout().to_json(), me.config_json.clone());
        Ok((slf.get_type().into_any(), args))
    }

    /// reset(seed: int, initial_state: ndarray (6,) | None = None)
    /// -> (obs float32 (6,), info: dict)
    ///
    /// Starts an episode drawn from `seed` (exactly at `initial_state` if
    /// given), with the observation and info of `sasc.envs.LanderEnv.reset`.
    /// The float64 state is `state`.
    #[pyo3(signature = (seed, initial_state = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
        initial_state: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        match initial_state {
            Some(st) => {
                let s = read_f64(st, "initial_state", &[6])?;
                let s: [f64; 6] = s.try_into().map_err(|_| {
                    crate::error::arg_err("initial_state", "6 values", "another length")
                })?;
                self.env.reset_to(seed, &s).py()?;
            }
            None => {
                self.env.reset(seed);
            }
        }
        let info = self.info(py, None)?;
        (self.obs(py), info).into_pyobject(py)
    }

    /// step(action: ndarray (2,)) -> (obs float32 (6,), reward: float,
    /// terminated: bool, info: dict)
    ///
    /// One step with the return values of `sasc.envs.LanderEnv.step` (less
    /// `truncated`), built in one call: fresh arrays every call, so callers
    /// may keep observations and infos. The float64 state is `state`. Raises
    /// `InvalidArgumentError` (ValueError) for a wrong shape or non-finite
    /// action (the env is left untouched) and `StateError` after the episode
    /// ended.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let a = read_action(action)?;
        let r = self.env.step(a).py()?;
        let info = self.info(py, r.outcome.map(|o| o.as_str()))?;
        (self.obs(py), r.reward, r.outcome.is_some(), info).into_pyobject(py)
    }

    /// record_start(max_steps: int): start recording the episode at the current
    /// (just reset) instant; at most `max_steps` steps of `step_record` follow.
    fn record_start(&mut self, max_steps: usize) -> PyResult<()> {
        self.rec.start(&self.env, max_steps).py()
    }

    /// step_record(main: float, side: float, controller: SafetyController | None = None)
    /// -> (state: tuple of 6 floats, time, outcome: str | None, airborne: bool,
    /// u_main, u_side)
    ///
    /// One recorded step (the study's fused loop): with a controller it decides
    /// on the state and safety context before the step (as `decide` with
    /// `safety_context()` would) and the env applies its `u`; without one the
    /// env applies (main, side). `u_*` is the applied action. Raises
    /// `StateError` when not started or after `max_steps` steps.
    #[pyo3(signature = (main, side, controller = None))]
    fn step_record(
        &mut self,
        main: f64,
        side: f64,
        mut controller: Option<PyRefMut<'_, PySafetyController>>,
    ) -> PyResult<RecordedTuple> {
        let ctrl = controller.as_mut().map(|c| c.inner_mut());
        let r = self.rec.step(&mut self.env, ctrl, [main, side]).py()?;
        let s = r.state;
        Ok((
            (s[0], s[1], s[2], s[3], s[4], s[5]),
            r.time,
            r.outcome.map(|o| o.as_str()),
            r.airborne,
            r.u[0],
            r.u[1],
        ))
    }

    /// Obstacles now in the world as a list of (cx, cy, r, vx, vy) tuples
    /// (the study's loop reads them as plain floats).
    fn obstacle_list(&self) -> Vec<(f64, f64, f64, f64, f64)> {
        self.env
            .obstacles()
            .iter()
            .map(|c| {
                let r = circle_row(c);
                (r[0], r[1], r[2], r[3], r[4])
            })
            .collect()
    }

    /// record_finish() -> dict of arrays: t (T+1,), states (T+1, 6), u_h, u_a,
    /// u (T, 2), mode (T,) int8, obstacles (T+1, K, 5) NaN-padded, clearance (T+1,).
    fn record_finish<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.rec;
        let n = r.n_steps();
        let d = PyDict::new(py);
        d.set_item("t", PyArray1::from_slice(py, r.t()))?;
        d.set_item("states", array2(py, n + 1, 6, r.states()))?;
        d.set_item("u_h", array2(py, n, 2, r.u_h()))?;
        d.set_item("u_a", array2(py, n, 2, r.u_a()))?;
        d.set_item("u", array2(py, n, 2, r.u()))?;
        d.set_item("mode", PyArray1::from_slice(py, r.mode()))?;
        let (k, obs) = r.padded_obstacles();
        d.set_item("obstacles", array_nd(py, &[n + 1, k, 5], obs)?)?;
        d.set_item("clearance", PyArray1::from_slice(py, r.clearance()))?;
        Ok(d)
    }

    /// Current state (6,).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.env.state())
    }

    /// Seconds since the episode started.
    #[getter]
    fn time(&self) -> f64 {
        self.env.time()
    }

    /// Outcome name once the episode ended, else None.
    #[getter]
    fn outcome(&self) -> Option<&'static str> {
        self.env.outcome().map(|o| o.as_str())
    }

    /// Engine command applied in the last step (2,).
    #[getter]
    fn engine<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.env.engine())
    }

    /// (left, right) leg ground contacts.
    #[getter]
    fn leg_contacts(&self) -> (bool, bool) {
        let c = self.env.leg_contacts();
        (c[0], c[1])
    }

    /// Hull-to-nearest-obstacle-surface distance (inf without obstacles).
    #[getter]
    fn clearance(&self) -> f64 {
        self.env.clearance()
    }

    /// Obstacles now in the world, (k, 5): cx, cy, r, vx, vy.
    fn obstacles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        circles_array(py, &self.env.obstacles())
    }

    /// dict(ground_y, bounds (4,), obstacles (k, 5)): what the safety autonomy sees.
    fn safety_context<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        context_dict(py, &self.env)
    }

    /// dict(hull, legs, obstacles, engine, hull_pose): what the renderer draws.
    fn scene<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        scene_dict(py, &self.env)
    }

    /// The layout as JSON.
    #[getter]
    fn layout_json(&self) -> String {
        self.env.layout().to_json()
    }

    /// Leg centres and angles (2, 3): x, y, angle, [left, right] (to place
    /// Box2D's bodies where ours are, tests/test_envs_box2d.py).
    fn leg_poses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.env.lander().leg_poses();
        let flat = [p[0].0[0], p[0].0[1], p[0].1, p[1].0[0], p[1].0[1], p[1].1];
        array2(py, 2, 3, &flat)
    }

    /// Total mass of hull and legs (kg).
    #[getter]
    fn total_mass(&self) -> f64 {
        self.env.lander().total_mass()
    }
}

/// BatchLander(layout_json: str, n: int, seed: int, config_json: str | None = None,
/// max_steps: int = 0)
///
/// `n` independent episodes stepped together (GIL released, threads), with
/// auto-reset: each env's next seed comes from its own stream derived from
/// `seed`. `max_steps > 0` truncates episodes (a time limit).
#[pyclass(module = "sasc._sasc")]
pub struct BatchLander {
    batch: BatchEnv,
    out: BatchStep,
    n: usize,
    /// The constructor's arguments (its pickled form).
    args: BatchArgs,
}

#[pymethods]
impl BatchLander {
    #[new]
    #[pyo3(signature = (layout_json, n, seed, config_json = None, max_steps = 0))]
    fn new(
        layout_json: &str,
        n: usize,
        seed: u64,
        config_json: Option<&str>,
        max_steps: u64,
    ) -> PyResult<Self> {
        let layout = Layout::from_json(layout_json).py()?;
        let cfg = EnvConfig::from_json(config_json).py()?;
        let batch = BatchEnv::new(layout, cfg, n, seed, max_steps).py()?;
        Ok(BatchLander {
            batch,
            out: BatchStep::new(n),
            n,
            args: (
                layout_json.to_owned(),
                n,
                seed,
                config_json.map(str::to_owned),
                max_steps,
            ),
        })
    }

    /// Pickling (and ``copy.deepcopy``) through the constructor's arguments:
    /// the copy starts as a new batch (same seeds, same episodes).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, BatchArgs)> {
        Ok((slf.get_type().into_any(), slf.borrow().args.clone()))
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.n
    }

    /// Threads per step, at most the available cores (results do not depend on it).
    fn set_threads(&mut self, threads: usize) {
        self.batch.set_threads(threads);
    }

    /// reset(seed: int) -> ndarray (n, 6): re-seed every env's stream and reset all.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut s = vec![0.0; self.n * 6];
        self.batch.reset(seed, &mut s).py()?;
        Ok(Array2::from_shape_vec((self.n, 6), s)
            .expect("n x 6")
            .into_pyarray(py))
    }

    /// set_autoreset(mode: "same_step" | "next_step"): when finished
    /// episodes reset -- in the step that ended them (default), or in the
    /// next step, which then ignores that env's action and returns its first
    /// state with reward 0.
    fn set_autoreset(&mut self, mode: &str) -> PyResult<()> {
        let m = match mode {
            "same_step" => Autoreset::SameStep,
            "next_step" => Autoreset::NextStep,
            other => {
                return Err(crate::error::to_py(SascError::arg(
                    "mode",
                    "\"same_step\" or \"next_step\"",
                    format!("{other:?}"),
                )))
            }
        };
        self.batch.set_autoreset(m);
        Ok(())
    }

    /// reset_envs(seeds: list[int | None], mask: list[bool]) -> states (n, 6):
    /// resets the masked envs (a seed re-seeds that env's stream alone, None
    /// continues it); returns every env's current state.
    fn reset_envs<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        mask: Vec<bool>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut s = vec![0.0; self.n * 6];
        self.batch.reset_envs(&seeds, &mask, &mut s).py()?;
        Ok(array2(py, self.n, 6, &s))
    }

    /// Every env's safety context, a list of n dicts (see LanderCore.safety_context).
    fn safety_contexts<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        (0..self.n)
            .map(|i| context_dict(py, self.env(i)?))
            .collect()
    }

    /// scene(i: int) -> dict: what the renderer draws of env i (see LanderCore.scene).
    fn scene<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        scene_dict(py, self.env(i)?)
    }

    /// Seeds the envs' current episodes were reset with (n,) uint64: a
    /// `LanderCore.reset(seed)` with the same actions gives the same states.
    fn episode_seeds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_vec(py, self.batch.episode_seeds())
    }

    /// Current states (n, 6).
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut s = vec![0.0; self.n * 6];
        self.batch.states(&mut s).py()?;
        Ok(Array2::from_shape_vec((self.n, 6), s)
            .expect("n x 6")
            .into_pyarray(py))
    }

    /// step(actions: ndarray (n, 2)) -> (states (n, 6), rewards (n,),
    /// outcomes (n,) uint8, truncated (n,) bool, terminal_states (n, 6))
    ///
    /// Outcome codes: 0 flying, 1 success, 2 crash_ground, 3 crash_obstacle,
    /// 4 out_of_bounds. `states` are after auto-reset; `terminal_states` hold
    /// the last state of episodes that ended (else equal `states`).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let acts = read_f64(actions, "actions", &[self.n, 2])?;
        let (batch, out) = (&mut self.batch, &mut self.out);
        py.detach(|| batch.step(&acts, out)).py()?;
        let n = self.n;
        let o = &self.out;
        (
            array2(py, n, 6, &o.states),
            PyArray1::from_slice(py, &o.rewards),
            PyArray1::from_slice(py, &o.outcomes),
            PyArray1::from_slice(py, &o.truncated),
            array2(py, n, 6, &o.terminal_states),
        )
            .into_pyobject(py)
    }
}

impl BatchLander {
    fn env(&self, i: usize) -> PyResult<&LanderEnv> {
        self.batch.env(i).ok_or_else(|| {
            crate::error::to_py(SascError::arg(
                "i",
                format!("an env index in 0..{}", self.n),
                i.to_string(),
            ))
        })
    }
}

/// single_env_rate(layout_json: str, steps: int) -> float
///
/// Steps per second of one env stepped `steps` times in a Rust loop with
/// uniform random actions (resets included, GIL released): the limit a
/// `BatchLander` thread is measured against (benches/bench_env.py).
#[pyfunction]
fn single_env_rate(py: Python<'_>, layout_json: &str, steps: u64) -> PyResult<f64> {
    let layout = Layout::from_json(layout_json).py()?;
    let mut env = LanderEnv::new(layout, EnvConfig::default()).py()?;
    py.detach(|| {
        let (mut rng, mut seed) = (sasc_core::rng::Rng::new(0), 0);
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            let a = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            if env.step(a)?.outcome.is_some() {
                seed += 1;
                env.reset(seed);
            }
        }
        Ok(steps as f64 / t0.elapsed().as_secs_f64().max(1e-9))
    })
    .py()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(single_env_rate, m)?)?;
    m.add_class::<LanderCore>()?;
    m.add_class::<BatchLander>()?;
    Ok(())
}
