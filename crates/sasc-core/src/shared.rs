//! Safety-aware shared control: the learned model, the safety cost, SAC and
//! the Sa-MDA allocator behind one `decide` call (allocation-free).

use std::sync::{Arc, Mutex};

use crate::allocator::{Allocator, Mode, OnDisagree, OnUnsafe, Reason, UnsafePredicate};
use crate::cost::SafetyCost;
use crate::error::{ensure_finite, Result, SascError};
use crate::koopman::{KoopmanModel, Workspace};
use crate::pool;
use crate::sac::{Nominal, Sac, SacConfig, SacOutput};
use crate::scene::{Action, SafetyContext, State};

/// Names accepted by [`ControllerConfig::preset`].
pub const PRESETS: [&str; 2] = ["default", "paper"];

/// The paper's unsafe() threshold: centre of mass to the nearest obstacle's
/// surface (m). The paper calls it "empirically chosen" without a value;
/// 1.5 m is the value sasc used before the hull predicate.
pub const PAPER_OBSTACLE_DISTANCE: f64 = 1.5;
/// On a hull tilted more than this (rad) a `rescue_pulse` pulse may be
/// applied uncertified, as the candidate whose predicted contact comes
/// latest; on a straighter hull only when the check certifies it. Taken
/// uncertified on any hull, the pulses spun the autonomy's own flight
/// (docs/control.md, `rescue_pulse`).
const PULSE_TILT: f64 = 0.05;

/// Every option of a [`SharedController`], as one value.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerConfig {
    pub sac: SacConfig,
    pub cost: SafetyCost,
    pub predicate: UnsafePredicate,
    pub allocator: Allocator,
}

impl ControllerConfig {
    /// A named configuration: `"default"` (sasc's defaults, docs/control.md)
    /// or `"paper"` (the paper's method as written: its cost weights, no
    /// ground or edge terms, the obstacle barrier on the centre of mass,
    /// unsafe() = distance to the nearest obstacle, SAC with saclib's
    /// settings, the hover-trim nominal and the full application-time search).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "default" => Ok(Self::default()),
            "paper" => Ok(Self::paper()),
            _ => Err(SascError::arg(
                "preset",
                format!("one of {}", PRESETS.join(", ")),
                format!("{name:?}"),
            )),
        }
    }

    fn paper() -> Self {
        let horizon = 0.5;
        ControllerConfig {
            sac: SacConfig {
                horizon,
                nominal: Nominal::Hover,
                search_window: horizon,
                // The paper's SAC plans no dodge of its own.
                dodge_retreat: false,
                dodge_standoff: 0.0,
                ..SacConfig::default()
            },
            cost: SafetyCost {
                w_theta: 15.0,
                w_vx: 1.0,
                w_vy: 1.0,
                w_omega: 10.0,
                obstacle_scale: 2.0,
                obstacle_speed_scale: 0.0,
                ground_scale: 0.0,
                ground_speed_scale: 0.0,
                edge_scale: 0.0,
                top_scale: 0.0,
                hull: false,
                ..SafetyCost::default()
            },
            predicate: UnsafePredicate::paper(PAPER_OBSTACLE_DISTANCE),
            // The paper's allocator has no rescue, so no rescue pulses.
            allocator: Allocator {
                on_disagree: OnDisagree::Zero,
                on_unsafe: OnUnsafe::Autonomy,
                rescue_pulse: false,
            },
        }
    }
}

/// Rows per thread below which a batch of decisions stays on one thread
/// (a decision takes ~15 us; waking a second thread is not worth fewer).
const MIN_ROWS_PER_THREAD: usize = 8;

/// One shared-control decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Applied action.
    pub u: Action,
    /// The autonomy's action: SAC's, or when the state is unsafe and
    /// [`OnUnsafe::Certified`], the certified rescue.
    pub u_a: Action,
    /// Who decided. When replaced, `u` = `u_a`.
    pub mode: Mode,
    /// Why.
    pub reason: Reason,
}

/// pi_sa-sc: SAC on a Koopman model, allocated against the operator by Sa-MDA.
#[derive(Debug, Clone)]
pub struct SharedController {
    sac: Sac,
    predicate: UnsafePredicate,
    allocator: Allocator,
    ws: Workspace,
}

impl SharedController {
    /// Builds the controller; validates every part.
    pub fn new(
        model: Arc<KoopmanModel>,
        cost: SafetyCost,
        sac: SacConfig,
        predicate: UnsafePredicate,
        allocator: Allocator,
    ) -> Result<Self> {
        predicate.validate()?;
        let ws = model.workspace();
        Ok(SharedController {
            sac: Sac::new(model, cost, sac)?,
            predicate,
            allocator,
            ws,
        })
    }

    /// Builds the controller from one [`ControllerConfig`].
    pub fn from_config(model: Arc<KoopmanModel>, c: ControllerConfig) -> Result<Self> {
        Self::new(model, c.cost, c.sac, c.predicate, c.allocator)
    }

    /// The SAC controller.
    pub fn sac(&self) -> &Sac {
        &self.sac
    }
    /// The unsafe predicate.
    pub fn predicate(&self) -> &UnsafePredicate {
        &self.predicate
    }
    /// The allocator.
    pub fn allocator(&self) -> &Allocator {
        &self.allocator
    }
    /// Every option, as one value.
    pub fn controller_config(&self) -> ControllerConfig {
        ControllerConfig {
            sac: *self.sac.config(),
            cost: *self.sac.cost(),
            predicate: self.predicate,
            allocator: self.allocator,
        }
    }

    /// The autonomy alone (pi_sa-a): SAC's action at `x`.
    pub fn autonomy(&mut self, x: &State, ctx: &SafetyContext) -> Result<SacOutput> {
        ctx.validate()?;
        self.sac.compute(x, ctx, &[0.0, 0.0])
    }

    /// One shared-control step: SAC's u_a, the unsafe predicate, Sa-MDA.
    /// `u_h` is clipped to [-1, 1]^2 like the env does.
    pub fn decide(&mut self, x: &State, ctx: &SafetyContext, u_h: Action) -> Result<Decision> {
        ensure_finite("state", x)?;
        ensure_finite("u_h", &u_h)?;
        ctx.validate()?;
        let u_h = [u_h[0].clamp(-1.0, 1.0), u_h[1].clamp(-1.0, 1.0)];
        let out = self.sac.compute(x, ctx, &u_h)?;
        let mut verdict = self
            .predicate
            .check(x, ctx, &u_h, self.sac.model(), &mut self.ws);
        let recover = self.predicate.recover.is_some();
        let certified = self.allocator.on_unsafe == OnUnsafe::Certified;
        // The backup flies in the check (state still safe) and in the rescue;
        // prepare it only when one of them will run.
        if recover && (verdict.is_none() || certified) {
            if self.sac.config().nominal != Nominal::Stabilize {
                self.sac.prepare_feedback(x, ctx);
            }
            self.sac.prepare_standoff(x, ctx);
        }
        if verdict.is_none() && recover {
            // Certify what would be applied if the state were safe (u_h, or
            // the blocked action), with the stabilising feedback as backup.
            let (u_safe, _, _) = self.allocator.allocate(None, &u_h, &out.u_a);
            verdict = self.recover_contact(x, ctx, &u_safe).map(|(r, _)| r);
        }
        let u_a = match verdict {
            Some(_) if recover && certified => {
                self.sac.prepare_rescue_standoff(x, ctx);
                self.rescue(x, ctx, &out.u_a)
            }
            _ => out.u_a,
        };
        let (u, mode, reason) = self.allocator.allocate(verdict, &u_h, &u_a);
        Ok(Decision {
            u,
            u_a,
            mode,
            reason,
        })
    }

    /// [`Self::decide`] for `n` independent rows (`states` n x 6, `u_h`
    /// n x 2, `ctxs` one for all rows or one per row) on up to `threads`
    /// threads of the process's pool (`pool::with_shared`), each with its own
    /// copy of this controller. A decision depends only on its row, so the
    /// result equals deciding the rows one by one, whatever `threads`.
    pub fn decide_many(
        &mut self,
        states: &[f64],
        ctxs: &[SafetyContext],
        u_h: &[f64],
        threads: usize,
    ) -> Result<Vec<Decision>> {
        let n = u_h.len() / 2;
        if u_h.len() != 2 * n || states.len() != 6 * n {
            return Err(SascError::arg(
                "states, u_h",
                "n x 6 states and n x 2 inputs",
                format!("{} and {} values", states.len(), u_h.len()),
            ));
        }
        if ctxs.len() != 1 && ctxs.len() != n {
            return Err(SascError::arg(
                "contexts",
                format!("one context or {n}"),
                ctxs.len().to_string(),
            ));
        }
        let row = |c: &mut SharedController, i: usize| {
            let x: State = states[6 * i..6 * i + 6].try_into().expect("6");
            let ctx = &ctxs[if ctxs.len() == 1 { 0 } else { i }];
            c.decide(&x, ctx, [u_h[2 * i], u_h[2 * i + 1]])
        };
        let t = threads.min(n / MIN_ROWS_PER_THREAD).max(1);
        if t == 1 {
            return (0..n).map(|i| row(self, i)).collect();
        }
        let workers: Vec<Mutex<SharedController>> =
            (0..t).map(|_| Mutex::new(self.clone())).collect();
        let out: Vec<Mutex<Option<Result<Decision>>>> = (0..n).map(|_| Mutex::new(None)).collect();
        pool::for_each_index(n, t, &|p, i| {
            let mut c = workers[p].lock().unwrap_or_else(|e| e.into_inner());
            let d = row(&mut c, i);
            *out[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(d);
        });
        out.into_iter()
            .map(|m| {
                m.into_inner()
                    .unwrap_or_else(|e| e.into_inner())
                    .unwrap_or_else(|| {
                        Err(SascError::State("a batched decision was not made".into()))
                    })
            })
            .collect()
    }

    /// The recoverability check of env action `u` at `x`: held for
    /// `recover` s, then the backup (the stabilising feedback of this
    /// decision, on feasible engine commands if `recover_feasible`).
    fn recover_contact(
        &mut self,
        x: &State,
        ctx: &SafetyContext,
        u: &Action,
    ) -> Option<(Reason, usize)> {
        let sac = &self.sac;
        let p = &self.predicate;
        if p.recover_feasible {
            p.recover_contact(x, ctx, u, sac.model(), &mut self.ws, |xk| {
                sac.feedback_feasible(xk)
            })
        } else {
            p.recover_contact(x, ctx, u, sac.model(), &mut self.ws, |xk| sac.feedback(xk))
        }
    }

    /// [`OnUnsafe::Certified`]: of SAC's action `u_sac`, the backup's own
    /// command at `x` and the backup's side command with full main thrust
    /// (and with `rescue_pulse` the two with a full side command the way the
    /// backup turns), the first the recoverability check certifies, else the
    /// one whose predicted first contact comes latest (ties: the earlier
    /// candidate; the pulses only on a hull tilted more than PULSE_TILT).
    fn rescue(&mut self, x: &State, ctx: &SafetyContext, u_sac: &Action) -> Action {
        let Some((_, k_sac)) = self.recover_contact(x, ctx, u_sac) else {
            return *u_sac;
        };
        let fb = self.sac.feedback_feasible(x);
        let mut candidates = [
            self.sac.action_of(&fb),
            self.sac.action_of(&[1.0, fb[1]]),
            [0.0; 2],
            [0.0; 2],
        ];
        let tilted = x[2].abs() > PULSE_TILT;
        let mut n = 2;
        if self.allocator.rescue_pulse {
            // The unsaturated feedback is one more evaluation.
            let turn = self.sac.feedback(x)[1].signum();
            candidates[2] = self.sac.action_of(&[fb[0], turn]);
            candidates[3] = self.sac.action_of(&[1.0, turn]);
            n = 4;
        }
        let mut best = (*u_sac, k_sac);
        // A command already checked would get the same verdict, which could
        // not change the choice (not certified; no later contact than the
        // best so far): saturated feedback often repeats a candidate.
        let mut checked = [*u_sac; 5];
        let mut n_checked = 1;
        for (i, u) in candidates.into_iter().take(n).enumerate() {
            if checked[..n_checked].contains(&u) {
                continue;
            }
            checked[n_checked] = u;
            n_checked += 1;
            match self.recover_contact(x, ctx, &u) {
                None => return u,
                // On an upright hull a pulse is taken only when certified.
                Some((_, k)) if k > best.1 && (i < 2 || tilted) => best = (u, k),
                _ => {}
            }
        }
        best.0
    }
}
