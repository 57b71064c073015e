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
use crate::limits::{ensure_range, MAX_COORD, MAX_COST_WEIGHT};
use crate::scene::{SafetyContext, State};

/// Extra ground clearance (m) the ground barrier keeps where a leg's touch is
/// a crash ([`SafetyContext::legs_crash`]): the barrier is flat until close,
/// so the lander hovers with its feet a few tenths of a metre up, which is a
/// landing where legs may touch and a crash where they may not.
pub const LEGS_CRASH_ROOM: f64 = 1.0;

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
    /// Ground barrier length scale (m) at rest.
    pub ground_scale: f64,
    /// Extra ground scale per m/s of descent (s): `s = ground_scale +
    /// ground_speed_scale max(0, -vy)`. A falling lander feels the ground
    /// from further away (the order-8 barrier is flat until close). Default 0.
    pub ground_speed_scale: f64,
    /// World-edge barrier length scale (m); 0 disables the edge barriers.
    pub edge_scale: f64,
    /// Top-edge barrier length scale (m); 0 disables it. Wider than the
    /// side edges': in a low world (Box2D's, 10 m between ground and top)
    /// the 4 m barrier stopped a dodge over a crossing circle halfway, in
    /// its path; at 6 m the lander keeps lower and passes under it
    /// (docs/control.md, `top_scale`).
    pub top_scale: f64,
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

/// Obstacle barrier terms bounded below 1e-4 (relative to `barrier_weight`)
/// are skipped: far obstacles cost nothing to evaluate. (s / d)^n < 1e-4
/// holds for d > s * 10^(4/n); this table holds 10^(4/n) for n = 2..=16.
const NEGLIGIBLE_RATIO: [f64; 15] = [
    100.0,
    21.544346900318832,
    10.0,
    6.309573444801933,
    4.641588833612778,
    3.72759372031494,
    3.1622776601683795,
    2.7825594022071245,
    2.51188643150958,
    2.3101297000831598,
    2.154434690031884,
    2.0309176209047357,
    1.93069772888325,
    1.847849797422291,
    1.7782794100389228,
];

/// Default [`SafetyCost::ground_speed_scale`] (s): off. A speed-grown ground
/// scale made no difference to tell apart from noise in the full study
/// (docs/control.md, "Measured effect"), so the default keeps the plain
/// ground barrier.
const GROUND_SPEED_SCALE: f64 = 0.0;

/// x^n by squaring, inlined (`powi` is a libm call on the hot path).
#[inline(always)]
fn ipow(x: f64, n: i32) -> f64 {
    if n == 8 {
        // The default order, without the loop's branches.
        let x2 = x * x;
        let x4 = x2 * x2;
        return x4 * x4;
    }
    let (mut r, mut b, mut e) = (1.0, x, n as u32);
    while e > 0 {
        if e & 1 == 1 {
            r *= b;
        }
        b *= b;
        e >>= 1;
    }
    r
}

/// Clearance (m) from the lander's outline at pose (x, y, theta) to the
/// surface of `c` at time offset `t`, and its gradient w.r.t. (x, y, theta).
#[inline]
pub fn hull_clearance(pose: [f64; 3], c: &crate::scene::Circle, t: f64) -> (f64, [f64; 3]) {
    hull_clearance_sc(pose, pose[2].sin_cos(), c, t)
}

/// [`hull_clearance`] given (sin theta, cos theta): the nearest outline
/// point by squared distance, then one square root.
#[inline(always)]
pub fn hull_clearance_sc(
    pose: [f64; 3],
    (s, co): (f64, f64),
    c: &crate::scene::Circle,
    t: f64,
) -> (f64, [f64; 3]) {
    let centre = c.center_at(t);
    let (px, py) = (pose[0] - centre[0], pose[1] - centre[1]);
    let mut best = (f64::INFINITY, 0.0, 0.0, 0.0, 0.0);
    for b in BODY_POINTS {
        let (rx, ry) = (co * b[0] - s * b[1], s * b[0] + co * b[1]);
        let (dx, dy) = (px + rx, py + ry);
        let d2 = dx * dx + dy * dy;
        if d2 < best.0 {
            best = (d2, dx, dy, rx, ry);
        }
    }
    let (d2, dx, dy, rx, ry) = best;
    let dist = d2.sqrt();
    let n = dist.max(1e-9);
    // d(rx, ry)/dtheta = (-ry, rx).
    (dist - c.radius, [dx / n, dy / n, (-dx * ry + dy * rx) / n])
}

/// An obstacle's barrier term, prepared once per decision: its length scale
/// (which grows with its speed) and the centre distance beyond which the
/// term is negligible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleTerm {
    pub circle: crate::scene::Circle,
    /// Barrier length scale s (m).
    pub scale: f64,
    /// Centre distance (m) beyond which the term is below 1e-4 w.
    pub cutoff: f64,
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
            ground_speed_scale: GROUND_SPEED_SCALE,
            edge_scale: 4.0,
            top_scale: 6.0,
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
            ("ground_speed_scale", self.ground_speed_scale),
            ("edge_scale", self.edge_scale),
            ("top_scale", self.top_scale),
            ("body_radius", self.body_radius),
            ("ground_margin", self.ground_margin),
        ];
        for (n, v) in fields {
            ensure_range(n, v, 0.0, MAX_COST_WEIGHT, "")?;
        }
        if !(self.min_clearance.is_finite()
            && self.min_clearance > 0.0
            && self.min_clearance <= MAX_COORD)
        {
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
        let v = self.barrier_weight * ipow(r, n);
        let dv = -(n as f64) * v / de;
        if d >= self.min_clearance {
            (v, dv)
        } else {
            (v + dv * (d - self.min_clearance), dv)
        }
    }

    /// The barrier term of obstacle `c`.
    #[inline]
    pub fn obstacle_term(&self, c: &crate::scene::Circle) -> ObstacleTerm {
        let speed = (c.velocity[0] * c.velocity[0] + c.velocity[1] * c.velocity[1]).sqrt();
        let scale = self.obstacle_scale + self.obstacle_speed_scale * speed;
        let far = NEGLIGIBLE_RATIO[(self.order - 2).clamp(0, 14) as usize];
        let reach = if self.hull {
            HULL_EXTENT
        } else {
            self.body_radius
        };
        ObstacleTerm {
            circle: *c,
            scale,
            cutoff: c.radius + reach + scale * far,
        }
    }

    /// The obstacle terms of `ctx`, into `out` (reused buffer).
    pub fn prepare(&self, ctx: &SafetyContext, out: &mut Vec<ObstacleTerm>) {
        out.clear();
        out.extend(ctx.obstacles.iter().map(|c| self.obstacle_term(c)));
    }

    /// Cost l(x, t) at horizon time offset `t` (s) and its gradient dl/dx.
    #[inline]
    pub fn eval_grad(&self, x: &State, t: f64, ctx: &SafetyContext, grad: &mut [f64; 6]) -> f64 {
        let terms = ctx.obstacles.iter().map(|c| self.obstacle_term(c));
        self.eval_terms(x, None, t, ctx, terms, [0.0, 0.0], grad)
    }

    /// [`Self::eval_grad`] with the obstacle terms of [`Self::prepare`] and
    /// `sc` = (sin theta, cos theta) of `x`, which the horizon loop shares
    /// with the model step.
    #[inline]
    /// `v_ref` is the velocity the vx, vy terms pull towards (zero but for
    /// the stabilising nominal's obstacle dodge, see `sac::plan_dodge`).
    #[allow(clippy::too_many_arguments)]
    pub fn eval_grad_prepared(
        &self,
        x: &State,
        sc: (f64, f64),
        t: f64,
        ctx: &SafetyContext,
        terms: &[ObstacleTerm],
        v_ref: [f64; 2],
        grad: &mut [f64; 6],
    ) -> f64 {
        self.eval_terms(x, Some(sc), t, ctx, terms.iter().copied(), v_ref, grad)
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn eval_terms(
        &self,
        x: &State,
        mut trig: Option<(f64, f64)>,
        t: f64,
        ctx: &SafetyContext,
        terms: impl Iterator<Item = ObstacleTerm>,
        v_ref: [f64; 2],
        grad: &mut [f64; 6],
    ) -> f64 {
        let (wt, wx, wy, wo) = (self.w_theta, self.w_vx, self.w_vy, self.w_omega);
        let (ex, ey) = (x[3] - v_ref[0], x[4] - v_ref[1]);
        let mut l = (wt * x[2]) * (wt * x[2])
            + (wx * ex) * (wx * ex)
            + (wy * ey) * (wy * ey)
            + (wo * x[5]) * (wo * x[5]);
        *grad = [
            0.0,
            0.0,
            2.0 * wt * wt * x[2],
            2.0 * wx * wx * ex,
            2.0 * wy * wy * ey,
            2.0 * wo * wo * x[5],
        ];
        // Every obstacle at its predicted position (summed, so that a gap
        // between two obstacles has its minimum in the middle); far ones
        // (beyond the term's cutoff) are skipped.
        for term in terms {
            let c = &term.circle;
            let centre = c.center_at(t);
            let (dxp, dyp) = (x[0] - centre[0], x[1] - centre[1]);
            let d2 = dxp * dxp + dyp * dyp;
            if d2 > term.cutoff * term.cutoff {
                continue;
            }
            if self.hull {
                let sc = *trig.get_or_insert_with(|| x[2].sin_cos());
                let (d, g) = hull_clearance_sc([x[0], x[1], x[2]], sc, c, t);
                let (v, dv) = self.barrier(d, term.scale);
                l += v;
                grad[0] += dv * g[0];
                grad[1] += dv * g[1];
                grad[2] += dv * g[2];
            } else {
                let dist = d2.sqrt().max(1e-9);
                let clear = dist - c.radius;
                let (v, dv) = self.barrier(clear - self.body_radius, term.scale);
                l += v;
                grad[0] += dv * dxp / dist;
                grad[1] += dv * dyp / dist;
            }
        }
        let descent = (-x[4]).max(0.0);
        let gs = self.ground_scale + self.ground_speed_scale * descent;
        let room = if ctx.legs_crash { LEGS_CRASH_ROOM } else { 0.0 };
        let (v, dv) = self.barrier(x[1] - ctx.ground_y - self.ground_margin - room, gs);
        l += v;
        grad[1] += dv;
        if descent > 0.0 && gs > 0.0 {
            // The barrier is proportional to s^order in both of its regimes.
            grad[4] -= self.ground_speed_scale * self.order as f64 * v / gs;
        }
        let [x_min, x_max, _, y_max] = ctx.bounds;
        let r = self.body_radius;
        if self.edge_scale > 0.0 {
            let (v, dv) = self.barrier(x[0] - x_min - r, self.edge_scale);
            l += v;
            grad[0] += dv;
            let (v, dv) = self.barrier(x_max - x[0] - r, self.edge_scale);
            l += v;
            grad[0] -= dv;
        }
        if self.top_scale > 0.0 {
            let (v, dv) = self.barrier(y_max - x[1] - r, self.top_scale);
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
            legs_crash: false,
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
        let speed = SafetyCost {
            ground_speed_scale: 0.35,
            ..SafetyCost::default()
        };
        for c in [SafetyCost::default(), speed] {
            check_gradient(&c);
        }
    }

    fn check_gradient(c: &SafetyCost) {
        let cx = ctx();
        for (x, t) in [
            ([0.5, 4.0, 0.2, 0.3, -0.4, 0.1], 0.3),
            ([-8.2, 1.0, -0.1, 1.0, 0.2, -0.5], 0.0),
            ([1.0, 4.5, 0.0, 0.0, 0.0, 0.0], 0.8), // deep inside the floor region
            ([6.0, 1.5, 0.1, 0.5, -3.0, 0.2], 0.0), // descending fast near the ground
            ([6.0, 0.65, 0.0, 0.0, -2.0, 0.0], 0.0), // ... inside its linear floor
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

    #[test]
    fn top_edge_has_its_own_scale() {
        // 5 m below the top, 100 m from either side: the top barrier acts
        // with the top scale (the side ones are ~1e-11), and 0 switches
        // only it off.
        let cx = SafetyContext {
            obstacles: vec![],
            bounds: [-100.0, 100.0, 0.0, 15.0],
            ..ctx()
        };
        let x = [0.0, 10.0, 0.0, 0.0, 0.0, 0.0];
        let mut c = SafetyCost {
            ground_scale: 0.0,
            ..SafetyCost::default()
        };
        let top = (6.0 / (15.0 - 10.0 - c.body_radius)).powi(8);
        assert!((c.eval(&x, 0.0, &cx) - top).abs() < 1e-9);
        c.top_scale = 0.0;
        assert!(c.eval(&x, 0.0, &cx) < 1e-9);
        c.edge_scale = 0.0;
        assert_eq!(c.eval(&x, 0.0, &cx), 0.0);
        c.top_scale = 6.0;
        assert!((c.eval(&x, 0.0, &cx) - top).abs() < 1e-12);
    }
}
