//! Safety-aware shared control: the learned model, the safety cost, SAC and
//! the Sa-MDA allocator behind one `decide` call (allocation-free).

use std::sync::Arc;

use crate::allocator::{Allocator, Mode, Reason, UnsafePredicate};
use crate::cost::SafetyCost;
use crate::error::{ensure_finite, Result};
use crate::koopman::{KoopmanModel, Workspace};
use crate::sac::{Sac, SacConfig, SacOutput};
use crate::scene::{Action, SafetyContext, State};

/// One shared-control decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Applied action.
    pub u: Action,
    /// The autonomy's action (SAC).
    pub u_a: Action,
    /// Who decided.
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
        let verdict = self
            .predicate
            .check(x, ctx, &u_h, self.sac.model(), &mut self.ws);
        let (u, mode, reason) = self.allocator.allocate(verdict, &u_h, &out.u_a);
        Ok(Decision {
            u,
            u_a: out.u_a,
            mode,
            reason,
        })
    }
}
