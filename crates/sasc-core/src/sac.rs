//! Sequential Action Control (Ansari & Murphey, IEEE T-RO 2016) on a learned
//! Koopman model.
//!
//! Discrete-time view. The model is x_{k+1} = F(x_k, u_k) with period dt; its
//! continuous counterpart is f = (F - x) / dt, so df/dx = (A - I) / dt and
//! h = df/du = B / dt. Integrating SAC's adjoint rho' = -l_x - f_x^T rho with
//! explicit Euler on the same grid gives exactly the discrete adjoint
//! rho_k = A_k^T rho_{k+1} + dt l_x(x_k), rho_N = 0 (no terminal cost), and the
//! mode-insertion gradient at step k is dJ/dlambda = (B_k^T rho_{k+1} / dt)^T
//! (u2 - u1). Per call (receding horizon, re-planned every step):
//! 1. simulate the nominal u1 over the horizon T, cost J1 = dt sum l(x_k, t_k);
//! 2. integrate the adjoint backwards;
//! 3. u2*(t) = (Lambda + R^T)^-1 (Lambda u1 + h^T rho alpha_d),
//!    Lambda = h^T rho rho^T h, alpha_d = gamma J1 (gamma < 0), saturated to
//!    the input bounds (and, for engine-input models, to commands the engines
//!    can produce);
//! 3. application time tau = argmin ||u2*|| + dJ/dlambda + (t - t0)^beta over
//!    the steps where dJ/dlambda < 0;
//! 4. duration line search: lambda = max_duration, shrunk by `omega` up to
//!    `backtracks` times until the cost of applying u2*(tau) on
//!    [tau - lambda/2, tau + lambda/2] is below J1;
//! 5. output u2*(tau) now if that interval covers t0, otherwise u1(t0). A
//!    trial interval that starts after t0 ends the search: it and every
//!    shorter one leave u1 applied now, and the plan is re-made next step.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::cost::{ObstacleTerm, SafetyCost};
use crate::error::{ensure_finite, Result, SascError};
use crate::koopman::{KoopmanModel, ModelInput, Workspace};
use crate::scene::{Action, SafetyContext, State};

/// Nominal control u1 that SAC improves on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Nominal {
    /// Engines off.
    Zero,
    /// The model's hover trim at the current position (least-squares zero
    /// acceleration, upright, at rest).
    Hover,
    /// The operator's input held over the horizon.
    Operator,
    /// A task-free stabilising feedback evaluated along the horizon: bring
    /// the velocity and spin to zero and the hull upright (a cascade on the
    /// model's own hover trim and input gains, see [`Gains`]). SAC then
    /// improves on a nominal that is itself stable, so longer horizons stay
    /// meaningful; run alone it hovers.
    Stabilize,
}

/// Linearised gains of the model at the current position, used by the
/// [`Nominal::Stabilize`] feedback (model input space).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Hover trim (main, side).
    pub trim: Action,
    /// d(vy rate)/d(main) (m/s^2 per unit).
    pub a_main: f64,
    /// d(omega rate)/d(side) (rad/s^2 per unit).
    pub b_side: f64,
    /// d(vx rate)/d(theta) at the trim (m/s^2 per rad).
    pub ax_theta: f64,
}

/// Velocity gain of the stabilising feedback (1/s): wanted ax = -K vx.
const STAB_KVX: f64 = 1.0;
/// Vertical velocity gain (1/s).
const STAB_KVY: f64 = 2.0;
/// Largest tilt the feedback asks for (rad).
const STAB_TILT: f64 = 0.3;
/// Attitude cascade: wanted spin = K_SPIN (theta* - theta), angular
/// acceleration = K_ATT (spin* - omega). With the side engine dead below
/// half thrust, the operators' softer gains left commands under the dead
/// zone and the hover swung in a limit cycle; these damp it without the
/// stiffer gains' stalling of shared trials (docs/control.md, "Measured
/// effect").
const STAB_K_SPIN: f64 = 2.5;
const STAB_K_ATT: f64 = 5.0;
/// Obstacle dodge of the stabilising nominal: obstacles whose closest
/// approach to the lander at rest comes within `radius + DODGE_BODY +
/// DODGE_MARGIN` (m) in at most DODGE_LOOK (s) set a wanted velocity
/// perpendicular to their path, away from it, of the remaining shift over the
/// time left (at most DODGE_VMAX m/s). Task-free: a hovering lander steps out
/// of a crossing obstacle's way instead of waiting for the barrier, which a
/// 1 s horizon feels too late for a 4.5 m/s obstacle.
const DODGE_LOOK: f64 = 2.5;
const DODGE_BODY: f64 = 0.8;
const DODGE_MARGIN: f64 = 0.8;
const DODGE_VMAX: f64 = 3.0;
/// Obstacles slower than this (m/s) are left to the barrier.
const DODGE_MIN_SPEED: f64 = 0.5;
/// Do not dodge downwards closer than this to the ground (m, centre height).
const DODGE_GROUND: f64 = 3.0;
/// Nor up closer than this to the top edge (m).
const DODGE_TOP: f64 = 2.0;
/// Where the side away from an obstacle's path is barred (ground, top edge),
/// the dodge crosses to the far side only if a crossing from rest (at
/// DODGE_ACCEL m/s^2 up to DODGE_VMAX) ends DODGE_CROSS_MARGIN s before the
/// obstacle's closest approach; otherwise the lander keeps its side. Sent
/// across regardless, a lander below a crossing circle near the ground
/// climbed into it (measured effect: docs/control.md).
const DODGE_ACCEL: f64 = 5.0;
const DODGE_CROSS_MARGIN: f64 = 0.5;
/// The dodge slows to a stop over the last DODGE_BRAKE s of its shift; at
/// the decision's state it is never slower than the shift over the time
/// left (whose floor is this 0.3 s), so that state's wanted velocity is the
/// undamped one.
const DODGE_BRAKE: f64 = 0.3;

/// max(cos theta, 0.5) of the stabilising feedback's tilt compensation, by
/// its 4th-order Taylor polynomial (within 0.4% where cos > 0.5): a libm cos
/// per horizon step is a visible share of a decision's time (docs/control.md,
/// "Measured effect").
#[inline(always)]
fn tilt_factor(theta: f64) -> f64 {
    if theta.abs() >= std::f64::consts::FRAC_PI_3 {
        return 0.5;
    }
    let t2 = theta * theta;
    (1.0 - 0.5 * t2 + t2 * t2 / 24.0).max(0.5)
}

/// Time (s) to move `d` m from rest at DODGE_ACCEL, capped at DODGE_VMAX.
fn crossing_time(d: f64) -> f64 {
    let t_acc = DODGE_VMAX / DODGE_ACCEL;
    let d_acc = 0.5 * DODGE_VMAX * t_acc;
    if d <= d_acc {
        (2.0 * d / DODGE_ACCEL).sqrt()
    } else {
        t_acc + (d - d_acc) / DODGE_VMAX
    }
}

/// A decision's obstacle dodge: move along the unit vector `n` at up to
/// `speed` (m/s) until the position along `n` reaches `end` (m), slowing
/// over the last DODGE_BRAKE s. A function of the state, so the backup of
/// the recoverability check and the nominal over SAC's horizon stop where
/// the shift is done; held as one velocity, the check's backup carried a
/// dodge far past its shift, into the ground or the top edge
/// (docs/control.md).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Dodge {
    n: [f64; 2],
    speed: f64,
    end: f64,
}

impl Dodge {
    /// Wanted velocity (vx, vy) at `x` (zero once the shift is done).
    #[inline(always)]
    pub fn velocity(&self, x: &State) -> [f64; 2] {
        if self.speed == 0.0 {
            return [0.0, 0.0]; // no dodge: the common case, on the horizon's serial path
        }
        let left = self.end - (x[0] * self.n[0] + x[1] * self.n[1]);
        let s = (left * (1.0 / DODGE_BRAKE)).clamp(0.0, self.speed);
        [self.n[0] * s, self.n[1] * s]
    }
}

/// The plan that takes the lander at `x` out of the path of the most
/// imminent obstacle of `ctx`, which the feedback follows from any state
/// (`Dodge::velocity`: the wanted (vx, vy), zero if none threatens);
/// `retreat`: [`SacConfig::dodge_retreat`].
pub fn plan_dodge(x: &State, ctx: &SafetyContext, retreat: bool) -> Dodge {
    let mut best: Option<(f64, Dodge)> = None;
    for c in &ctx.obstacles {
        let w = [-c.velocity[0], -c.velocity[1]];
        let ww = w[0] * w[0] + w[1] * w[1];
        if ww < DODGE_MIN_SPEED * DODGE_MIN_SPEED {
            continue;
        }
        let p = [x[0] - c.center[0], x[1] - c.center[1]];
        let tca = -(p[0] * w[0] + p[1] * w[1]) / ww;
        if !(0.0..=DODGE_LOOK).contains(&tca) {
            continue;
        }
        let speed = ww.sqrt();
        let mut n = [-w[1] / speed, w[0] / speed];
        let mut off = p[0] * n[0] + p[1] * n[1];
        let need = c.radius + DODGE_BODY + DODGE_MARGIN;
        if off.abs() >= need {
            continue;
        }
        // Away from the path; upwards when (nearly) on it.
        if off < 0.0 || (off.abs() < 0.2 && n[1] < 0.0) {
            n = [-n[0], -n[1]];
            off = -off;
        }
        // Not down towards the ground, nor up into the top edge: take the
        // other side of the path then (a longer shift), if there is time.
        let end_y = |n: &[f64; 2], off: f64| x[1] + n[1] * (need - off);
        let too_low =
            |n: &[f64; 2], off: f64| n[1] < -0.3 && end_y(n, off) - ctx.ground_y < DODGE_GROUND;
        let too_high =
            |n: &[f64; 2], off: f64| n[1] > 0.3 && ctx.bounds[3] - end_y(n, off) < DODGE_TOP;
        let barred = |n: &[f64; 2], off: f64| too_low(n, off) || too_high(n, off);
        // How far the lander may shift along n before the ground or top limit.
        let room = |n: &[f64; 2]| {
            if n[1] < 0.0 {
                (x[1] - ctx.ground_y - DODGE_GROUND) / -n[1]
            } else {
                (ctx.bounds[3] - x[1] - DODGE_TOP) / n[1]
            }
            .max(0.0)
        };
        let mut shift = need - off;
        if barred(&n, off) {
            let far = [-n[0], -n[1]];
            let far_barred = barred(&far, -off);
            // The far side means crossing the path (see DODGE_ACCEL): a lander
            // off the path keeps its side, shifting only as far as the limit
            // allows, when crossing would not end in time or the far side is
            // barred too; one on the path with both sides barred takes the
            // side with more room, as far as it allows.
            let keep = if off > DODGE_BODY {
                far_barred || crossing_time(need + off) + DODGE_CROSS_MARGIN > tca
            } else {
                far_barred && room(&n) >= room(&far)
            };
            if keep {
                shift = shift.min(room(&n));
            } else {
                n = far;
                off = -off;
                shift = need - off;
                if far_barred {
                    shift = shift.min(room(&n));
                }
            }
        }
        // A static obstacle (a gap's wall) where the shift ends: the far side
        // if it is free, else away along the obstacle's path, ahead of it, as
        // far as it gets before the closest approach.
        let walled = |n: &[f64; 2], shift: f64| {
            let e = [x[0] + n[0] * shift, x[1] + n[1] * shift];
            ctx.obstacles.iter().any(|s| {
                !s.is_moving()
                    && (e[0] - s.center[0]).hypot(e[1] - s.center[1]) - s.radius < DODGE_BODY
            })
        };
        if retreat && walled(&n, shift) {
            let far = [-n[0], -n[1]];
            let far_shift = need + off;
            if !walled(&far, far_shift) && !barred(&far, -off) {
                n = far;
                shift = far_shift;
            } else {
                n = [-w[0] / speed, -w[1] / speed];
                shift = DODGE_VMAX * (tca - 0.3).max(0.3);
            }
        }
        let v = (shift / (tca - 0.3).max(0.3)).min(DODGE_VMAX);
        if best.is_none_or(|(t, _)| tca < t) {
            let end = x[0] * n[0] + x[1] * n[1] + shift;
            best = Some((tca, Dodge { n, speed: v, end }));
        }
    }
    best.map_or(Dodge::default(), |(_, d)| d)
}

/// Speed (m/s) at which [`plan_standoff`] moves a lander off a static obstacle.
const STANDOFF_SPEED: f64 = 1.0;

/// Where the lander's outline at `x` is closer than `standoff` (m) to a
/// static obstacle of `ctx`: a plan straight away from the nearest one's
/// centre until the clearance is `standoff` again (None if none is that
/// close, or `standoff` is 0).
pub fn plan_standoff(x: &State, ctx: &SafetyContext, standoff: f64) -> Option<Dodge> {
    if standoff <= 0.0 {
        return None;
    }
    let pose = [x[0], x[1], x[2]];
    let mut best: Option<(f64, &crate::scene::Circle)> = None;
    for c in ctx.obstacles.iter().filter(|c| !c.is_moving()) {
        // The outline is within HULL_EXTENT of the centre: a circle whose
        // centre is further than that plus its radius and `standoff` cannot
        // be closer than `standoff` (as the predicate skips far obstacles).
        let reach = c.radius + crate::cost::HULL_EXTENT + standoff;
        let (dx, dy) = (x[0] - c.center[0], x[1] - c.center[1]);
        if dx * dx + dy * dy >= reach * reach {
            continue;
        }
        let (d, _) = crate::cost::hull_clearance(pose, c, 0.0);
        if d < standoff && best.is_none_or(|(b, _)| d < b) {
            best = Some((d, c));
        }
    }
    let (d, c) = best?;
    let p = [x[0] - c.center[0], x[1] - c.center[1]];
    let len = p[0].hypot(p[1]).max(1e-9);
    let n = [p[0] / len, p[1] / len];
    Some(Dodge {
        n,
        speed: STANDOFF_SPEED,
        end: x[0] * n[0] + x[1] * n[1] + (standoff - d),
    })
}

impl Nominal {
    /// Parses `"zero"`, `"hover"`, `"operator"` or `"stabilize"`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "zero" => Ok(Nominal::Zero),
            "hover" => Ok(Nominal::Hover),
            "operator" => Ok(Nominal::Operator),
            "stabilize" => Ok(Nominal::Stabilize),
            _ => Err(SascError::arg(
                "nominal",
                "\"zero\", \"hover\", \"operator\" or \"stabilize\"",
                format!("{s:?}"),
            )),
        }
    }
    /// Name as accepted by [`Nominal::parse`].
    pub fn as_str(self) -> &'static str {
        match self {
            Nominal::Zero => "zero",
            Nominal::Hover => "hover",
            Nominal::Operator => "operator",
            Nominal::Stabilize => "stabilize",
        }
    }
}

/// SAC parameters (defaults documented in docs/control.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SacConfig {
    /// Prediction horizon T (s).
    pub horizon: f64,
    /// alpha_d = gamma * J1; must be negative.
    pub gamma: f64,
    /// Diagonal of the control weight R.
    pub r: [f64; 2],
    /// Exponent of the application-time penalty (t - t0)^beta.
    pub beta: f64,
    /// Initial (maximum) application duration (s).
    pub max_duration: f64,
    /// Number of duration halvings tried.
    pub backtracks: usize,
    /// Duration shrink factor per backtrack.
    pub omega: f64,
    /// Nominal control.
    pub nominal: Nominal,
    /// Application times are searched in [t0, t0 + search_window] (s). In a
    /// loop that re-plans every step, a tau later than max_duration / 2 is
    /// never applied (the plan is discarded before tau arrives), so the
    /// default searches only times whose interval covers t0; set it to the
    /// horizon for the textbook search.
    pub search_window: f64,
    /// Where the obstacle dodge's shift would end in a static obstacle (a
    /// gap's wall), dodge to the other side of the path if that is free,
    /// else away along the obstacle's path, ahead of it, out of the gap
    /// (`sac::plan_dodge`). On by default: a lander in a gap cannot dodge a
    /// circle coming along it vertically, and backing out turns most of
    /// those crashes into timeouts (docs/control.md). Off in the paper.
    pub dodge_retreat: bool,
    /// Hull clearance (m) a lander keeps from a static obstacle when no
    /// moving one is to be dodged: closer, the backup of the recoverability
    /// check and of the rescue moves it straight away from that obstacle
    /// (`sac::plan_standoff`; SAC's nominal keeps the dodge alone); 0: off
    /// (the paper). Without it the backup only braked, so a lander drifting onto
    /// a gap's wall had no certified rescue (docs/control.md).
    pub dodge_standoff: f64,
    /// Hull clearance (m) from which the rescue's backup (not the check of
    /// the operator's input) stands off a static obstacle, where it is wider
    /// than `dodge_standoff`; 0: off, as `dodge_standoff` (the default,
    /// docs/control.md: a lander drifting at a circle is backed away from it
    /// sooner, without keeping the operator's own flight off the walls).
    pub rescue_standoff: f64,
}

impl Default for SacConfig {
    fn default() -> Self {
        SacConfig {
            horizon: 1.0,
            gamma: -5.0,
            r: [1.0, 1.0],
            beta: 1.6,
            max_duration: 0.2,
            backtracks: 4,
            omega: 0.5,
            nominal: Nominal::Stabilize,
            search_window: 0.1,
            dodge_retreat: true,
            dodge_standoff: 0.5,
            rescue_standoff: 0.0,
        }
    }
}

impl SacConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        let pos = [
            ("horizon", self.horizon),
            ("max_duration", self.max_duration),
            ("beta", self.beta),
        ];
        for (n, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(SascError::arg(n, "a finite value > 0", v.to_string()));
            }
        }
        if !(self.gamma.is_finite() && self.gamma < 0.0) {
            return Err(SascError::arg(
                "gamma",
                "a finite value < 0",
                self.gamma.to_string(),
            ));
        }
        if !(self.r.iter().all(|v| v.is_finite() && *v > 0.0)) {
            return Err(SascError::arg(
                "r",
                "two finite values > 0",
                format!("{:?}", self.r),
            ));
        }
        if !(self.omega > 0.0 && self.omega < 1.0) {
            return Err(SascError::arg(
                "omega",
                "a value in (0, 1)",
                self.omega.to_string(),
            ));
        }
        for (name, v) in [
            ("dodge_standoff", self.dodge_standoff),
            ("rescue_standoff", self.rescue_standoff),
        ] {
            crate::limits::ensure_range(name, v, 0.0, crate::limits::MAX_COORD, " m")?;
        }
        // NaN here used to reach the time search and blame something else.
        if !(self.search_window.is_finite() && self.search_window >= 0.0) {
            return Err(SascError::arg(
                "search_window",
                "a finite value >= 0 s",
                self.search_window.to_string(),
            ));
        }
        if self.backtracks > 20 {
            return Err(SascError::arg(
                "backtracks",
                "at most 20",
                self.backtracks.to_string(),
            ));
        }
        Ok(())
    }
}

/// Result of one SAC decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SacOutput {
    /// Action to apply now, in the env's action space ([-1, 1]^2).
    pub u_a: Action,
    /// Chosen application time (s after now); NaN if no improving action.
    pub tau: f64,
    /// Accepted duration (s) of an action applied now; 0 if u1 applies.
    pub duration: f64,
    /// Nominal cost J1 and cost after the accepted action.
    pub j_nominal: f64,
    pub j_new: f64,
}

/// Maps an engine command to an action that makes the env apply it.
#[inline]
pub fn engine_to_action(e: &Action) -> Action {
    let main = if e[0] < 0.5 {
        -1.0
    } else {
        (2.0 * e[0] - 1.0).clamp(1e-3, 1.0)
    };
    let side = if e[1].abs() <= 0.5 {
        0.0
    } else {
        e[1].signum() * e[1].abs().clamp(0.5 + 1e-3, 1.0)
    };
    [main, side]
}

/// The env's mapping from action to applied engine command.
#[inline]
pub fn action_to_engine(a: &Action) -> Action {
    let main = if a[0] > 0.0 {
        (a[0].min(1.0) + 1.0) * 0.5
    } else {
        0.0
    };
    let side = if a[1].abs() > 0.5 {
        a[1].signum() * a[1].abs().min(1.0)
    } else {
        0.0
    };
    [main, side]
}

/// Projects a continuous engine command onto what the engines can produce.
#[inline]
fn feasible_engine(e: &Action) -> Action {
    let main = if e[0] < 0.25 {
        0.0
    } else {
        e[0].clamp(0.5, 1.0)
    };
    let side = if e[1].abs() < 0.25 {
        0.0
    } else {
        e[1].signum() * e[1].abs().clamp(0.5, 1.0)
    };
    [main, side]
}

/// SAC controller with preallocated buffers (allocation-free `compute`).
#[derive(Debug, Clone)]
pub struct Sac {
    model: Arc<KoopmanModel>,
    cost: SafetyCost,
    cfg: SacConfig,
    n: usize,
    ws: Workspace,
    xs: Vec<State>,
    /// A_k^T per horizon step (columns of A).
    at: Vec<[[f64; 6]; 6]>,
    b: Vec<[[f64; 2]; 6]>,
    rho: Vec<[f64; 6]>,
    /// prefix[k] = dt * sum_{j=1..k} l(x_j).
    prefix: Vec<f64>,
    /// Nominal input at each step.
    u1s: Vec<Action>,
    /// Feedback gains of this decision (Stabilize nominal).
    gains: Gains,
    /// dl/dx at each horizon state.
    lx: Vec<[f64; 6]>,
    /// The context's obstacle terms, prepared once per decision.
    terms: Vec<ObstacleTerm>,
    /// 1 / (ax_theta, b_side, a_main) of `gains`, 0 where degenerate.
    inv_gains: [f64; 3],
    /// This decision's obstacle dodge (Stabilize nominal).
    dodge: Dodge,
    /// Its wanted velocity at the decision's state (the cost's reference).
    dodge_now: [f64; 2],
}

impl Sac {
    /// Builds a controller; validates the configuration.
    pub fn new(model: Arc<KoopmanModel>, cost: SafetyCost, cfg: SacConfig) -> Result<Self> {
        cfg.validate()?;
        cost.validate()?;
        let n = ((cfg.horizon / model.dt()).round() as usize).max(2);
        if n > 2000 {
            return Err(SascError::arg(
                "horizon",
                "at most 2000 model steps",
                n.to_string(),
            ));
        }
        Ok(Sac {
            ws: model.workspace(),
            model,
            cost,
            cfg,
            n,
            xs: vec![[0.0; 6]; n + 1],
            at: vec![[[0.0; 6]; 6]; n],
            b: vec![[[0.0; 2]; 6]; n],
            rho: vec![[0.0; 6]; n + 1],
            prefix: vec![0.0; n + 1],
            u1s: vec![[0.0; 2]; n],
            gains: Gains {
                trim: [0.0; 2],
                a_main: 0.0,
                b_side: 0.0,
                ax_theta: 0.0,
            },
            inv_gains: [0.0; 3],
            terms: Vec::new(),
            lx: vec![[0.0; 6]; n + 1],
            dodge: Dodge::default(),
            dodge_now: [0.0; 2],
        })
    }

    /// The model.
    pub fn model(&self) -> &Arc<KoopmanModel> {
        &self.model
    }
    /// The configuration.
    pub fn config(&self) -> &SacConfig {
        &self.cfg
    }
    /// The cost.
    pub fn cost(&self) -> &SafetyCost {
        &self.cost
    }

    /// Input bounds in the model's input space.
    fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        match self.model.input() {
            ModelInput::Action => ([-1.0, -1.0], [1.0, 1.0]),
            ModelInput::Engine => ([0.0, -1.0], [1.0, 1.0]),
        }
    }

    fn saturate(&self, u: &Action) -> Action {
        let (lo, hi) = self.bounds();
        let s = [u[0].clamp(lo[0], hi[0]), u[1].clamp(lo[1], hi[1])];
        match self.model.input() {
            ModelInput::Action => s,
            ModelInput::Engine => feasible_engine(&s),
        }
    }

    /// Model-space input -> env action.
    fn to_action(&self, u: &Action) -> Action {
        match self.model.input() {
            ModelInput::Action => [u[0].clamp(-1.0, 1.0), u[1].clamp(-1.0, 1.0)],
            ModelInput::Engine => engine_to_action(u),
        }
    }

    /// The model's hover trim at `x`'s position (model input space).
    pub fn hover_trim(&mut self, x: &State) -> Action {
        let xc = [x[0], x[1], 0.0, 0.0, 0.0, 0.0];
        let (f0, _, b) = self.model.step_jac_ws(&xc, &[0.0, 0.0], &mut self.ws);
        // Least squares over the accelerations (rows vx, vy, omega): B u = -(F(x,0) - x).
        let (mut h00, mut h01, mut h11, mut g0, mut g1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 3..6 {
            let c = f0[i] - xc[i];
            h00 += b[i][0] * b[i][0];
            h01 += b[i][0] * b[i][1];
            h11 += b[i][1] * b[i][1];
            g0 -= b[i][0] * c;
            g1 -= b[i][1] * c;
        }
        let det = h00 * h11 - h01 * h01;
        let u = if det.abs() > 1e-12 {
            [(h11 * g0 - h01 * g1) / det, (h00 * g1 - h01 * g0) / det]
        } else {
            [0.0, 0.0]
        };
        self.saturate(&u)
    }

    /// The model's gains at `x`'s position (for [`Nominal::Stabilize`]).
    pub fn gains(&mut self, x: &State) -> Gains {
        let trim = self.hover_trim(x);
        let xc = [x[0], x[1], 0.0, 0.0, 0.0, 0.0];
        let (_, a, b) = self.model.step_jac_ws(&xc, &trim, &mut self.ws);
        let dt = self.model.dt();
        Gains {
            trim,
            a_main: b[4][0] / dt,
            b_side: b[5][1] / dt,
            ax_theta: a[3][2] / dt,
        }
    }

    /// Sets the stabilising feedback's gains and obstacle dodge for a
    /// decision at `x` (done by `compute` with the `Stabilize` nominal).
    pub fn prepare_feedback(&mut self, x: &State, ctx: &SafetyContext) {
        self.gains = self.gains(x);
        let inv = |v: f64| if v.abs() > 1e-6 { 1.0 / v } else { 0.0 };
        self.inv_gains = [
            inv(self.gains.ax_theta),
            inv(self.gains.b_side),
            inv(self.gains.a_main),
        ];
        self.dodge = plan_dodge(x, ctx, self.cfg.dodge_retreat);
        self.dodge_now = self.dodge.velocity(x);
    }

    /// After [`Self::prepare_feedback`] at `x`: where no moving obstacle is
    /// to be dodged, the backup's [`plan_standoff`] off a near static one.
    /// For the recoverability check and the rescue only; SAC's own nominal
    /// keeps the dodge alone: its fractional side commands, below the side
    /// engine's dead zone once applied, predicted a standoff the lander
    /// never flew, and it stopped pushing off the obstacle itself.
    pub fn prepare_standoff(&mut self, x: &State, ctx: &SafetyContext) {
        if self.dodge.speed == 0.0 {
            if let Some(d) = plan_standoff(x, ctx, self.cfg.dodge_standoff) {
                self.dodge = d;
            }
        }
    }

    /// For the rescue, after [`Self::prepare_standoff`] at `x`: where no
    /// moving obstacle is to be dodged, the standoff planned from
    /// `rescue_standoff` if that is wider than `dodge_standoff`.
    pub fn prepare_rescue_standoff(&mut self, x: &State, ctx: &SafetyContext) {
        let wide = self.cfg.rescue_standoff;
        if wide <= self.cfg.dodge_standoff
            || plan_dodge(x, ctx, self.cfg.dodge_retreat).speed != 0.0
        {
            return;
        }
        if let Some(d) = plan_standoff(x, ctx, wide) {
            self.dodge = d;
        }
    }

    /// The stabilising feedback at `x` with the gains of the last
    /// [`Self::prepare_feedback`]: the backup controller of the
    /// recoverability check (model input space).
    #[inline(always)]
    pub fn feedback(&self, x: &State) -> Action {
        self.stabilize(x)
    }

    /// [`Self::feedback`] projected onto the commands the engines can
    /// produce (engine-input models; action models: within the bounds), as
    /// the applied action always is.
    #[inline(always)]
    pub fn feedback_feasible(&self, x: &State) -> Action {
        self.saturate(&self.stabilize(x))
    }

    /// A model-input command as the env action that applies it (projected
    /// onto the engines' feasible commands first).
    #[inline]
    pub fn action_of(&self, u: &Action) -> Action {
        self.to_action(&self.saturate(u))
    }

    /// The stabilising feedback at `x` (model input space, within the input
    /// bounds but not projected onto the engines' feasible set: the model is
    /// affine in the input, so a fractional command is its average effect).
    #[inline]
    fn stabilize(&self, x: &State) -> Action {
        let g = &self.gains;
        // Reciprocal gains of this decision (0 where a gain is degenerate):
        // multiplications on the horizon's serial path instead of divisions.
        let [inv_ax, inv_side, inv_main] = self.inv_gains;
        let dodge = self.dodge.velocity(x);
        let theta_star = (-STAB_KVX * (x[3] - dodge[0]) * inv_ax).clamp(-STAB_TILT, STAB_TILT);
        let alpha = STAB_K_ATT * (STAB_K_SPIN * (theta_star - x[2]) - x[5]);
        let side = alpha * inv_side;
        let main = if inv_main != 0.0 {
            (g.trim[0] - STAB_KVY * (x[4] - dodge[1]) * inv_main) / tilt_factor(x[2])
        } else {
            g.trim[0]
        };
        let (lo, hi) = self.bounds();
        [main.clamp(lo[0], hi[0]), side.clamp(lo[1], hi[1])]
    }

    /// Nominal input at `x` given the decision's constant nominal `u1c`.
    #[inline]
    fn u1_at(&self, x: &State, u1c: &Action) -> Action {
        match self.cfg.nominal {
            Nominal::Stabilize => self.stabilize(x),
            _ => *u1c,
        }
    }

    /// Velocity the cost's vx, vy terms pull towards: the stabilising
    /// nominal's obstacle dodge (zero when nothing threatens, and for the
    /// other nominals). Penalising the dodge's own speed made SAC undo it:
    /// a lander low in a crossing obstacle's path cut its engines instead of
    /// climbing out of the way.
    #[inline(always)]
    fn velocity_reference(&self) -> [f64; 2] {
        match self.cfg.nominal {
            Nominal::Stabilize => self.dodge_now,
            _ => [0.0, 0.0],
        }
    }

    /// Nominal control in model input space.
    fn nominal(&mut self, x: &State, ctx: &SafetyContext, u_h: &Action) -> Action {
        match self.cfg.nominal {
            Nominal::Stabilize => {
                self.prepare_feedback(x, ctx);
                self.stabilize(x)
            }
            Nominal::Zero => match self.model.input() {
                ModelInput::Action => [-1.0, 0.0],
                ModelInput::Engine => [0.0, 0.0],
            },
            Nominal::Hover => self.hover_trim(x),
            Nominal::Operator => match self.model.input() {
                ModelInput::Action => *u_h,
                ModelInput::Engine => action_to_engine(u_h),
            },
        }
    }

    /// Cost of applying `u2` on steps `s0..s1` and `u1` elsewhere, or any
    /// value >= `bound` once the running sum reaches it (l >= 0, so the
    /// full sum could only be larger: the line search rejects it either way).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn cost_with(
        &mut self,
        u1: &Action,
        u2: &Action,
        s0: usize,
        s1: usize,
        ctx: &SafetyContext,
        bound: f64,
    ) -> f64 {
        let dt = self.model.dt();
        let v_ref = self.velocity_reference();
        let mut x = self.xs[s0];
        let mut sc = x[2].sin_cos();
        let mut j = self.prefix[s0];
        let mut g = [0.0; 6];
        for k in s0..self.n {
            let u = if k < s1 { *u2 } else { self.u1_at(&x, u1) };
            x = self.model.step_sc(&x, sc, &u, &mut self.ws);
            sc = x[2].sin_cos();
            let t = (k + 1) as f64 * dt;
            j += dt
                * self
                    .cost
                    .eval_grad_prepared(&x, sc, t, ctx, &self.terms, v_ref, &mut g);
            if j >= bound {
                break;
            }
        }
        j
    }

    /// One SAC decision at state `x` (operator input `u_h` is used only by the
    /// `Operator` nominal).
    pub fn compute(&mut self, x: &State, ctx: &SafetyContext, u_h: &Action) -> Result<SacOutput> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.compute_avx2(x, ctx, u_h) };
        }
        self.compute_impl(x, ctx, u_h)
    }

    /// [`Self::compute`] compiled with AVX2, so the model's 8-lane columns
    /// take half the instructions. No FMA: the results are bit-identical to
    /// the baseline x86-64 build.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn compute_avx2(
        &mut self,
        x: &State,
        ctx: &SafetyContext,
        u_h: &Action,
    ) -> Result<SacOutput> {
        self.compute_impl(x, ctx, u_h)
    }

    #[inline(always)]
    fn compute_impl(&mut self, x: &State, ctx: &SafetyContext, u_h: &Action) -> Result<SacOutput> {
        ensure_finite("state", x)?;
        ensure_finite("u_h", u_h)?;
        let dt = self.model.dt();
        let n = self.n;
        let u1 = self.nominal(x, ctx, u_h);
        let v_ref = self.velocity_reference();
        self.cost.prepare(ctx, &mut self.terms);
        // 1. Forward simulation of the nominal, with Jacobians and cost.
        //    The running cost l(x_k) and its gradient are evaluated on the
        //    way (parked in `prefix` and `lx`), sharing sin/cos of theta with
        //    the model step.
        self.xs[0] = *x;
        self.prefix[0] = 0.0;
        let mut sc = x[2].sin_cos();
        for k in 0..n {
            let uk = self.u1_at(&self.xs[k], &u1);
            self.u1s[k] = uk;
            let next = self.model.step_jac_into(
                &self.xs[k],
                sc,
                &uk,
                &mut self.ws,
                &mut self.at[k],
                &mut self.b[k],
            );
            self.xs[k + 1] = next;
            sc = next[2].sin_cos();
            let t = (k + 1) as f64 * dt;
            self.prefix[k + 1] = self.cost.eval_grad_prepared(
                &next,
                sc,
                t,
                ctx,
                &self.terms,
                v_ref,
                &mut self.lx[k + 1],
            );
        }
        // 2. Adjoint, backwards: rho_k = A_k^T rho_{k+1} + dt l_x(x_k), rho_n = dt l_x(x_n).
        self.rho[n] = [0.0; 6];
        for k in (1..=n).rev() {
            let lx = self.lx[k];
            let mut r = [0.0; 6];
            if k < n {
                let at = &self.at[k];
                let rnext = &self.rho[k + 1];
                for (rj, col) in r.iter_mut().zip(at) {
                    *rj = col.iter().zip(rnext).map(|(a, r)| a * r).sum();
                }
            }
            for j in 0..6 {
                r[j] += dt * lx[j];
            }
            self.rho[k] = r;
        }
        let mut acc = 0.0;
        for k in 1..=n {
            acc += dt * self.prefix[k];
            self.prefix[k] = acc;
        }
        let j1 = acc;
        if !j1.is_finite() {
            return Err(SascError::arg(
                "state",
                "a state with a finite predicted cost",
                format!("{x:?}"),
            ));
        }
        let alpha = self.cfg.gamma * j1;
        // 3-4. Schedule and application time.
        let (r0, r1) = (self.cfg.r[0], self.cfg.r[1]);
        let mut best: Option<(usize, Action, f64)> = None;
        let kmax = ((self.cfg.search_window / dt).round() as usize + 1).min(n);
        for k in 0..kmax {
            let rho = &self.rho[k + 1];
            let b = &self.b[k];
            let mut v = [0.0; 2];
            for i in 0..6 {
                v[0] += b[i][0] * rho[i] / dt;
                v[1] += b[i][1] * rho[i] / dt;
            }
            // (v v^T + R) u2 = v (v . u1 + alpha)
            let m00 = v[0] * v[0] + r0;
            let m01 = v[0] * v[1];
            let m11 = v[1] * v[1] + r1;
            let u1 = self.u1s[k];
            let s = v[0] * u1[0] + v[1] * u1[1] + alpha;
            let det = m00 * m11 - m01 * m01;
            let rhs = [v[0] * s, v[1] * s];
            let u2 = [
                (m11 * rhs[0] - m01 * rhs[1]) / det,
                (m00 * rhs[1] - m01 * rhs[0]) / det,
            ];
            let u2s = self.saturate(&u2);
            let djdl = v[0] * (u2s[0] - u1[0]) + v[1] * (u2s[1] - u1[1]);
            if djdl.is_nan() || djdl >= 0.0 {
                continue;
            }
            let t = k as f64 * dt;
            let jt = (u2s[0] * u2s[0] + u2s[1] * u2s[1]).sqrt() + djdl + t.powf(self.cfg.beta);
            if best.is_none_or(|(_, _, bj)| jt < bj) {
                best = Some((k, u2s, jt));
            }
        }
        let mut out = SacOutput {
            u_a: self.to_action(&self.saturate(&u1)),
            tau: f64::NAN,
            duration: 0.0,
            j_nominal: j1,
            j_new: j1,
        };
        let Some((k, u2, _)) = best else {
            return Ok(out);
        };
        out.tau = k as f64 * dt;
        // 5. Duration line search.
        let mut lambda = self.cfg.max_duration;
        for _ in 0..=self.cfg.backtracks {
            let half = 0.5 * lambda / dt;
            let s0 = ((k as f64 + 0.5 - half).round().max(0.0)) as usize;
            if s0 > 0 {
                // This and every shorter interval start after t0: accepted or
                // not, u1 applies now and the plan is discarded next step.
                break;
            }
            let s1 = (((k as f64 + 0.5 + half).round()) as usize).clamp(s0 + 1, n);
            let j = self.cost_with(&u1, &u2, s0, s1, ctx, j1);
            if j < j1 {
                out.duration = (s1 - s0) as f64 * dt;
                out.j_new = j;
                out.u_a = self.to_action(&u2);
                break;
            }
            lambda *= self.cfg.omega;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Circle;

    fn crossing(center: [f64; 2], ground_y: f64) -> SafetyContext {
        SafetyContext {
            legs_crash: false,
            ground_y,
            bounds: [0.0, 40.0, 0.0, 20.0],
            obstacles: vec![Circle {
                center,
                radius: 1.0,
                velocity: [-3.4, 0.0],
            }],
        }
    }

    #[test]
    fn dodge_keeps_its_side_below_a_circle_when_crossing_its_path_takes_too_long() {
        // 2.4 m below the path of a circle 2.1 s away, the ground too near to
        // dodge lower: climbing over it (5 m in ~2 s) would meet it on the way.
        let x = [7.36, 6.64, 0.0, 0.0, 0.0, 0.0];
        let v = plan_dodge(&x, &crossing([14.5, 9.0], 3.33), false).velocity(&x);
        assert!(v[1] <= 0.0, "no climb into the path: {v:?}");
        // With the ground far below, the same lander steps further down.
        let v = plan_dodge(&x, &crossing([14.5, 9.0], 0.0), false).velocity(&x);
        assert!(v[1] < 0.0, "{v:?}");
        // Nearly on the path, barred below: over the top, as before.
        let x = [7.36, 8.8, 0.0, 0.0, 0.0, 0.0];
        let v = plan_dodge(&x, &crossing([14.5, 9.0], 6.0), false).velocity(&x);
        assert!(v[1] > 0.0, "{v:?}");
    }

    #[test]
    fn dodge_in_a_low_world_barred_on_both_sides_stays_off_the_path() {
        // Box2D's 10 m between ground and top: 1.1 m below a circle's path
        // 2.4 s away, the far side is barred by the top edge: the lander
        // stays below the path (down to the ground limit) instead of
        // climbing through it.
        let mut ctx = crossing([10.2, 9.0], 3.33);
        ctx.bounds[3] = 13.33;
        ctx.obstacles[0].velocity = [-2.14, 0.0];
        let x = [5.1, 7.9, 0.0, 0.0, 0.0, 0.0];
        let v = plan_dodge(&x, &ctx, false).velocity(&x);
        assert!(v[1] < 0.0, "below the path, away from it: {v:?}");
        // On the path of a circle at 8.8 m, both sides barred: the side with
        // more room (here down: 2.57 m to the ground limit against 2.43 m to
        // the top one), only as far as that room.
        ctx.obstacles[0].center[1] = 8.8;
        let x = [5.1, 8.9, 0.0, 0.0, 0.0, 0.0];
        let d = plan_dodge(&x, &ctx, false);
        assert!(d.velocity(&x)[1] < 0.0, "{d:?}");
        let ground_limit = 3.33 + DODGE_GROUND;
        assert_eq!(
            d.velocity(&[5.1, ground_limit, 0.0, 0.0, 0.0, 0.0]),
            [0.0, 0.0]
        );
        // Just below that path, up has the more room (2.58 against 2.42 m).
        let x = [5.1, 8.75, 0.0, 0.0, 0.0, 0.0];
        let d = plan_dodge(&x, &ctx, false);
        assert!(d.velocity(&x)[1] > 0.0, "{d:?}");
        let top_limit = 13.33 - DODGE_TOP;
        assert_eq!(
            d.velocity(&[5.1, top_limit, 0.0, 0.0, 0.0, 0.0]),
            [0.0, 0.0]
        );
    }

    #[test]
    fn dodge_retreat_backs_out_of_a_walled_gap_ahead_of_the_circle() {
        // In a 3.8 m gap between two static circles (the random layout
        // `random-1`), a circle coming along the gap: up or down ends in a
        // wall, so with `dodge_retreat` the lander backs out of the gap the
        // way the circle moves; without it, it dodges into the wall.
        let wall = |center: [f64; 2], radius: f64| Circle {
            center,
            radius,
            velocity: [0.0, 0.0],
        };
        let ctx = SafetyContext {
            legs_crash: false,
            ground_y: 1.0,
            bounds: [0.0, 40.0, 0.0, 20.0],
            obstacles: vec![
                wall([24.0, 2.86], 5.7),
                wall([24.0, 16.48], 4.13),
                Circle {
                    center: [30.0, 10.46],
                    radius: 1.3,
                    velocity: [-3.6, 0.0],
                },
            ],
        };
        let x = [24.0, 10.46, 0.0, 0.0, 0.0, 0.0];
        let v = plan_dodge(&x, &ctx, false).velocity(&x);
        assert!(v[0] == 0.0 && v[1] != 0.0, "{v:?}");
        let v = plan_dodge(&x, &ctx, true).velocity(&x);
        assert!(v[0] < -1.0 && v[1].abs() < 1e-12, "{v:?}");
        // Outside the gap, nothing walls the shift: the same vertical dodge.
        let x = [14.0, 10.46, 0.0, 0.0, 0.0, 0.0];
        let mut near = ctx.clone();
        near.obstacles[2].center = [20.0, 10.46];
        assert_eq!(
            plan_dodge(&x, &near, true).velocity(&x),
            plan_dodge(&x, &near, false).velocity(&x)
        );
    }

    #[test]
    fn dodge_slows_and_stops_where_its_shift_ends() {
        // On the path of a circle 2 s away (6.8 m at 3.4 m/s): up by the
        // needed shift over the time left at the decision's state, zero once
        // the lander is there, and the same speed half way.
        let x = [10.0, 9.0, 0.0, 0.0, 0.0, 0.0];
        let d = plan_dodge(&x, &crossing([16.8, 9.0], 0.0), false);
        let need = 1.0 + DODGE_BODY + DODGE_MARGIN;
        let v0 = d.velocity(&x);
        assert!(
            v0[0].abs() < 1e-12 && (v0[1] - need / 1.7).abs() < 1e-9,
            "{v0:?}"
        );
        assert_eq!(
            d.velocity(&[10.0, 9.0 + 0.5 * need, 0.0, 0.0, 0.0, 0.0]),
            v0
        );
        let near = d.velocity(&[10.0, 9.0 + need - 0.1, 0.0, 0.0, 0.0, 0.0]);
        assert!((near[1] - 0.1 / DODGE_BRAKE).abs() < 1e-9, "{near:?}");
        assert_eq!(
            d.velocity(&[10.0, 9.0 + need + 0.5, 0.0, 0.0, 0.0, 0.0]),
            [0.0, 0.0]
        );
        // Nothing threatening: no dodge anywhere.
        let none = plan_dodge(&x, &crossing([-16.8, 9.0], 0.0), false);
        assert_eq!(none.velocity(&[3.0, 4.0, 0.0, 0.0, 0.0, 0.0]), [0.0, 0.0]);
    }

    #[test]
    fn standoff_moves_a_lander_straight_off_a_near_static_obstacle() {
        // The lower wall of the random layout `random-1` (centre (24, 2.86),
        // r 5.7) with the lander 1.4 m above the ground, 0.3 m from it.
        let mut ctx = crossing([40.0, 2.3], 1.0);
        ctx.obstacles.push(Circle {
            center: [24.0, 2.86],
            radius: 5.7,
            velocity: [0.0, 0.0],
        });
        let x = [17.1, 2.4, 0.0, 0.0, 0.0, 0.0];
        let (d, _) = crate::cost::hull_clearance([x[0], x[1], x[2]], &ctx.obstacles[1], 0.0);
        assert!(d > 0.0 && d < 0.5, "{d}");
        let v = plan_standoff(&x, &ctx, 0.5).expect("near").velocity(&x);
        // Away from the centre, braking over the last DODGE_BRAKE s.
        let speed = ((0.5 - d) / DODGE_BRAKE).min(STANDOFF_SPEED);
        assert!((v[0].hypot(v[1]) - speed).abs() < 1e-9, "{v:?}");
        assert!(v[0] < 0.0 && v[1].abs() < 0.1 * v[0].abs(), "{v:?}");
        // Off, or far enough: no plan; the moving circle never counts.
        assert!(plan_standoff(&x, &ctx, 0.0).is_none());
        assert!(plan_standoff(&x, &ctx, d - 0.01).is_none());
        let far = [12.0, 2.4, 0.0, 0.0, 0.0, 0.0];
        assert!(plan_standoff(&far, &ctx, 0.5).is_none());
    }

    /// The AVX2 build of a decision equals the baseline build bit for bit.
    #[test]
    fn avx2_path_is_bit_identical() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../python/sasc/control/models/moving.json"
        );
        let model = KoopmanModel::from_json(&std::fs::read_to_string(path).unwrap()).unwrap();
        let mut sac =
            Sac::new(Arc::new(model), SafetyCost::default(), SacConfig::default()).unwrap();
        let ctx = SafetyContext {
            legs_crash: false,
            ground_y: 1.0,
            bounds: [0.0, 40.0, 0.0, 20.0],
            obstacles: vec![
                Circle {
                    center: [8.0, 9.0],
                    radius: 1.2,
                    velocity: [-3.0, 0.0],
                },
                Circle {
                    center: [12.0, 6.0],
                    radius: 1.6,
                    velocity: [-4.5, 0.1],
                },
            ],
        };
        let mut r = crate::rng::Rng::new(7);
        for _ in 0..300 {
            let x = [
                r.uniform(2.0, 16.0),
                r.uniform(2.5, 15.0),
                r.uniform(-0.6, 0.6),
                r.uniform(-3.0, 3.0),
                r.uniform(-3.0, 2.0),
                r.uniform(-1.0, 1.0),
            ];
            let a = sac.compute(&x, &ctx, &[0.0, 0.0]).unwrap();
            let b = sac.compute_impl(&x, &ctx, &[0.0, 0.0]).unwrap();
            assert_eq!(a.u_a.map(f64::to_bits), b.u_a.map(f64::to_bits));
            assert_eq!(a.j_nominal.to_bits(), b.j_nominal.to_bits());
            assert_eq!(a.j_new.to_bits(), b.j_new.to_bits());
        }
    }
}
