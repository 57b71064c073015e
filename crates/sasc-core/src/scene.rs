//! Plain data shared by the physics rooms and the autonomy rooms.
//!
//! The autonomy never sees rapier: it sees a [`State`] and a [`SafetyContext`]
//! (ground, world edges, circular obstacles with their velocities). The env
//! builds the context each step; any other system (e.g. Gymnasium's Box2D
//! lander through a state adapter) can build one too.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SascError};
use crate::limits::{ensure_abs, ensure_count, MAX_COORD, MAX_OBSTACLES, MAX_SPEED};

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
    /// Whether the circle moves (a static obstacle has zero velocity).
    #[inline(always)]
    pub fn is_moving(&self) -> bool {
        self.velocity != [0.0, 0.0]
    }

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
    /// Whether a leg touching anything (the ground included) is a crash, as
    /// in a world that lets only the hull-and-legs body fly free (e.g. the
    /// Box2D obstacle worlds). False: the legs may land, the hull touching
    /// is the crash (the sasc worlds, Gymnasium's lander).
    #[serde(default)]
    pub legs_crash: bool,
}

impl SafetyContext {
    /// Checks the context against `crate::limits`: finite coordinates within
    /// `MAX_COORD`, ordered bounds, obstacle radii in (0, `MAX_COORD`] (a
    /// negative radius would turn obstacle avoidance off) and speeds within
    /// `MAX_SPEED`. The error names the field and the obstacle.
    pub fn validate(&self) -> Result<()> {
        ensure_abs("context.ground_y", &[self.ground_y], MAX_COORD, " m")?;
        ensure_abs("context.bounds", &self.bounds, MAX_COORD, " m")?;
        let [x0, x1, y0, y1] = self.bounds;
        if !(x0 < x1 && y0 < y1) {
            return Err(SascError::arg(
                "context.bounds",
                "[x_min, x_max, y_min, y_max] with x_min < x_max and y_min < y_max",
                format!("{:?}", self.bounds),
            ));
        }
        ensure_count(
            "context.obstacles (count)",
            self.obstacles.len(),
            0,
            MAX_OBSTACLES,
        )?;
        for (i, c) in self.obstacles.iter().enumerate() {
            let name = |f: &str| format!("context.obstacles[{i}].{f}");
            ensure_abs(&name("center"), &c.center, MAX_COORD, " m")?;
            ensure_abs(&name("velocity"), &c.velocity, MAX_SPEED, " m/s")?;
            if !(c.radius > 0.0 && c.radius <= MAX_COORD) {
                return Err(SascError::arg(
                    &name("radius"),
                    format!("a radius in (0, {MAX_COORD}] m"),
                    format!("{:?}", c.radius),
                ));
            }
        }
        Ok(())
    }

    /// The obstacle whose surface is closest to `p` at time offset `dt`,
    /// with that clearance.
    pub fn nearest_obstacle(&self, p: [f64; 2], dt: f64) -> Option<(&Circle, f64)> {
        nearest(&self.obstacles, p, dt)
    }
}

/// The one nearest-obstacle rule: the circle whose surface is closest to `p`
/// at time offset `dt`, with that clearance; the first of equals.
pub fn nearest<'a>(
    circles: impl IntoIterator<Item = &'a Circle>,
    p: [f64; 2],
    dt: f64,
) -> Option<(&'a Circle, f64)> {
    circles
        .into_iter()
        .map(|c| (c, c.clearance(p, dt)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}
