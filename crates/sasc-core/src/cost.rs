//! The safety-only running cost of the paper's Section 4.2.2, with its
//! analytic gradient.
//!
//! l(x, t) = (w_theta theta)^2 + (w_vx vx)^2 + (w_vy vy)^2 + (w_omega omega)^2
//!         + barrier(nearest obstacle at time t) + barrier(ground) + barrier(edges)
//!
//! The paper writes the obstacle term as (x - o)^8, which *grows* away from
//! the obstacle. Here every barrier is the repelling polynomial of the same
//! order, b(d) = w (s / d)^8 of the clearance d (m) left after the body's
//! radius, with a length scale s (b = w at d = s). Obstacles are evaluated at
//! their predicted position at horizon time t (constant velocity). Below a
//! floor clearance the barrier continues linearly so its gradient still
//! pushes out instead of vanishing. No task information enters the cost: run
//! alone, the autonomy hovers.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SascError};
use crate::scene::{SafetyContext, State};

/// Weights and length scales of [`SafetyCost`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SafetyCost {
    /// Multiplier inside the square of theta (paper: 15).
    pub w_theta: f64,
    /// Multiplier inside the square of vx (paper: 1; default 3, see docs/control.md).
    pub w_vx: f64,
    /// Multiplier inside the square of vy (paper: 1; default 3).
    pub w_vy: f64,
    /// Multiplier inside the square of omega (paper: 10).
    pub w_omega: f64,
    /// Barrier weight w (cost at clearance = scale).
    pub barrier_weight: f64,
    /// Polynomial order of the barriers (paper: 8).
    pub order: i32,
    /// Obstacle barrier length scale s (m) of a static obstacle.
    pub obstacle_scale: f64,
    /// Extra obstacle scale per m/s of the obstacle's speed (s): a moving
    /// obstacle is felt from further away, `s = obstacle_scale +
    /// obstacle_speed_scale |v|` (a reaction time times the closing speed).
    pub obstacle_speed_scale: f64,
    /// Ground barrier length scale (m).
    pub ground_scale: f64,
    /// World-edge barrier length scale (m); 0 disables the edge barriers.
    pub edge_scale: f64,
    /// Radius of the body around its centre of mass (m), subtracted from
    /// obstacle and edge clearances.
    pub body_radius: f64,
    /// Height of the lowest point (legs) below the centre of mass (m),
    /// subtracted from the ground clearance.
    pub ground_margin: f64,
    /// Clearance below which barriers continue linearly (m).
    pub min_clearance: f64,
    /// Measure obstacle clearance from the lander's outline ([`BODY_POINTS`],
    /// rotated by theta) instead of from a disc of `body_radius` around the
    /// centre of mass. The outline is what touches an obstacle (a 1.97 m wide,
    /// 1.18 m tall hull with legs), and it makes the barrier depend on tilt.
    pub hull: bool,
}

/// The lander's outline relative to its centre of mass (m, upright): hull
/// corners, leg knees and feet (legs at rest), from the env's geometry
/// (docs/layouts.md: 1.97 m wide, 0.47 m above and 0.71 m below the centre).
pub const BODY_POINTS: [[f64; 2]; 10] = [
    [-0.467, 0.47],
    [0.467, 0.47],
    [-0.567, -0.097],
    [0.567, -0.097],
    [-0.567, -0.43],
    [0.567, -0.43],
    [-0.78, -0.57],
    [0.78, -0.57],
    [-0.985, -0.71],
    [0.985, -0.71],
];

/// Largest distance (m) of a [`BODY_POINTS`] point from the centre of mass:
/// the outline's clearance is at least the centre's clearance minus this.
pub const HULL_EXTENT: f64 = 1.2143;

/// Obstacle barrier terms bounded below this value (relative to
/// `barrier_weight`) are skipped: far obstacles cost nothing to evaluate.
const NEGLIGIBLE: f64 = 1e-4;

/// Clearance (m) from the lander's outline at pose (x, y, theta) to the
/// surface of `c` at time offset `t`, and its gradient w.r.t. (x, y, theta).
#[inline]
pub fn hull_clearance(pose: [f64; 3], c: &crate::scene::Circle, t: f64) -> (f64, [f64; 3]) {
    let centre = c.center_at(t);
    let (s, co) = pose[2].sin_cos();
    let mut best = (f64::INFINITY, [0.0; 3]);
    for b in BODY_POINTS {
        let (rx, ry) = (co * b[0] - s * b[1], s * b[0] + co * b[1]);
        let (dx, dy) = (pose[0] + rx - centre[0], pose[1] + ry - centre[1]);
        let dist = (dx * dx + dy * dy).sqrt();
        let d = dist - c.radius;
        if d < best.0 {
            let n = dist.max(1e-9);
            // d(rx, ry)/dtheta = (-ry, rx).
            best = (d, [dx / n, dy / n, (-dx * ry + dy * rx) / n]);
        }
    }
    best
}

impl Default for SafetyCost {
    fn default() -> Self {
        SafetyCost {
            w_theta: 15.0,
            w_vx: 3.0,
            w_vy: 3.0,
            w_omega: 10.0,
            barrier_weight: 1.0,
            order: 8,
            obstacle_scale: 0.6,
            obstacle_speed_scale: 0.35,
            ground_scale: 1.5,
            edge_scale: 6.0,
            body_radius: 0.6,
            ground_margin: 0.6,
            min_clearance: 0.1,
            hull: true,
        }
    }
}

impl SafetyCost {
    /// Checks that every weight is finite and non-negative and scales positive.
    pub fn validate(&self) -> Result<()> {
        let fields = [
            ("w_theta", self.w_theta),
            ("w_vx", self.w_vx),
            ("w_vy", self.w_vy),
            ("w_omega", self.w_omega),
            ("barrier_weight", self.barrier_weight),
            ("obstacle_scale", self.obstacle_scale),
            ("obstacle_speed_scale", self.obstacle_speed_scale),
            ("ground_scale", self.ground_scale),
            ("edge_scale", self.edge_scale),
            ("body_radius", self.body_radius),
            ("ground_margin", self.ground_margin),
        ];
        for (n, v) in fields {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SascError::arg(n, "a finite value >= 0", v.to_string()));
            }
        }
        if !(self.min_clearance.is_finite() && self.min_clearance > 0.0) {
            return Err(SascError::arg(
                "min_clearance",
                "a finite value > 0",
                self.min_clearance.to_string(),
            ));
        }
        if !(2..=16).contains(&self.order) {
            return Err(SascError::arg(
                "order",
                "an integer in 2..=16",
                self.order.to_string(),
            ));
        }
        Ok(())
    }

    /// Barrier value and derivative w.r.t. the clearance d.
    #[inline]
    fn barrier(&self, d: f64, scale: f64) -> (f64, f64) {
        if scale <= 0.0 || self.barrier_weight == 0.0 {
            return (0.0, 0.0);
        }
        let n = self.order;
        let de = d.max(self.min_clearance);
        let r = scale / de;
        let v = self.barrier_weight * r.powi(n);
        let dv = -(n as f64) * v / de;
        if d >= self.min_clearance {
            (v, dv)
        } else {
            (v + dv * (d - self.min_clearance), dv)
        }
    }

    /// Cost l(x, t) at horizon time offset `t` (s) and its gradient dl/dx.
    #[inline]
    pub fn eval_grad(&self, x: &State, t: f64, ctx: &SafetyContext, grad: &mut [f64; 6]) -> f64 {
        let (wt, wx, wy, wo) = (self.w_theta, self.w_vx, self.w_vy, self.w_omega);
        let mut l =
            (wt * x[2]).powi(2) + (wx * x[3]).powi(2) + (wy * x[4]).powi(2) + (wo * x[5]).powi(2);
        *grad = [
            0.0,
            0.0,
            2.0 * wt * wt * x[2],
            2.0 * wx * wx * x[3],
            2.0 * wy * wy * x[4],
            2.0 * wo * wo * x[5],
        ];
        // Every obstacle at its predicted position (summed, so that a gap
        // between two obstacles has its minimum in the middle).
        let p = [x[0], x[1]];
        for c in &ctx.obstacles {
            let speed = (c.velocity[0] * c.velocity[0] + c.velocity[1] * c.velocity[1]).sqrt();
            let scale = self.obstacle_scale + self.obstacle_speed_scale * speed;
            if self.hull {
                // Cheap bound first: the outline is within HULL_EXTENT of the centre.
                let centre = c.center_at(t);
                let (dxp, dyp) = (p[0] - centre[0], p[1] - centre[1]);
                let lb = (dxp * dxp + dyp * dyp).sqrt() - c.radius - HULL_EXTENT;
                if lb > 0.0 && (scale / lb).powi(self.order) < NEGLIGIBLE {
                    continue;
                }
                let (d, g) = hull_clearance([x[0], x[1], x[2]], c, t);
                let (v, dv) = self.barrier(d, scale);
                l += v;
                grad[0] += dv * g[0];
                grad[1] += dv * g[1];
                grad[2] += dv * g[2];
            } else {
                let centre = c.center_at(t);
                let (dxp, dyp) = (p[0] - centre[0], p[1] - centre[1]);
                let dist = (dxp * dxp + dyp * dyp).sqrt().max(1e-9);
                let clear = dist - c.radius;
                let (v, dv) = self.barrier(clear - self.body_radius, scale);
                l += v;
                grad[0] += dv * dxp / dist;
                grad[1] += dv * dyp / dist;
            }
        }
        let (v, dv) = self.barrier(x[1] - ctx.ground_y - self.ground_margin, self.ground_scale);
        l += v;
        grad[1] += dv;
        if self.edge_scale > 0.0 {
            let [x_min, x_max, _, y_max] = ctx.bounds;
            let r = self.body_radius;
            let (v, dv) = self.barrier(x[0] - x_min - r, self.edge_scale);
            l += v;
            grad[0] += dv;
            let (v, dv) = self.barrier(x_max - x[0] - r, self.edge_scale);
            l += v;
            grad[0] -= dv;
            let (v, dv) = self.barrier(y_max - x[1] - r, self.edge_scale);
            l += v;
            grad[1] -= dv;
        }
        l
    }

    /// Cost l(x, t) only.
    pub fn eval(&self, x: &State, t: f64, ctx: &SafetyContext) -> f64 {
        let mut g = [0.0; 6];
        self.eval_grad(x, t, ctx, &mut g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Circle;

    fn ctx() -> SafetyContext {
        SafetyContext {
            ground_y: 0.0,
            bounds: [-10.0, 10.0, 0.0, 15.0],
            obstacles: vec![Circle {
                center: [2.0, 5.0],
                radius: 1.0,
                velocity: [0.5, -0.3],
            }],
        }
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let c = SafetyCost::default();
        let cx = ctx();
        for (x, t) in [
            ([0.5, 4.0, 0.2, 0.3, -0.4, 0.1], 0.3),
            ([-8.2, 1.0, -0.1, 1.0, 0.2, -0.5], 0.0),
            ([1.0, 4.5, 0.0, 0.0, 0.0, 0.0], 0.8), // deep inside the floor region
        ] {
            let mut g = [0.0; 6];
            let l = c.eval_grad(&x, t, &cx, &mut g);
            assert!(l.is_finite());
            for j in 0..6 {
                let h = 1e-6 * (1.0 + x[j].abs());
                let (mut xp, mut xm) = (x, x);
                xp[j] += h;
                xm[j] -= h;
                let fd = (c.eval(&xp, t, &cx) - c.eval(&xm, t, &cx)) / (2.0 * h);
                // Round-off of the central difference grows with the cost's magnitude.
                let tol = 1e-5 * (1.0 + fd.abs()) + 1e-14 * l.abs() / h;
                assert!((fd - g[j]).abs() <= tol, "dim {j}: fd {fd} vs {}", g[j]);
            }
        }
    }

    #[test]
    fn barrier_repels() {
        let c = SafetyCost::default();
        let cx = ctx();
        let near = c.eval(&[2.0, 3.0, 0.0, 0.0, 0.0, 0.0], 0.0, &cx);
        let far = c.eval(&[-2.0, 8.0, 0.0, 0.0, 0.0, 0.0], 0.0, &cx);
        assert!(
            near > far,
            "cost must fall away from the obstacle: {near} vs {far}"
        );
        let low = c.eval(&[-5.0, 1.0, 0.0, 0.0, 0.0, 0.0], 0.0, &cx);
        assert!(low > far);
    }
}
