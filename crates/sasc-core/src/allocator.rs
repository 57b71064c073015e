//! Safety-aware Maxwell's Demon Algorithm (Sa-MDA, paper Algorithm 1):
//!
//! ```text
//! if unsafe(state, environment): u = u_a          (Replaced)
//! elif <u_h, u_a> >= 0:          u = u_h          (Accepted)
//! else:                          u = 0            (Blocked)
//! ```
//!
//! `unsafe` is an [`UnsafePredicate`]: static limits (clearance to the nearest
//! obstacle, height above ground, distance to the world edges, tilt), and
//! optionally the same limits checked along a look-ahead on the learned model
//! with the operator's input held. Cutting the engines on disagreement (u = 0)
//! is the paper's rule and the default; [`OnDisagree`] offers alternatives.

use serde::{Deserialize, Serialize};

use crate::cost::{hull_clearance_sc, BODY_POINTS, HULL_EXTENT};
use crate::error::{Result, SascError};
use crate::koopman::{KoopmanModel, ModelInput, Workspace};
use crate::sac::action_to_engine;
use crate::scene::{Action, Circle, SafetyContext, State};

/// Who decided the applied action. Integer codes 0, 1, 2 (trajectory files).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The operator's input was applied.
    Accepted = 0,
    /// The operator's input disagreed with the autonomy and was blocked.
    Blocked = 1,
    /// The state was unsafe; the autonomy's input was applied.
    Replaced = 2,
}

impl Mode {
    /// `"accepted"`, `"blocked"` or `"replaced"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Accepted => "accepted",
            Mode::Blocked => "blocked",
            Mode::Replaced => "replaced",
        }
    }
    /// Integer code 0, 1, 2.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// Why a decision was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reason {
    /// Safe, and <u_h, u_a> >= 0.
    Agree,
    /// Safe, but <u_h, u_a> < 0.
    Disagree,
    ObstacleNear,
    GroundNear,
    EdgeNear,
    Tilt,
    PredictedObstacle,
    PredictedGround,
    PredictedEdge,
    PredictedTilt,
    /// The backup (the autonomy's stabilising feedback) taking over after the
    /// operator's input could not keep the hull off an obstacle, the ground
    /// or an edge (see [`UnsafePredicate::recover`]).
    UnrecoverableObstacle,
    UnrecoverableGround,
    UnrecoverableEdge,
    /// The backup's predicted hull tilting past
    /// [`UnsafePredicate::recover_tilt`].
    UnrecoverableTilt,
}

impl Reason {
    /// Short snake_case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Reason::Agree => "agree",
            Reason::Disagree => "disagree",
            Reason::ObstacleNear => "obstacle_near",
            Reason::GroundNear => "ground_near",
            Reason::EdgeNear => "edge_near",
            Reason::Tilt => "tilt",
            Reason::PredictedObstacle => "predicted_obstacle",
            Reason::PredictedGround => "predicted_ground",
            Reason::PredictedEdge => "predicted_edge",
            Reason::PredictedTilt => "predicted_tilt",
            Reason::UnrecoverableObstacle => "unrecoverable_obstacle",
            Reason::UnrecoverableGround => "unrecoverable_ground",
            Reason::UnrecoverableEdge => "unrecoverable_edge",
            Reason::UnrecoverableTilt => "unrecoverable_tilt",
        }
    }

    fn predicted(self) -> Self {
        match self {
            Reason::ObstacleNear => Reason::PredictedObstacle,
            Reason::GroundNear => Reason::PredictedGround,
            Reason::EdgeNear => Reason::PredictedEdge,
            Reason::Tilt => Reason::PredictedTilt,
            r => r,
        }
    }
}

/// The first six [`BODY_POINTS`] are the hull's corners (its touching the
/// ground is the crash), the rest the legs' knees and feet.
const HULL_POINTS: usize = 6;
/// A predicted leg touch-down sinking slower than [`LAND_SPEED`] (m/s),
/// sliding slower than [`LAND_SLIDE`] (m/s) and more upright than
/// [`LAND_TILT`] (rad) is a landing: the legs take it, the hull stays off
/// the ground. Faster, sliding or more tilted, the hull follows (a skimming
/// touch at speed folds the legs). 1.5 m/s and 2 m/s (Gymnasium's heuristic
/// pilot's touch-downs) let more crashes through on development seeds.
const LAND_SPEED: f64 = 1.0;
const LAND_SLIDE: f64 = 1.0;
const LAND_TILT: f64 = 0.3;

/// An env action in `model`'s input space.
#[inline]
fn model_input(model: &KoopmanModel, u: &Action) -> Action {
    match model.input() {
        ModelInput::Action => *u,
        ModelInput::Engine => action_to_engine(u),
    }
}

/// What a predicted state meets.
enum Contact {
    Clear,
    Landed,
    Hit(Reason),
}

/// Default [`UnsafePredicate::edge_tilt`] (rad) and its reach (m).
const EDGE_TILT: Option<f64> = Some(0.35);
const EDGE_TILT_DISTANCE: f64 = 4.0;

/// When the state counts as unsafe. Each limit can be disabled with `None`;
/// the enabled ones are OR-combined.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct UnsafePredicate {
    /// Unsafe if the centre of mass is closer than this to an obstacle's
    /// surface (m) — the paper's predicate (default off: see
    /// `obstacle_clearance`).
    pub obstacle_distance: Option<f64>,
    /// Unsafe if the lander's outline ([`crate::cost::BODY_POINTS`], rotated
    /// by theta) is closer than this to an obstacle's surface (m). In the
    /// passage the centre is never more than 1.3 m from a surface, so a
    /// centre-distance predicate takes the gap away from the operator.
    pub obstacle_clearance: Option<f64>,
    /// Unsafe if the centre of mass is lower than this above the ground (m).
    pub ground_distance: Option<f64>,
    /// Unsafe if the centre of mass is closer than this to a world edge (m).
    pub edge_distance: Option<f64>,
    /// Unsafe if |theta| exceeds this (rad).
    pub tilt: Option<f64>,
    /// Unsafe if the hull is tilted more than this (rad) so that its main
    /// engine pushes towards a side edge closer than `edge_tilt_distance`
    /// (theta > 0 pushes towards x_min). Tilted into a near edge, the
    /// autonomy has no good move left at the plain tilt limit: main thrust
    /// drives it into the edge, no thrust drops it (docs/control.md).
    pub edge_tilt: Option<f64>,
    /// Reach (m) of [`Self::edge_tilt`] from a side edge.
    pub edge_tilt_distance: f64,
    /// Also check the limits along this look-ahead (s) on the model with the
    /// operator's input held; 0 disables.
    #[serde(with = "crate::options::zero_is_off")]
    pub lookahead: f64,
    /// Look-ahead (s) for the obstacle limits only (obstacles move during it);
    /// a dodge of a crossing obstacle takes about a second, longer than is
    /// useful for the ground/edge/tilt limits with the input held. With
    /// [`Self::recover`] on, it checks moving obstacles only.
    #[serde(with = "crate::options::zero_is_off")]
    pub obstacle_lookahead: f64,
    /// Recoverability (a backup-controller safety filter, in the spirit of
    /// Wabersich & Zeilinger's predictive safety filter and Gurriet & Ames'
    /// backup CBFs): the action the allocator would apply is held for this
    /// long (s) on the model, then the autonomy's stabilising feedback takes
    /// over for `recover_horizon`; unsafe if along the way the hull comes
    /// within `recover_margin` of an obstacle (moving at its velocity), the
    /// ground or a world edge. A slow upright leg touch-down ends the check
    /// as safe. None disables.
    pub recover: Option<f64>,
    /// How long (s) the backup must keep the lander clear.
    pub recover_horizon: f64,
    /// Clearance (m) the predicted hull keeps from obstacles, ground and
    /// edges (covers the model's prediction error).
    pub recover_margin: f64,
    /// Fly the backup on the commands the engines can produce (main off or
    /// at least half thrust, side off or at least half), as the autonomy's
    /// applied action is; false: its fractional commands (their average
    /// effect, which a dead side engine does not deliver). With fractional
    /// commands the check certified fine attitude corrections the lander
    /// could not make, and fired too late near obstacles.
    pub recover_feasible: bool,
    /// The recoverability check also fails where the predicted hull tilts
    /// more than this (rad), or more than it is tilted now if that is more.
    /// The model is fitted on flight that stays near upright: past about
    /// 1 rad it gives the side engine several times the authority it has,
    /// so it certified a spinning hull as recoverable until no rescue was
    /// left (docs/control.md). None disables.
    pub recover_tilt: Option<f64>,
}

impl Default for UnsafePredicate {
    fn default() -> Self {
        UnsafePredicate {
            obstacle_distance: None,
            obstacle_clearance: Some(0.4),
            // Ground, edges and tilt are left to the recoverability check:
            // fixed limits there held racing pilots back until their time ran
            // out (docs/control.md, "Recoverability").
            ground_distance: None,
            edge_distance: None,
            tilt: None,
            edge_tilt: EDGE_TILT,
            edge_tilt_distance: EDGE_TILT_DISTANCE,
            lookahead: 0.0,
            obstacle_lookahead: 1.0,
            recover: Some(0.2),
            recover_horizon: 2.5,
            recover_margin: 0.25,
            recover_feasible: true,
            recover_tilt: Some(0.8),
        }
    }
}

impl UnsafePredicate {
    /// The paper's static predicate: distance to the nearest obstacle only.
    pub fn paper(distance: f64) -> Self {
        UnsafePredicate {
            obstacle_distance: Some(distance),
            obstacle_clearance: None,
            ground_distance: None,
            edge_distance: None,
            tilt: None,
            edge_tilt: None,
            edge_tilt_distance: EDGE_TILT_DISTANCE,
            lookahead: 0.0,
            obstacle_lookahead: 0.0,
            recover: None,
            recover_tilt: None,
            ..Self::default()
        }
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        for (n, v) in [
            ("obstacle_distance", self.obstacle_distance),
            ("obstacle_clearance", self.obstacle_clearance),
            ("ground_distance", self.ground_distance),
            ("edge_distance", self.edge_distance),
            ("tilt", self.tilt),
            ("edge_tilt", self.edge_tilt),
            ("recover", self.recover),
        ] {
            if let Some(v) = v {
                if !v.is_finite() {
                    return Err(SascError::arg(n, "a finite value or None", v.to_string()));
                }
            }
        }
        if !(self.edge_tilt_distance.is_finite() && self.edge_tilt_distance >= 0.0) {
            return Err(SascError::arg(
                "edge_tilt_distance",
                "a finite value >= 0 m",
                self.edge_tilt_distance.to_string(),
            ));
        }
        if let Some(t) = self.recover_tilt {
            if !(t.is_finite() && t > 0.0) {
                return Err(SascError::arg(
                    "recover_tilt",
                    "a finite value > 0 rad or None",
                    t.to_string(),
                ));
            }
        }
        if !(self.recover_margin.is_finite() && self.recover_margin >= 0.0) {
            return Err(SascError::arg(
                "recover_margin",
                "a finite value >= 0 m",
                self.recover_margin.to_string(),
            ));
        }
        for (n, v) in [
            ("lookahead", self.lookahead),
            ("obstacle_lookahead", self.obstacle_lookahead),
            ("recover", self.recover.unwrap_or(0.0)),
            ("recover_horizon", self.recover_horizon),
        ] {
            if !(v.is_finite() && (0.0..=5.0).contains(&v)) {
                return Err(SascError::arg(n, "a value in [0, 5] s", v.to_string()));
            }
        }
        Ok(())
    }

    /// Obstacle limits of `x` at time offset `t` (obstacles moved by `t`);
    /// `sc` = (sin, cos) of x's theta. `moving_only`: skip static obstacles
    /// (the look-ahead: static ones are left to the recoverability check).
    #[inline]
    fn check_obstacles(
        &self,
        x: &State,
        sc: (f64, f64),
        t: f64,
        ctx: &SafetyContext,
        moving_only: bool,
    ) -> Option<Reason> {
        if let Some(d) = self.obstacle_distance {
            if let Some((_, c)) = ctx.nearest_obstacle([x[0], x[1]], t) {
                if c < d {
                    return Some(Reason::ObstacleNear);
                }
            }
        }
        if let Some(d) = self.obstacle_clearance {
            for c in &ctx.obstacles {
                if moving_only && !c.is_moving() {
                    continue;
                }
                // The outline is within HULL_EXTENT of the centre: skip far
                // obstacles (squared centre distance, no square root).
                let reach = c.radius + HULL_EXTENT + d;
                let o = c.center_at(t);
                let (dx, dy) = (x[0] - o[0], x[1] - o[1]);
                if reach > 0.0 && dx * dx + dy * dy >= reach * reach {
                    continue;
                }
                if hull_clearance_sc([x[0], x[1], x[2]], sc, c, t).0 < d {
                    return Some(Reason::ObstacleNear);
                }
            }
        }
        None
    }

    /// Static check of `x` at time offset `t` (obstacles moved by `t`).
    #[inline]
    pub fn check_static(&self, x: &State, t: f64, ctx: &SafetyContext) -> Option<Reason> {
        if let Some(r) = self.check_obstacles(x, x[2].sin_cos(), t, ctx, false) {
            return Some(r);
        }
        self.check_body(x, ctx)
    }

    /// Ground, edge and tilt limits of `x`.
    #[inline]
    fn check_body(&self, x: &State, ctx: &SafetyContext) -> Option<Reason> {
        if let Some(d) = self.ground_distance {
            if x[1] - ctx.ground_y < d {
                return Some(Reason::GroundNear);
            }
        }
        if let Some(d) = self.edge_distance {
            let [x0, x1, _, y1] = ctx.bounds;
            if x[0] - x0 < d || x1 - x[0] < d || y1 - x[1] < d {
                return Some(Reason::EdgeNear);
            }
        }
        if let Some(a) = self.tilt {
            if x[2].abs() > a {
                return Some(Reason::Tilt);
            }
        }
        if let Some(a) = self.edge_tilt {
            let (x0, x1, d) = (ctx.bounds[0], ctx.bounds[1], self.edge_tilt_distance);
            if (x[2] > a && x[0] - x0 < d) || (x[2] < -a && x1 - x[0] < d) {
                return Some(Reason::Tilt);
            }
        }
        None
    }

    /// Whether the obstacle look-ahead skips static obstacles: when the
    /// recoverability check runs, it judges them (the look-ahead with the
    /// input held took narrow gaps away from the operator); crossing
    /// obstacles stay in the look-ahead.
    #[inline]
    fn moving_lookahead(&self) -> bool {
        self.recover.is_some()
    }

    /// Full check: static now, then along the look-ahead with `u_h` held.
    pub fn check(
        &self,
        x: &State,
        ctx: &SafetyContext,
        u_h: &Action,
        model: &KoopmanModel,
        ws: &mut Workspace,
    ) -> Option<Reason> {
        if let Some(r) = self.check_static(x, 0.0, ctx) {
            return Some(r);
        }
        let dt = model.dt();
        let body_steps = (self.lookahead / dt).round() as usize;
        let obstacles = self.obstacle_distance.is_some() || self.obstacle_clearance.is_some();
        let relevant = if self.moving_lookahead() {
            ctx.obstacles.iter().any(Circle::is_moving)
        } else {
            !ctx.obstacles.is_empty()
        };
        let obst_steps = if obstacles && relevant {
            (self.obstacle_lookahead / dt).round() as usize
        } else {
            0
        };
        let steps = body_steps.max(obst_steps);
        if steps == 0 {
            return None;
        }
        let u = model_input(model, u_h);
        let mut xk = *x;
        let mut sc = x[2].sin_cos();
        for k in 1..=steps {
            xk = model.step_sc(&xk, sc, &u, ws);
            sc = xk[2].sin_cos();
            let t = k as f64 * dt;
            if k <= obst_steps {
                if let Some(r) = self.check_obstacles(&xk, sc, t, ctx, self.moving_lookahead()) {
                    return Some(r.predicted());
                }
            }
            if k <= body_steps {
                if let Some(r) = self.check_body(&xk, ctx) {
                    return Some(r.predicted());
                }
            }
        }
        None
    }
}

impl UnsafePredicate {
    /// Whether the hull at predicted state `x` (time offset `t`) comes within
    /// `recover_margin` of one of `obstacles`.
    #[inline(always)]
    fn meets_obstacle<'a>(
        &self,
        x: &State,
        sc: (f64, f64),
        t: f64,
        mut obstacles: impl Iterator<Item = &'a Circle>,
    ) -> bool {
        let m = self.recover_margin;
        obstacles.any(|c| {
            let reach = c.radius + HULL_EXTENT + m;
            let o = c.center_at(t);
            let (dx, dy) = (x[0] - o[0], x[1] - o[1]);
            dx * dx + dy * dy < reach * reach
                && hull_clearance_sc([x[0], x[1], x[2]], sc, c, t).0 < m
        })
    }

    /// What the hull at predicted state `x` (time offset `t`) meets.
    #[inline(always)]
    fn contact(&self, x: &State, (s, co): (f64, f64), t: f64, ctx: &SafetyContext) -> Contact {
        let m = self.recover_margin;
        if self.meets_obstacle(x, (s, co), t, ctx.obstacles.iter()) {
            return Contact::Hit(Reason::UnrecoverableObstacle);
        }
        let [x0, x1, _, y1] = ctx.bounds;
        if x[0] - x0 < m || x1 - x[0] < m || y1 - x[1] < m {
            return Contact::Hit(Reason::UnrecoverableEdge);
        }
        let (mut hull, mut legs) = (f64::INFINITY, f64::INFINITY);
        for (i, b) in BODY_POINTS.iter().enumerate() {
            let y = x[1] + s * b[0] + co * b[1];
            if i < HULL_POINTS {
                hull = hull.min(y);
            } else {
                legs = legs.min(y);
            }
        }
        if hull - ctx.ground_y < m {
            return Contact::Hit(Reason::UnrecoverableGround);
        }
        if ctx.legs_crash && legs - ctx.ground_y < m {
            return Contact::Hit(Reason::UnrecoverableGround);
        }
        if legs <= ctx.ground_y {
            return if !ctx.legs_crash
                && x[4] > -LAND_SPEED
                && x[3].abs() < LAND_SLIDE
                && x[2].abs() < LAND_TILT
            {
                Contact::Landed
            } else {
                Contact::Hit(Reason::UnrecoverableGround)
            };
        }
        Contact::Clear
    }

    /// The recoverability check ([`Self::recover`]): `u` (env action) held,
    /// then `backup` (model input space) until `recover_horizon`. Unsafe:
    /// the reason and the model step (from 1) of the first predicted
    /// contact (the later, the more time a rescue leaves); None if the hull
    /// stays clear or the lander lands.
    pub fn recover_contact<F: Fn(&State) -> Action>(
        &self,
        x: &State,
        ctx: &SafetyContext,
        u: &Action,
        model: &KoopmanModel,
        ws: &mut Workspace,
        backup: F,
    ) -> Option<(Reason, usize)> {
        let hold = self.recover?;
        let dt = model.dt();
        let n_hold = (hold / dt).round() as usize;
        let n = n_hold + (self.recover_horizon / dt).round() as usize;
        let u = model_input(model, u);
        let mut xk = *x;
        let mut sc = x[2].sin_cos();
        let tilt_cap = self
            .recover_tilt
            .map_or(f64::INFINITY, |t| t.max(x[2].abs()));
        for k in 1..=n {
            let uk = if k <= n_hold { u } else { backup(&xk) };
            xk = model.step_sc(&xk, sc, &uk, ws);
            sc = xk[2].sin_cos();
            if xk[2].abs() > tilt_cap {
                return Some((Reason::UnrecoverableTilt, k));
            }
            match self.contact(&xk, sc, k as f64 * dt, ctx) {
                Contact::Clear => {}
                Contact::Landed => {
                    // A touch-down ends the flight, not the check: the lander
                    // rests there while moving obstacles keep coming.
                    let moving = || ctx.obstacles.iter().filter(|c| c.is_moving());
                    return (k + 1..=n)
                        .find(|&j| self.meets_obstacle(&xk, sc, j as f64 * dt, moving()))
                        .map(|j| (Reason::UnrecoverableObstacle, j));
                }
                Contact::Hit(r) => return Some((r, k)),
            }
        }
        None
    }
}

/// What to apply when the state is safe but the inputs disagree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OnDisagree {
    /// u = 0 (the paper's rule; cuts the engines).
    Zero,
    /// u = u_a.
    Autonomy,
    /// u = u_h minus its component opposing u_a (so <u, u_a> = 0).
    Project,
}

impl OnDisagree {
    /// Parses `"zero"`, `"autonomy"` or `"project"`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "zero" => Ok(OnDisagree::Zero),
            "autonomy" => Ok(OnDisagree::Autonomy),
            "project" => Ok(OnDisagree::Project),
            _ => Err(SascError::arg(
                "on_disagree",
                "\"zero\", \"autonomy\" or \"project\"",
                format!("{s:?}"),
            )),
        }
    }
    /// Name as accepted by [`OnDisagree::parse`].
    pub fn as_str(self) -> &'static str {
        match self {
            OnDisagree::Zero => "zero",
            OnDisagree::Autonomy => "autonomy",
            OnDisagree::Project => "project",
        }
    }
}

/// What the autonomy applies when the state is unsafe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OnUnsafe {
    /// SAC's action (the paper).
    Autonomy,
    /// A rescue the recoverability check certifies: SAC's action, the
    /// backup's own command, or the backup's side command with full main
    /// thrust, each held for `recover` s and followed by the backup, in that
    /// order; the first one certified, else the one whose predicted first
    /// contact comes latest. SAC improves its nominal by one action of at
    /// most `max_duration`, which near the ground or in a narrow gap can
    /// leave the lander on its way into the contact the check foresaw.
    /// Needs `recover` (without it: SAC's action).
    Certified,
}

impl OnUnsafe {
    /// Name as serialised (`"autonomy"`, `"certified"`).
    pub fn as_str(self) -> &'static str {
        match self {
            OnUnsafe::Autonomy => "autonomy",
            OnUnsafe::Certified => "certified",
        }
    }
}

/// The Sa-MDA rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Allocator {
    pub on_disagree: OnDisagree,
    pub on_unsafe: OnUnsafe,
    /// With the certified rescue, two more candidates after the backup's:
    /// its main command, and full main, each with a full side command the
    /// way the backup turns (its small attitude corrections fall inside the
    /// side engine's dead zone, so a hull an operator has tilted stays tilted
    /// and drifts; docs/control.md). On a nearly upright hull they are taken
    /// only when certified.
    pub rescue_pulse: bool,
}

impl Default for Allocator {
    fn default() -> Self {
        Allocator {
            on_disagree: OnDisagree::Zero,
            on_unsafe: OnUnsafe::Certified,
            rescue_pulse: true,
        }
    }
}

impl Allocator {
    /// Applies Algorithm 1 given the predicate's verdict.
    #[inline]
    pub fn allocate(
        &self,
        unsafe_reason: Option<Reason>,
        u_h: &Action,
        u_a: &Action,
    ) -> (Action, Mode, Reason) {
        if let Some(r) = unsafe_reason {
            return (*u_a, Mode::Replaced, r);
        }
        let dot = u_h[0] * u_a[0] + u_h[1] * u_a[1];
        if dot >= 0.0 {
            return (*u_h, Mode::Accepted, Reason::Agree);
        }
        let u = match self.on_disagree {
            OnDisagree::Zero => [0.0, 0.0],
            OnDisagree::Autonomy => *u_a,
            OnDisagree::Project => {
                let n2 = u_a[0] * u_a[0] + u_a[1] * u_a[1];
                let c = dot / n2;
                [
                    (u_h[0] - c * u_a[0]).clamp(-1.0, 1.0),
                    (u_h[1] - c * u_a[1]).clamp(-1.0, 1.0),
                ]
            }
        };
        (u, Mode::Blocked, Reason::Disagree)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilted_into_a_near_edge_is_unsafe() {
        let p = UnsafePredicate::default();
        let ctx = SafetyContext {
            legs_crash: false,
            ground_y: 1.0,
            bounds: [0.0, 40.0, 0.0, 20.0],
            obstacles: vec![],
        };
        let at = |x: f64, theta: f64| p.check_static(&[x, 8.0, theta, 0.0, 0.0, 0.0], 0.0, &ctx);
        // theta > 0 pushes towards x_min: unsafe near the left edge only.
        assert_eq!(at(3.0, 0.45), Some(Reason::Tilt));
        assert_eq!(at(3.0, -0.45), None);
        assert_eq!(at(10.0, 0.45), None);
        assert_eq!(at(37.0, -0.45), Some(Reason::Tilt));
        assert_eq!(at(3.0, 0.3), None);
        let off = UnsafePredicate {
            edge_tilt: None,
            ..p
        };
        assert_eq!(
            off.check_static(&[3.0, 8.0, 0.45, 0.0, 0.0, 0.0], 0.0, &ctx),
            None
        );
        assert!(UnsafePredicate {
            edge_tilt_distance: f64::NAN,
            ..p
        }
        .validate()
        .is_err());
    }

    #[test]
    fn rule_cases() {
        let al = Allocator::default();
        let (u, m, _) = al.allocate(None, &[0.5, 0.5], &[0.2, 0.1]);
        assert_eq!((u, m), ([0.5, 0.5], Mode::Accepted));
        let (u, m, r) = al.allocate(None, &[0.5, 0.5], &[-0.9, 0.1]);
        assert_eq!((u, m, r), ([0.0, 0.0], Mode::Blocked, Reason::Disagree));
        let (u, m, _) = al.allocate(Some(Reason::Tilt), &[0.5, 0.5], &[-0.9, 0.1]);
        assert_eq!((u, m), ([-0.9, 0.1], Mode::Replaced));
        let p = Allocator {
            on_disagree: OnDisagree::Project,
            ..Allocator::default()
        };
        let ua = [-0.9, 0.1];
        let (u, m, _) = p.allocate(None, &[0.5, 0.5], &ua);
        assert_eq!(m, Mode::Blocked);
        assert!((u[0] * ua[0] + u[1] * ua[1]).abs() < 1e-12);
    }
}
