//! Plain data shared by the physics rooms and the autonomy rooms.
//!
//! The autonomy never sees rapier: it sees a [`State`] and a [`SafetyContext`]
//! (ground, world edges, circular obstacles with their velocities). The env
//! builds the context each step; any other system (e.g. Gymnasium's Box2D
//! lander through a state adapter) can build one too.

use serde::{Deserialize, Serialize};

/// Number of physical state variables: x, y, theta, vx, vy, omega.
pub const STATE_DIM: usize = 6;
/// Number of control inputs: main throttle, side throttle.
pub const ACTION_DIM: usize = 2;

/// Physical state `[x, y, theta, vx, vy, omega]` in metres, radians, seconds.
/// `x`, `y` are the hull's centre of mass; `theta = 0` is upright, positive
/// counter-clockwise.
pub type State = [f64; STATE_DIM];
/// Action `[main, side]`, each in `[-1, 1]` (Gymnasium's continuous mapping).
pub type Action = [f64; ACTION_DIM];

/// A circle in world coordinates, moving at constant velocity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    pub center: [f64; 2],
    pub radius: f64,
    /// Velocity in m/s; zero for static obstacles.
    #[serde(default)]
    pub velocity: [f64; 2],
}

impl Circle {
    /// Centre after `dt` seconds of constant-velocity motion.
    pub fn center_at(&self, dt: f64) -> [f64; 2] {
        [
            self.center[0] + self.velocity[0] * dt,
            self.center[1] + self.velocity[1] * dt,
        ]
    }

    /// Distance from `p` to the circle's surface (negative inside).
    pub fn clearance(&self, p: [f64; 2], dt: f64) -> f64 {
        let c = self.center_at(dt);
        ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt() - self.radius
    }
}

/// What the safety autonomy knows about the world at one instant.
/// It holds no task information: no finish line, no goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SafetyContext {
    /// Height of the ground surface (m).
    pub ground_y: f64,
    /// World edges `[x_min, x_max, y_min, y_max]` (m); leaving them fails a trial.
    pub bounds: [f64; 4],
    /// Obstacles currently in the world.
    pub obstacles: Vec<Circle>,
}

impl SafetyContext {
    /// The obstacle whose surface is closest to `p` at time offset `dt`,
    /// with that clearance.
    pub fn nearest_obstacle(&self, p: [f64; 2], dt: f64) -> Option<(&Circle, f64)> {
        self.obstacles
            .iter()
            .map(|c| (c, c.clearance(p, dt)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }
}
