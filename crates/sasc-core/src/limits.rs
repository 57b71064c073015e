//! The documented limits of every number that crosses into sasc-core: one
//! home for each bound (docs/limits.md explains each; the binding exports them
//! to Python as `sasc._sasc.limits()`).
//!
//! They are generous: ten to a thousand times what the paper's worlds use, so
//! no sensible input is refused, while values that would overflow the
//! physics (f32 inside rapier), make episodes that never end, or ask for
//! more memory than a machine has are refused with an error naming the
//! argument. Allocation sizes are checked against them *before* allocating.

use crate::error::{Result, SascError};

/// Largest |coordinate| of any world point: layout bounds, ground, start
/// region, finish line, obstacle centres (m). The presets span ~40 m; rapier
/// computes in f32, which keeps millimetres up to ~1e4 m.
pub const MAX_COORD: f64 = 1.0e4;
/// Largest |linear velocity| of a state or obstacle (m/s); equals the
/// observation space's velocity bound.
pub const MAX_SPEED: f64 = 1.0e4;
/// Largest |angular velocity| of a state (rad/s); the observation bound.
pub const MAX_ANGULAR_SPEED: f64 = 1.0e4;
/// Largest |theta| of an initial state (rad): the observation space holds
/// [-pi, pi]; wrap larger angles before passing them.
pub const MAX_INITIAL_TILT: f64 = std::f64::consts::PI;
/// Largest |gravity| (m/s^2): ten times Gymnasium's 10.
pub const MAX_GRAVITY: f64 = 100.0;
/// Largest engine impulse scale (Gymnasium: main 13, side 0.6).
pub const MAX_ENGINE_POWER: f64 = 1.0e3;
/// Largest random initial force (N; Gymnasium: 1000).
pub const MAX_INITIAL_RANDOM: f64 = 1.0e5;
/// Largest wind force (N) and turbulence torque (N m) (Gymnasium: 15, 1.5).
pub const MAX_WIND: f64 = 1.0e3;
/// Largest |reward weight| (defaults are at most 100).
pub const MAX_REWARD_WEIGHT: f64 = 1.0e6;
/// Largest |cost weight| of the safety cost (defaults are at most 15).
pub const MAX_COST_WEIGHT: f64 = 1.0e6;
/// Range of a Koopman model's sampling period (s); the env's is 0.02.
pub const MODEL_DT_RANGE: [f64; 2] = [1.0e-4, 10.0];
/// Most steps one recorded episode may hold (`LanderCore.record_start`):
/// 1e6 steps = 5.5 h at 50 Hz, ~150 MB of trajectory.
pub const MAX_RECORD_STEPS: usize = 1_000_000;
/// Most envs in one `BatchEnv` (each rapier world takes tens of kB).
pub const MAX_BATCH_ENVS: usize = 16_384;
/// Most static obstacles in one layout or safety context.
pub const MAX_OBSTACLES: usize = 10_000;

/// All limits by name, for the binding and the docs.
pub fn all() -> Vec<(&'static str, f64)> {
    vec![
        ("max_coord", MAX_COORD),
        ("max_speed", MAX_SPEED),
        ("max_angular_speed", MAX_ANGULAR_SPEED),
        ("max_initial_tilt", MAX_INITIAL_TILT),
        ("max_gravity", MAX_GRAVITY),
        ("max_engine_power", MAX_ENGINE_POWER),
        ("max_initial_random", MAX_INITIAL_RANDOM),
        ("max_wind", MAX_WIND),
        ("max_reward_weight", MAX_REWARD_WEIGHT),
        ("max_cost_weight", MAX_COST_WEIGHT),
        ("min_model_dt", MODEL_DT_RANGE[0]),
        ("max_model_dt", MODEL_DT_RANGE[1]),
        ("max_record_steps", MAX_RECORD_STEPS as f64),
        ("max_batch_envs", MAX_BATCH_ENVS as f64),
        ("max_obstacles", MAX_OBSTACLES as f64),
    ]
}

/// Checks `lo <= v <= hi` (and finiteness); the error names `name`.
pub fn ensure_range(name: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(SascError::arg(
            name,
            format!("a finite value in [{lo}, {hi}]{unit}"),
            format!("{v:?}"),
        ))
    }
}

/// Checks `|v| <= max` for each value (and finiteness); names the index.
pub fn ensure_abs(name: &str, values: &[f64], max: f64, unit: &str) -> Result<()> {
    match values
        .iter()
        .position(|v| !(v.is_finite() && v.abs() <= max))
    {
        None => Ok(()),
        Some(i) => Err(SascError::arg(
            name,
            format!("finite values with |v| <= {max}{unit}"),
            format!("{:?} at index {i}", values[i]),
        )),
    }
}

/// Checks a count against its limit before anything is allocated for it.
pub fn ensure_count(name: &str, n: usize, lo: usize, hi: usize) -> Result<()> {
    if (lo..=hi).contains(&n) {
        Ok(())
    } else {
        Err(SascError::arg(
            name,
            format!("an integer in {lo}..={hi}"),
            n.to_string(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_argument() {
        assert!(ensure_range("g", 1e300, -1.0, 1.0, "")
            .unwrap_err()
            .to_string()
            .contains("`g`"));
        assert!(ensure_abs("v", &[0.0, f64::NAN], 1.0, "")
            .unwrap_err()
            .to_string()
            .contains("index 1"));
        assert!(ensure_count("n", 0, 1, 5).is_err());
        assert!(ensure_count("n", 5, 1, 5).is_ok());
    }
}
