//! N lander episodes stepped in one call, with auto-reset, in parallel.
//!
//! Each env draws its next episode seed from its own stream (derived from
//! the batch seed and its index), and envs never share state, so results are
//! bit-identical whatever the thread count.

use crate::env::{EnvConfig, LanderEnv};
use crate::error::{Result, SascError};
use crate::layout::Layout;
use crate::rng::{derive_seed, Rng};
use crate::scene::STATE_DIM;

/// Minimum envs per thread worth a thread spawn (spawning costs ~10 us).
const MIN_PER_THREAD: usize = 32;

/// Output buffers of one batched step, each of length N (x6 for states).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BatchStep {
    /// States after the step (after auto-reset for envs that finished), (N*6).
    pub states: Vec<f64>,
    /// Rewards of the step.
    pub rewards: Vec<f64>,
    /// Outcome codes: 0 flying, 1..4 see [`crate::env::Outcome::code`].
    pub outcomes: Vec<u8>,
    /// True where the episode hit `max_steps` (time limit) without an outcome.
    pub truncated: Vec<bool>,
    /// State before the auto-reset for finished/truncated envs, else the state (N*6).
    pub terminal_states: Vec<f64>,
}

impl BatchStep {
    /// Buffers for `n` envs.
    pub fn new(n: usize) -> BatchStep {
        BatchStep {
            states: vec![0.0; n * STATE_DIM],
            rewards: vec![0.0; n],
            outcomes: vec![0; n],
            truncated: vec![false; n],
            terminal_states: vec![0.0; n * STATE_DIM],
        }
    }
}

struct Slot {
    env: LanderEnv,
    seeds: Rng,
    /// Seed the current episode was reset with.
    seed: u64,
}

impl Slot {
    fn next_seed(&mut self) -> u64 {
        self.seed = self.seeds.next_u64();
        self.seed
    }
}

/// A batch of independent envs in the same layout.
pub struct BatchEnv {
    slots: Vec<Slot>,
    threads: usize,
    max_steps: u64,
}

impl BatchEnv {
    /// `n` envs seeded from `seed`; `max_steps` (0 = none) truncates episodes.
    pub fn new(
        layout: Layout,
        config: EnvConfig,
        n: usize,
        seed: u64,
        max_steps: u64,
    ) -> Result<BatchEnv> {
        if n == 0 {
            return Err(SascError::arg("n", "at least 1 env", "0"));
        }
        let mut slots = Vec::with_capacity(n);
        for i in 0..n {
            let env = LanderEnv::new(layout.clone(), config.clone())?;
            let seeds = Rng::new(derive_seed(seed, i as u64));
            let mut slot = Slot {
                env,
                seeds,
                seed: 0,
            };
            let s = slot.next_seed();
            slot.env.reset(s);
            slots.push(slot);
        }
        let threads = std::thread::available_parallelism().map_or(1, |p| p.get());
        Ok(BatchEnv {
            slots,
            threads,
            max_steps,
        })
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Always false (a batch has at least one env).
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Sets the number of worker threads (results do not depend on it).
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    /// Re-seeds every env's stream from `seed` and resets all envs.
    pub fn reset(&mut self, seed: u64, states: &mut [f64]) -> Result<()> {
        self.check_len("states", states.len(), STATE_DIM)?;
        for (i, (slot, out)) in self
            .slots
            .iter_mut()
            .zip(states.chunks_mut(STATE_DIM))
            .enumerate()
        {
            slot.seeds = Rng::new(derive_seed(seed, i as u64));
            let s = slot.next_seed();
            out.copy_from_slice(&slot.env.reset(s));
        }
        Ok(())
    }

    /// Current states (N*6).
    pub fn states(&self, states: &mut [f64]) -> Result<()> {
        self.check_len("states", states.len(), STATE_DIM)?;
        for (slot, out) in self.slots.iter().zip(states.chunks_mut(STATE_DIM)) {
            out.copy_from_slice(&slot.env.state());
        }
        Ok(())
    }

    /// The seed each env's current episode was reset with: a
    /// [`LanderEnv`] reset with it and given the same actions follows the
    /// same states bit for bit.
    pub fn episode_seeds(&self) -> Vec<u64> {
        self.slots.iter().map(|s| s.seed).collect()
    }

    /// The env at `i` (for inspection).
    pub fn env(&self, i: usize) -> Option<&LanderEnv> {
        self.slots.get(i).map(|s| &s.env)
    }

    fn check_len(&self, name: &str, got: usize, per: usize) -> Result<()> {
        let n = self.slots.len();
        if got != n * per {
            return Err(SascError::arg(
                name,
                format!("{} values ({n} x {per})", n * per),
                got.to_string(),
            ));
        }
        Ok(())
    }

    /// Steps every env with `actions` (N*2, row-major); finished envs are
    /// reset with their next seed. Any non-finite action rejects the whole
    /// call before any env moves.
    pub fn step(&mut self, actions: &[f64], out: &mut BatchStep) -> Result<()> {
        let n = self.slots.len();
        self.check_len("actions", actions.len(), 2)?;
        if let Some(i) = actions.iter().position(|a| !a.is_finite()) {
            return Err(SascError::arg(
                "actions",
                "finite values",
                format!("{} at env {}, component {}", actions[i], i / 2, i % 2),
            ));
        }
        if out.rewards.len() != n {
            *out = BatchStep::new(n);
        }
        let max_steps = self.max_steps;
        let threads = self.threads.min(n / MIN_PER_THREAD).max(1);
        let chunk = n.div_ceil(threads);
        let work = |slots: &mut [Slot],
                    acts: &[f64],
                    st: &mut [f64],
                    rw: &mut [f64],
                    oc: &mut [u8],
                    tr: &mut [bool],
                    ts: &mut [f64]| {
            for (k, slot) in slots.iter_mut().enumerate() {
                let a = [acts[2 * k], acts[2 * k + 1]];
                // Finite actions on a live env cannot fail.
                let r = slot.env.step(a).expect("finite action on a live env");
                let term = &mut ts[k * STATE_DIM..(k + 1) * STATE_DIM];
                term.copy_from_slice(&r.state);
                rw[k] = r.reward;
                oc[k] = r.outcome.map_or(0, |o| o.code());
                tr[k] = r.outcome.is_none() && max_steps > 0 && slot.env.steps() >= max_steps;
                let s = if r.outcome.is_some() || tr[k] {
                    let seed = slot.next_seed();
                    slot.env.reset(seed)
                } else {
                    r.state
                };
                st[k * STATE_DIM..(k + 1) * STATE_DIM].copy_from_slice(&s);
            }
        };
        if threads == 1 {
            work(
                &mut self.slots,
                actions,
                &mut out.states,
                &mut out.rewards,
                &mut out.outcomes,
                &mut out.truncated,
                &mut out.terminal_states,
            );
            return Ok(());
        }
        std::thread::scope(|scope| {
            let parts = self
                .slots
                .chunks_mut(chunk)
                .zip(actions.chunks(2 * chunk))
                .zip(out.states.chunks_mut(STATE_DIM * chunk))
                .zip(out.rewards.chunks_mut(chunk))
                .zip(out.outcomes.chunks_mut(chunk))
                .zip(out.truncated.chunks_mut(chunk))
                .zip(out.terminal_states.chunks_mut(STATE_DIM * chunk));
            let mut first = None;
            for ((((((sl, ac), st), rw), oc), tr), ts) in parts {
                if first.is_none() {
                    first = Some((sl, ac, st, rw, oc, tr, ts));
                    continue;
                }
                let work = &work;
                scope.spawn(move || work(sl, ac, st, rw, oc, tr, ts));
            }
            // The calling thread does the first chunk itself.
            if let Some((sl, ac, st, rw, oc, tr, ts)) = first {
                work(sl, ac, st, rw, oc, tr, ts);
            }
        });
        Ok(())
    }
}
