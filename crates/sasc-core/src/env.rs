//! Episodes: the lander in a [`Layout`], with seeded resets, obstacles,
//! outcome detection and a shaped reward.
//!
//! `reset(seed)` draws everything random (start point, initial push, engine
//! dispersion, wind phase, moving obstacles) from the seed: equal seeds give
//! bit-identical episodes. Obstacles use their own stream, so the same seed
//! gives the same obstacle sizes and speeds whatever the pilot does.

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Result, SascError};
use crate::lander::{point_polygon_distance, Lander, PhysicsConfig, FPS, SCALE};
use crate::layout::{Layout, Side};
use crate::limits::{
    ensure_abs, ensure_count, ensure_range, MAX_ANGULAR_SPEED, MAX_ENGINE_POWER, MAX_GRAVITY,
    MAX_INITIAL_RANDOM, MAX_INITIAL_TILT, MAX_REWARD_WEIGHT, MAX_SPEED, MAX_WIND,
};
use crate::rng::{derive_seed, Rng};
use crate::scene::{Action, Circle, SafetyContext, State};

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The hull crossed the finish line.
    Success,
    /// The hull touched the ground.
    CrashGround,
    /// Any part of the lander touched an obstacle.
    CrashObstacle,
    /// The hull's centre of mass left the world bounds.
    OutOfBounds,
}

impl Outcome {
    /// "success" | "crash_ground" | "crash_obstacle" | "out_of_bounds".
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::CrashGround => "crash_ground",
            Outcome::CrashObstacle => "crash_obstacle",
            Outcome::OutOfBounds => "out_of_bounds",
        }
    }

    /// Integer code for batched arrays: 1..4 (0 means still flying).
    pub fn code(self) -> u8 {
        match self {
            Outcome::Success => 1,
            Outcome::CrashGround => 2,
            Outcome::CrashObstacle => 3,
            Outcome::OutOfBounds => 4,
        }
    }

    /// Inverse of [`Outcome::code`]; `None` for 0 or unknown codes.
    pub fn from_code(code: u8) -> Option<Outcome> {
        match code {
            1 => Some(Outcome::Success),
            2 => Some(Outcome::CrashGround),
            3 => Some(Outcome::CrashObstacle),
            4 => Some(Outcome::OutOfBounds),
            _ => None,
        }
    }
}

/// Reward weights (a Gymnasium-like shaped reward for the crossing task).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Shaping points for covering the whole distance from `x_min` to the line.
    pub progress: f64,
    /// Shaping points lost per radian of tilt.
    pub tilt: f64,
    /// Fuel cost per step of full main engine (Gymnasium: 0.3).
    pub main_fuel: f64,
    /// Fuel cost per step of full side engine (Gymnasium: 0.03).
    pub side_fuel: f64,
    /// Reward of the step that crosses the line.
    pub success: f64,
    /// Reward of a crashing or out-of-bounds step.
    pub crash: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            progress: 100.0,
            tilt: 10.0,
            main_fuel: 0.3,
            side_fuel: 0.03,
            success: 100.0,
            crash: -100.0,
        }
    }
}

/// Env configuration (JSON-friendly; every field has a default, unknown keys
/// are refused).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// Physics parameters.
    pub physics: PhysicsConfig,
    /// Reward weights.
    pub reward: RewardConfig,
}

impl EnvConfig {
    /// Parses a (possibly partial) JSON config; `None` gives the defaults.
    /// Unknown keys (a misspelt option) are refused, naming the key.
    pub fn from_json(json: Option<&str>) -> Result<EnvConfig> {
        let cfg: EnvConfig = match json {
            None => EnvConfig::default(),
            Some(s) => serde_json::from_str(s).map_err(|e| {
                SascError::arg("config_json", "a valid env config JSON", e.to_string())
            })?,
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every number against its documented limit (`crate::limits`).
    pub fn validate(&self) -> Result<()> {
        let p = &self.physics;
        // (field, value, lower, upper, unit): one row per physical number.
        let ranges = [
            ("gravity", p.gravity, -MAX_GRAVITY, MAX_GRAVITY, " m/s^2"),
            (
                "main_engine_power",
                p.main_engine_power,
                0.0,
                MAX_ENGINE_POWER,
                "",
            ),
            (
                "side_engine_power",
                p.side_engine_power,
                0.0,
                MAX_ENGINE_POWER,
                "",
            ),
            (
                "initial_random",
                p.initial_random,
                0.0,
                MAX_INITIAL_RANDOM,
                " N",
            ),
            ("wind_power", p.wind_power, 0.0, MAX_WIND, " N"),
            (
                "turbulence_power",
                p.turbulence_power,
                0.0,
                MAX_WIND,
                " N m",
            ),
        ];
        for (name, v, lo, hi, unit) in ranges {
            ensure_range(&format!("config.physics.{name}"), v, lo, hi, unit)?;
        }
        for (name, n) in [
            ("substeps", p.substeps),
            ("pgs_iterations", p.pgs_iterations),
        ] {
            ensure_count(&format!("config.physics.{name}"), n, 1, 100)?;
        }
        let r = &self.reward;
        ensure_abs(
            "config.reward [progress, tilt, main_fuel, side_fuel, success, crash]",
            &[
                r.progress,
                r.tilt,
                r.main_fuel,
                r.side_fuel,
                r.success,
                r.crash,
            ],
            MAX_REWARD_WEIGHT,
            "",
        )
    }
}

/// Result of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutcome {
    /// Hull state after the step.
    pub state: State,
    /// Shaped reward of the step.
    pub reward: f64,
    /// `Some` when the episode ended in this step.
    pub outcome: Option<Outcome>,
    /// Engine command actually applied: main in {0} U [0.5, 1], side in {0} U +-[0.5, 1].
    pub engine: [f64; 2],
}

/// One lander episode in one layout.
pub struct LanderEnv {
    layout: Layout,
    config: EnvConfig,
    lander: Lander,
    rng: Rng,
    obstacle_rng: Rng,
    moving: Option<Circle>,
    spawn_timer: f64,
    time: f64,
    steps: u64,
    done: Option<Outcome>,
    prev_shaping: f64,
    wind_idx: i64,
    torque_idx: i64,
    engine: [f64; 2],
    state: State,
}

impl LanderEnv {
    /// Validates the layout and config and resets with seed 0.
    pub fn new(layout: Layout, config: EnvConfig) -> Result<LanderEnv> {
        layout.validate()?;
        config.validate()?;
        let ground = layout.ground_y;
        let start = [layout.start.x[0], layout.start.y[0], 0.0, 0.0, 0.0, 0.0];
        let lander = Lander::new(&config.physics, ground, &start);
        let mut env = LanderEnv {
            layout,
            config,
            lander,
            rng: Rng::new(0),
            obstacle_rng: Rng::new(0),
            moving: None,
            spawn_timer: 0.0,
            time: 0.0,
            steps: 0,
            done: None,
            prev_shaping: 0.0,
            wind_idx: 0,
            torque_idx: 0,
            engine: [0.0; 2],
            state: start,
        };
        env.reset(0);
        Ok(env)
    }

    /// The layout.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The config.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    fn begin(&mut self, seed: u64, state: &State) {
        self.rng = Rng::new(derive_seed(seed, 0));
        self.obstacle_rng = Rng::new(derive_seed(seed, 1));
        self.lander = Lander::new(&self.config.physics, self.layout.ground_y, state);
        self.time = 0.0;
        self.steps = 0;
        self.done = None;
        self.engine = [0.0; 2];
        self.moving = None;
        self.wind_idx = self.rng.int_range(-9999, 9999);
        self.torque_idx = self.rng.int_range(-9999, 9999);
        self.spawn_timer = match &self.layout.spawner {
            Some(sp) => self.obstacle_rng.uniform(sp.delay[0], sp.delay[1]),
            None => 0.0,
        };
        self.state = self.lander.state();
        self.spawn_if_due();
        self.prev_shaping = self.shaping(&self.state);
    }

    /// Starts an episode from `seed`: the hull at rest and upright at a
    /// uniform point of the start region, then (as Gymnasium's reset) one
    /// engines-off step under a uniform random force of at most
    /// `initial_random` N per axis. Time is 0 after it.
    pub fn reset(&mut self, seed: u64) -> State {
        let mut r = Rng::new(derive_seed(seed, 2));
        let s = &self.layout.start;
        let x = r.uniform(s.x[0], s.x[1]);
        let y = r.uniform(s.y[0], s.y[1]);
        let f = self.config.physics.initial_random;
        let force = [r.uniform(-f, f), r.uniform(-f, f)];
        self.begin(seed, &[x, y, 0.0, 0.0, 0.0, 0.0]);
        self.lander.add_force(force, 0.0);
        let disp = self.draw_dispersion();
        self.lander.fire_engines([0.0, 0.0], disp);
        self.lander.step();
        self.state = self.lander.state();
        self.prev_shaping = self.shaping(&self.state);
        self.state
    }

    /// Starts an episode at exactly `state` (no random push); the seed still
    /// drives dispersion, wind and obstacles. The legs rest at their limits.
    /// Velocities and tilt are bounded by `crate::limits` (the observation
    /// space), so the episode starts inside what it can report.
    pub fn reset_to(&mut self, seed: u64, state: &State) -> Result<State> {
        ensure_finite("initial_state", state)?;
        ensure_abs(
            "initial_state[2] (theta)",
            &state[2..3],
            MAX_INITIAL_TILT,
            " rad",
        )?;
        ensure_abs(
            "initial_state[3:5] (vx, vy)",
            &state[3..5],
            MAX_SPEED,
            " m/s",
        )?;
        ensure_abs(
            "initial_state[5] (omega)",
            &state[5..6],
            MAX_ANGULAR_SPEED,
            " rad/s",
        )?;
        let [x0, x1, y0, y1] = self.layout.bounds;
        if state[0] <= x0
            || state[0] >= x1
            || state[1] <= self.layout.ground_y + 0.7
            || state[1] >= y1
            || state[1] <= y0
        {
            return Err(SascError::arg(
                "initial_state",
                format!("x in ({x0}, {x1}) and y in ({}, {y1}) (inside the world, legs above the ground)", self.layout.ground_y + 0.7),
                format!("x = {}, y = {}", state[0], state[1]),
            ));
        }
        self.begin(seed, state);
        Ok(self.state)
    }

    fn draw_dispersion(&mut self) -> [f64; 2] {
        // Always two draws, as Gymnasium, so the stream does not depend on the action.
        let d = [
            self.rng.uniform(-1.0, 1.0) / SCALE,
            self.rng.uniform(-1.0, 1.0) / SCALE,
        ];
        if self.config.physics.dispersion {
            d
        } else {
            [0.0, 0.0]
        }
    }

    fn shaping(&self, s: &State) -> f64 {
        let r = &self.config.reward;
        let span = self.layout.finish_x - self.layout.bounds[0];
        -r.progress * (self.layout.finish_x - s[0]) / span - r.tilt * s[2].abs()
    }

    fn spawn_if_due(&mut self) {
        let Some(sp) = &self.layout.spawner else {
            return;
        };
        if self.moving.is_some() || self.spawn_timer > 0.0 {
            return;
        }
        let r = self.obstacle_rng.uniform(sp.radius[0], sp.radius[1]);
        let speed = self.obstacle_rng.uniform(sp.speed[0], sp.speed[1]);
        let [x0, x1, _, y1] = self.layout.bounds;
        let y = self.state[1].clamp(self.layout.ground_y + r, y1 - r);
        let (x, vx) = match sp.side {
            Side::Right => (x1 + r, -speed),
            Side::Left => (x0 - r, speed),
        };
        self.moving = Some(Circle {
            center: [x, y],
            radius: r,
            velocity: [vx, 0.0],
        });
    }

    fn advance_obstacles(&mut self, dt: f64) {
        if let Some(c) = &mut self.moving {
            c.center[0] += c.velocity[0] * dt;
            c.center[1] += c.velocity[1] * dt;
            let [x0, x1, _, _] = self.layout.bounds;
            let gone = c.center[0] + c.radius < x0 || c.center[0] - c.radius > x1;
            if gone {
                self.moving = None;
                if let Some(sp) = &self.layout.spawner {
                    self.spawn_timer = self.obstacle_rng.uniform(sp.delay[0], sp.delay[1]);
                }
            }
        } else {
            self.spawn_timer -= dt;
        }
        self.spawn_if_due();
    }

    fn obstacles_iter(&self) -> impl Iterator<Item = &Circle> {
        self.layout.obstacles.iter().chain(self.moving.iter())
    }

    /// Advances one step (1/50 s). Non-finite actions are rejected with
    /// `InvalidArgument` and leave the env untouched; stepping a finished
    /// episode is a `State` error.
    pub fn step(&mut self, action: Action) -> Result<StepOutcome> {
        if !(action[0].is_finite() && action[1].is_finite()) {
            return Err(SascError::arg(
                "action",
                "2 finite values",
                format!("{action:?}"),
            ));
        }
        if let Some(o) = self.done {
            return Err(SascError::State(format!(
                "the episode ended ({}); call reset before step",
                o.as_str()
            )));
        }
        let a = [action[0].clamp(-1.0, 1.0), action[1].clamp(-1.0, 1.0)];
        let p = &self.config.physics;
        if p.enable_wind && !self.lander.leg_contacts().iter().any(|c| *c) {
            let wave = |i: i64| {
                ((0.02 * i as f64).sin() + (std::f64::consts::PI * 0.01 * i as f64).sin()).tanh()
            };
            let wind = wave(self.wind_idx) * p.wind_power;
            let torque = wave(self.torque_idx) * p.turbulence_power;
            self.wind_idx += 1;
            self.torque_idx += 1;
            self.lander.add_force([wind, 0.0], torque);
        }
        let disp = self.draw_dispersion();
        self.engine = self.lander.fire_engines(a, disp);
        self.lander.step();
        self.steps += 1;
        self.time = self.steps as f64 / FPS;
        self.state = self.lander.state();
        self.advance_obstacles(1.0 / FPS);

        let outcome = self.detect();
        let r = &self.config.reward;
        let shaping = self.shaping(&self.state);
        let mut reward = shaping
            - self.prev_shaping
            - r.main_fuel * self.engine[0]
            - r.side_fuel * self.engine[1].abs();
        self.prev_shaping = shaping;
        match outcome {
            Some(Outcome::Success) => reward = r.success,
            Some(_) => reward = r.crash,
            None => {}
        }
        self.done = outcome;
        Ok(StepOutcome {
            state: self.state,
            reward,
            outcome,
            engine: self.engine,
        })
    }

    fn touches_obstacle(&self) -> bool {
        if self.layout.obstacles.is_empty() && self.moving.is_none() {
            return false;
        }
        let hull = self.lander.hull_world();
        let legs = self.lander.legs_world();
        self.obstacles_iter().any(|c| {
            point_polygon_distance(c.center, &hull) <= c.radius
                || legs
                    .iter()
                    .any(|l| point_polygon_distance(c.center, l) <= c.radius)
        })
    }

    fn detect(&self) -> Option<Outcome> {
        let s = &self.state;
        let [x0, x1, y0, y1] = self.layout.bounds;
        if self.touches_obstacle() {
            Some(Outcome::CrashObstacle)
        } else if self.lander.hull_touches_ground() {
            Some(Outcome::CrashGround)
        } else if s[0] >= self.layout.finish_x {
            Some(Outcome::Success)
        } else if s[0] < x0 || s[0] > x1 || s[1] < y0 || s[1] > y1 {
            Some(Outcome::OutOfBounds)
        } else {
            None
        }
    }

    /// Hull state after the last reset/step.
    pub fn state(&self) -> State {
        self.state
    }

    /// Seconds since the episode started.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps since the episode started.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// `Some` once the episode has ended.
    pub fn outcome(&self) -> Option<Outcome> {
        self.done
    }

    /// Engine command applied in the last step ([0, 0] after a reset).
    pub fn engine(&self) -> [f64; 2] {
        self.engine
    }

    /// Whether each leg touches the ground, [left, right].
    pub fn leg_contacts(&self) -> [bool; 2] {
        self.lander.leg_contacts()
    }

    /// Obstacles now in the world (static ones first, then the moving one).
    pub fn obstacles(&self) -> Vec<Circle> {
        self.obstacles_iter().copied().collect()
    }

    /// Ground, bounds and obstacles with their current velocities.
    pub fn safety_context(&self) -> SafetyContext {
        SafetyContext {
            legs_crash: false,
            ground_y: self.layout.ground_y,
            bounds: self.layout.bounds,
            obstacles: self.obstacles(),
        }
    }

    /// The obstacle whose surface is closest to the hull's centre of mass now
    /// (the rule of [`crate::scene::nearest`]); None without obstacles.
    pub fn nearest_obstacle(&self) -> Option<Circle> {
        let s = self.state();
        crate::scene::nearest(self.obstacles_iter(), [s[0], s[1]], 0.0).map(|(c, _)| *c)
    }

    /// Distance from the hull polygon to the nearest obstacle surface (m);
    /// infinite without obstacles, negative when overlapping.
    pub fn clearance(&self) -> f64 {
        let hull = self.lander.hull_world();
        self.obstacles_iter()
            .map(|c| point_polygon_distance(c.center, &hull) - c.radius)
            .fold(f64::INFINITY, f64::min)
    }

    /// The underlying rapier model (for renderers and tests).
    pub fn lander(&self) -> &Lander {
        &self.lander
    }
}
