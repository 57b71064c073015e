//! Recorded stepping: one env step (optionally under a [`SharedController`])
//! plus the trajectory bookkeeping of the study, in one call.
//!
//! The study's loop (Python `sasc.operators.trial.fly_layout`) used to cross
//! into Rust twice per step (`decide`, then `step`) and build a context dict,
//! numpy arrays and a 9-tuple each time, then copy them into its own arrays.
//! [`Recorder::step`] does the same work — the controller decides on the
//! state and safety context *before* the step, exactly as
//! `sasc.control.SharedControl` does, then the env steps with the applied
//! action — and appends everything the trajectory file needs, so a caller
//! crosses the language boundary once per step and once per episode.

use crate::env::{LanderEnv, Outcome};
use crate::error::{Result, SascError};
use crate::lander::FPS;
use crate::limits::{ensure_count, MAX_RECORD_STEPS};
use crate::scene::{Action, State};
use crate::shared::SharedController;

/// What one recorded step hands back to the operator's loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedStep {
    /// State after the step.
    pub state: State,
    /// Episode time after the step (s).
    pub time: f64,
    /// `Some` when the step ended the episode.
    pub outcome: Option<Outcome>,
    /// Neither leg touches the ground after the step.
    pub airborne: bool,
    /// The action the env was stepped with (the operator's own input under
    /// user-only control, the allocator's output under shared control).
    pub u: Action,
}

/// The trajectory of one episode as it is flown (`docs/CONTRACTS.md`,
/// "Study storage"), plus the env's per-step clearance.
///
/// Row `k` of the per-step arrays (`u_h`, `u_a`, `u`, `mode`) is the step
/// from state `k` to state `k + 1`. Under user-only control `u_a` is NaN and
/// `mode` is 0 (accepted).
#[derive(Debug, Clone, Default)]
pub struct Recorder {
    max_steps: usize,
    t: Vec<f64>,
    states: Vec<f64>,
    u_h: Vec<f64>,
    u_a: Vec<f64>,
    u: Vec<f64>,
    mode: Vec<i8>,
    clearance: Vec<f64>,
    /// Flat obstacle rows (cx, cy, r, vx, vy) of every recorded instant.
    obstacles: Vec<f64>,
    /// Obstacles at each instant (`t.len()` entries).
    obstacle_counts: Vec<usize>,
}

impl Recorder {
    /// An empty recorder; call [`Recorder::start`] before stepping.
    pub fn new() -> Recorder {
        Recorder::default()
    }

    /// Starts a new episode record at the env's current (just reset) instant.
    /// At most `max_steps` steps may be recorded, 1 ..= [`MAX_RECORD_STEPS`]
    /// (checked, and the buffers reserved fallibly, before anything changes).
    pub fn start(&mut self, env: &LanderEnv, max_steps: usize) -> Result<()> {
        ensure_count("max_steps", max_steps, 1, MAX_RECORD_STEPS).map_err(|_| {
            SascError::arg(
                "max_steps",
                format!(
                    "an integer in 1..={MAX_RECORD_STEPS} (sasc.limits max_record_steps: {:.1} h at {FPS} Hz)",
                    MAX_RECORD_STEPS as f64 / FPS / 3600.0
                ),
                max_steps.to_string(),
            )
        })?;
        self.max_steps = max_steps;
        for v in [
            &mut self.t,
            &mut self.states,
            &mut self.u_h,
            &mut self.u_a,
            &mut self.u,
            &mut self.clearance,
            &mut self.obstacles,
        ] {
            v.clear();
        }
        self.mode.clear();
        self.obstacle_counts.clear();
        let oom = |_| {
            SascError::arg(
                "max_steps",
                "a record that fits in memory",
                max_steps.to_string(),
            )
        };
        self.t.try_reserve(max_steps + 1).map_err(oom)?;
        self.states.try_reserve(6 * (max_steps + 1)).map_err(oom)?;
        self.clearance.try_reserve(max_steps + 1).map_err(oom)?;
        self.push_instant(env);
        Ok(())
    }

    fn push_instant(&mut self, env: &LanderEnv) {
        self.t.push(env.time());
        self.states.extend_from_slice(&env.state());
        self.clearance.push(env.clearance());
        let obs = env.obstacles();
        for c in &obs {
            self.obstacles.extend_from_slice(&[
                c.center[0],
                c.center[1],
                c.radius,
                c.velocity[0],
                c.velocity[1],
            ]);
        }
        self.obstacle_counts.push(obs.len());
    }

    /// Steps `env` once with the operator's input `u_h` and records the step.
    ///
    /// With a `controller`, it decides on the env's state and safety context
    /// before the step and the env applies its `u`; without one the env
    /// applies `u_h` itself (the env clips it to [-1, 1]).
    ///
    /// Errors: `State` when the record is full or not started (the env is
    /// left untouched), and whatever `decide` or `LanderEnv::step` reject.
    pub fn step(
        &mut self,
        env: &mut LanderEnv,
        controller: Option<&mut SharedController>,
        u_h: Action,
    ) -> Result<RecordedStep> {
        if self.t.is_empty() {
            return Err(SascError::State(
                "call Recorder::start before Recorder::step".into(),
            ));
        }
        if self.n_steps() >= self.max_steps {
            return Err(SascError::State(format!(
                "the record is full ({} steps)",
                self.max_steps
            )));
        }
        let (u, u_a, mode) = match controller {
            Some(c) => {
                let d = c.decide(&env.state(), &env.safety_context(), u_h)?;
                (d.u, d.u_a, d.mode.code() as i8)
            }
            None => (u_h, [f64::NAN; 2], 0),
        };
        let r = env.step(u)?;
        self.u_h.extend_from_slice(&u_h);
        self.u_a.extend_from_slice(&u_a);
        self.u.extend_from_slice(&u);
        self.mode.push(mode);
        self.push_instant(env);
        let legs = env.leg_contacts();
        Ok(RecordedStep {
            state: r.state,
            time: env.time(),
            outcome: r.outcome,
            airborne: !(legs[0] || legs[1]),
            u,
        })
    }

    /// Steps recorded so far (T).
    pub fn n_steps(&self) -> usize {
        self.mode.len()
    }

    /// Times (T+1).
    pub fn t(&self) -> &[f64] {
        &self.t
    }

    /// States, row-major (T+1, 6).
    pub fn states(&self) -> &[f64] {
        &self.states
    }

    /// Operator inputs, row-major (T, 2).
    pub fn u_h(&self) -> &[f64] {
        &self.u_h
    }

    /// Autonomy inputs, row-major (T, 2); NaN under user-only control.
    pub fn u_a(&self) -> &[f64] {
        &self.u_a
    }

    /// Applied actions, row-major (T, 2).
    pub fn u(&self) -> &[f64] {
        &self.u
    }

    /// Mode codes (T): 0 accepted, 1 blocked, 2 replaced.
    pub fn mode(&self) -> &[i8] {
        &self.mode
    }

    /// The env's hull-to-obstacle clearance at each instant (T+1).
    pub fn clearance(&self) -> &[f64] {
        &self.clearance
    }

    /// Obstacles of every instant as `(K, flat)`: a row-major (T+1, K, 5)
    /// array, NaN-padded, with `K` the most obstacles seen at once.
    pub fn padded_obstacles(&self) -> (usize, Vec<f64>) {
        let k = self.obstacle_counts.iter().copied().max().unwrap_or(0);
        let mut out = vec![f64::NAN; self.obstacle_counts.len() * k * 5];
        let mut src = 0;
        for (i, &n) in self.obstacle_counts.iter().enumerate() {
            let dst = i * k * 5;
            out[dst..dst + n * 5].copy_from_slice(&self.obstacles[src..src + n * 5]);
            src += n * 5;
        }
        (k, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::EnvConfig;
    use crate::layout::Layout;

    #[test]
    fn user_only_record_matches_plain_steps() {
        let mut a = LanderEnv::new(Layout::moving_obstacles(), EnvConfig::default()).unwrap();
        let mut b = LanderEnv::new(Layout::moving_obstacles(), EnvConfig::default()).unwrap();
        a.reset(5);
        b.reset(5);
        let mut rec = Recorder::new();
        rec.start(&a, 40).unwrap();
        for k in 0..40 {
            let u = [0.3, if k % 2 == 0 { 0.7 } else { -0.6 }];
            let r = rec.step(&mut a, None, u).unwrap();
            let s = b.step(u).unwrap();
            assert_eq!(r.state, s.state);
            assert_eq!(r.outcome, s.outcome);
            if r.outcome.is_some() {
                break;
            }
        }
        let n = rec.n_steps();
        assert_eq!(rec.t().len(), n + 1);
        assert_eq!(rec.states().len(), 6 * (n + 1));
        assert!(rec.u_a().iter().all(|v| v.is_nan()));
        assert!(rec.mode().iter().all(|&m| m == 0));
        let (k, obs) = rec.padded_obstacles();
        assert_eq!(obs.len(), (n + 1) * k * 5);
        assert_eq!(&rec.states()[6 * n..], &b.state()[..]);
    }

    #[test]
    fn full_or_unstarted_record_refuses_to_step() {
        let mut env = LanderEnv::new(Layout::open(), EnvConfig::default()).unwrap();
        env.reset(1);
        let mut rec = Recorder::new();
        assert!(rec.step(&mut env, None, [0.0, 0.0]).is_err());
        assert!(rec.start(&env, 0).is_err());
        rec.start(&env, 1).unwrap();
        rec.step(&mut env, None, [0.0, 0.0]).unwrap();
        let t = env.time();
        assert!(rec.step(&mut env, None, [0.0, 0.0]).is_err());
        assert_eq!(env.time(), t, "a refused step leaves the env untouched");
    }
}
