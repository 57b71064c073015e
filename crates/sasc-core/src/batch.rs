//! N lander episodes stepped in one call, with auto-reset, in parallel.
//!
//! Each env draws its next episode seed from its own stream (derived from
//! the batch seed and its index), and envs never share state, so results are
//! bit-identical whatever the thread count.
//!
//! Threads: the process's pool (`pool::for_each_index`, shared with batched
//! decisions; a batch stepped while another thread holds it steps on the
//! caller alone); the calling thread works too. Each thread owns a fixed,
//! contiguous share of the envs, so an env's rapier world stays in the cache
//! of the core that stepped it last; a thread that finishes its share early
//! takes the rest of another's in small chunks, so a thread the OS delays (a
//! shared machine) does not hold the call up for long.
//!
//! Speed: each env owns a rapier world, so a batch step walks N worlds that
//! are cold in cache, where a single env's stays hot; that, not rapier's
//! allocations, is why a batch env-step costs more than a single env's. The
//! per-step solver scratch is one per thread (see `Lander::step`) rather
//! than per world. Figures and the command that measures them:
//! docs/ecosystem.md, "Speed".

use std::sync::Mutex;

use crate::env::{EnvConfig, LanderEnv};
use crate::error::{Result, SascError};
use crate::layout::Layout;
use crate::limits::{ensure_count, MAX_BATCH_ENVS};
use crate::pool;
use crate::rng::{derive_seed, Rng};
use crate::scene::{State, STATE_DIM};

/// Minimum envs per thread worth waking a worker: a wake-up costs about as
/// much as a couple of env steps (docs/ecosystem.md, "Speed").
const MIN_PER_THREAD: usize = 16;
/// Chunks per thread's share: the unit a thread that finished early takes
/// from another's share.
const CHUNKS_PER_THREAD: usize = 8;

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

/// When a finished episode is reset (Gymnasium's autoreset modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Autoreset {
    /// In the step that ended it: that step returns the next episode's first
    /// state (the last one is in [`BatchStep::terminal_states`]).
    #[default]
    SameStep,
    /// In the next step, which ignores that env's action and returns the
    /// first state with reward 0 and no outcome.
    NextStep,
}

struct Slot {
    env: LanderEnv,
    seeds: Rng,
    /// Seed the current episode was reset with.
    seed: u64,
    /// The episode ended and waits for its `NextStep` reset.
    pending: bool,
}

impl Slot {
    fn next_seed(&mut self) -> u64 {
        self.seed = self.seeds.next_u64();
        self.seed
    }

    /// Resets with the stream's next seed.
    fn restart(&mut self) -> State {
        self.pending = false;
        let seed = self.next_seed();
        self.env.reset(seed)
    }
}

/// A batch of independent envs in the same layout.
pub struct BatchEnv {
    slots: Vec<Slot>,
    threads: usize,
    /// Cores the OS lends this process: more threads than that only
    /// preempt each other while the caller spins for them (N = 64 on 2
    /// cores: 308k env-steps/s on 2 threads, 108k on 4).
    cores: usize,
    max_steps: u64,
    autoreset: Autoreset,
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
        // Checked before any env is built: 1e7 envs would abort the process.
        ensure_count("n", n, 1, MAX_BATCH_ENVS)?;
        config.validate()?;
        let mut slots = Vec::new();
        slots
            .try_reserve_exact(n)
            .map_err(|_| SascError::arg("n", "a batch that fits in memory", n.to_string()))?;
        for i in 0..n {
            let env = LanderEnv::new(layout.clone(), config.clone())?;
            let seeds = Rng::new(derive_seed(seed, i as u64));
            let mut slot = Slot {
                env,
                seeds,
                seed: 0,
                pending: false,
            };
            slot.restart();
            slots.push(slot);
        }
        let cores = std::thread::available_parallelism().map_or(1, |p| p.get());
        Ok(BatchEnv {
            slots,
            threads: cores,
            cores,
            max_steps,
            autoreset: Autoreset::default(),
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

    /// Sets the number of threads (results do not depend on it); at most
    /// the available cores are used.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    /// Sets when finished episodes are reset (default [`Autoreset::SameStep`]).
    pub fn set_autoreset(&mut self, mode: Autoreset) {
        self.autoreset = mode;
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
            out.copy_from_slice(&slot.restart());
        }
        Ok(())
    }

    /// Resets the envs where `mask` is true: an env with `Some(seed)` first
    /// re-seeds its stream from that seed alone (equal seeds, equal
    /// episodes), one with `None` continues its stream. `states` (N*6)
    /// receives every env's current state.
    pub fn reset_envs(
        &mut self,
        seeds: &[Option<u64>],
        mask: &[bool],
        states: &mut [f64],
    ) -> Result<()> {
        self.check_len("seeds", seeds.len(), 1)?;
        self.check_len("mask", mask.len(), 1)?;
        self.check_len("states", states.len(), STATE_DIM)?;
        for ((slot, out), (seed, &on)) in self
            .slots
            .iter_mut()
            .zip(states.chunks_mut(STATE_DIM))
            .zip(seeds.iter().zip(mask))
        {
            if on {
                if let Some(s) = seed {
                    slot.seeds = Rng::new(derive_seed(*s, 0));
                }
                slot.restart();
            }
            out.copy_from_slice(&slot.env.state());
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
        let (max_steps, autoreset) = (self.max_steps, self.autoreset);
        let threads = self.threads.min(self.cores).min(n / MIN_PER_THREAD).max(1);
        if threads == 1 {
            return step_range(
                &mut self.slots,
                actions,
                &mut out.states,
                &mut out.rewards,
                &mut out.outcomes,
                &mut out.truncated,
                &mut out.terminal_states,
                max_steps,
                autoreset,
            );
        }
        // Chunks in env order: the pool hands each thread the same
        // contiguous run of them every call.
        let chunk = n.div_ceil(threads * CHUNKS_PER_THREAD);
        let o = out;
        let chunks: Vec<Mutex<Option<Chunk<'_>>>> = self
            .slots
            .chunks_mut(chunk)
            .zip(actions.chunks(2 * chunk))
            .zip(o.states.chunks_mut(STATE_DIM * chunk))
            .zip(o.rewards.chunks_mut(chunk))
            .zip(o.outcomes.chunks_mut(chunk))
            .zip(o.truncated.chunks_mut(chunk))
            .zip(o.terminal_states.chunks_mut(STATE_DIM * chunk))
            .map(|((((((slots, acts), st), rw), oc), tr), ts)| {
                Mutex::new(Some(Chunk {
                    slots,
                    acts,
                    st,
                    rw,
                    oc,
                    tr,
                    ts,
                }))
            })
            .collect();
        let first_error = Mutex::new(None);
        pool::for_each_index(chunks.len(), threads, &|_, i| {
            let taken = chunks[i].lock().unwrap_or_else(|e| e.into_inner()).take();
            let Some(c) = taken else { return };
            if let Err(e) = step_range(
                c.slots, c.acts, c.st, c.rw, c.oc, c.tr, c.ts, max_steps, autoreset,
            ) {
                first_error
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .get_or_insert(e);
            }
        });
        match first_error.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// One chunk of neighbouring envs with their actions and output rows.
struct Chunk<'a> {
    slots: &'a mut [Slot],
    acts: &'a [f64],
    st: &'a mut [f64],
    rw: &'a mut [f64],
    oc: &'a mut [u8],
    tr: &'a mut [bool],
    ts: &'a mut [f64],
}

/// Steps `slots` (with their actions and output rows), auto-resetting
/// finished or truncated episodes as `autoreset` says.
#[allow(clippy::too_many_arguments)]
fn step_range(
    slots: &mut [Slot],
    acts: &[f64],
    st: &mut [f64],
    rw: &mut [f64],
    oc: &mut [u8],
    tr: &mut [bool],
    ts: &mut [f64],
    max_steps: u64,
    autoreset: Autoreset,
) -> Result<()> {
    for (k, slot) in slots.iter_mut().enumerate() {
        let row = k * STATE_DIM..(k + 1) * STATE_DIM;
        if slot.pending {
            let s = slot.restart();
            ts[row.clone()].copy_from_slice(&s);
            st[row].copy_from_slice(&s);
            (rw[k], oc[k], tr[k]) = (0.0, 0, false);
            continue;
        }
        let a = [acts[2 * k], acts[2 * k + 1]];
        // Cannot fail (finite actions, live env), but an error beats a panic.
        let r = slot.env.step(a)?;
        ts[row.clone()].copy_from_slice(&r.state);
        rw[k] = r.reward;
        oc[k] = r.outcome.map_or(0, |o| o.code());
        tr[k] = r.outcome.is_none() && max_steps > 0 && slot.env.steps() >= max_steps;
        let ended = r.outcome.is_some() || tr[k];
        let s = match (ended, autoreset) {
            (true, Autoreset::SameStep) => slot.restart(),
            (true, Autoreset::NextStep) => {
                slot.pending = true;
                r.state
            }
            (false, _) => r.state,
        };
        st[row].copy_from_slice(&s);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(threads: &[usize]) -> Vec<BatchStep> {
        let n = 37; // not a multiple of the chunk
        let mut b =
            BatchEnv::new(Layout::moving_obstacles(), EnvConfig::default(), n, 9, 25).unwrap();
        let mut acts = Rng::new(4);
        let mut outs = Vec::new();
        for k in 0..40 {
            b.set_threads(threads[k % threads.len()]);
            let a: Vec<f64> = (0..2 * n).map(|_| acts.uniform(-1.0, 1.0)).collect();
            let mut out = BatchStep::new(n);
            b.step(&a, &mut out).unwrap();
            outs.push(out);
        }
        outs
    }

    #[test]
    fn pool_results_equal_serial_whatever_the_thread_changes() {
        // Changing the thread count between calls changes the participants; more
        // threads than cores are capped at the cores.
        assert_eq!(run(&[1]), run(&[2, 3, 1, 2, 4]));
    }

    #[test]
    fn batch_trajectories_equal_single_envs_at_one_and_two_threads() {
        // Every env of the batch, at 1 and 2 threads, follows a LanderEnv
        // reset with that env's episode seed and given the same actions.
        let (n, steps) = (40, 120);
        for layout in [
            Layout::open(),
            Layout::moving_obstacles(),
            Layout::passage(),
        ] {
            for seed in [0, 5, 101] {
                let mut runs = Vec::new();
                for threads in [1, 2] {
                    let mut b =
                        BatchEnv::new(layout.clone(), EnvConfig::default(), n, seed, 60).unwrap();
                    b.set_threads(threads);
                    let mut singles: Vec<LanderEnv> = b
                        .episode_seeds()
                        .iter()
                        .map(|&s| {
                            let mut e =
                                LanderEnv::new(layout.clone(), EnvConfig::default()).unwrap();
                            e.reset(s);
                            e
                        })
                        .collect();
                    let mut acts = Rng::new(seed + 1);
                    let mut out = BatchStep::new(n);
                    let mut states = Vec::new();
                    for _ in 0..steps {
                        let a: Vec<f64> = (0..2 * n).map(|_| acts.uniform(-1.0, 1.0)).collect();
                        b.step(&a, &mut out).unwrap();
                        let next = b.episode_seeds();
                        for (i, e) in singles.iter_mut().enumerate() {
                            let r = e.step([a[2 * i], a[2 * i + 1]]).unwrap();
                            let row = i * STATE_DIM..(i + 1) * STATE_DIM;
                            assert_eq!(out.terminal_states[row.clone()], r.state, "env {i}");
                            assert_eq!(out.rewards[i].to_bits(), r.reward.to_bits());
                            assert_eq!(out.outcomes[i], r.outcome.map_or(0, |o| o.code()));
                            if r.outcome.is_some() || out.truncated[i] {
                                e.reset(next[i]);
                            }
                            assert_eq!(out.states[row], e.state(), "env {i} after reset");
                        }
                        states.extend_from_slice(&out.states);
                    }
                    runs.push(states);
                }
                assert_eq!(runs[0], runs[1], "{} seed {seed}", layout.name);
            }
        }
    }

    #[test]
    fn next_step_autoreset_resets_one_call_later_with_the_same_episode() {
        let (n, limit) = (3, 5);
        let make = |mode| {
            let mut b = BatchEnv::new(Layout::open(), EnvConfig::default(), n, 2, limit).unwrap();
            b.set_autoreset(mode);
            b
        };
        let (mut same, mut next) = (make(Autoreset::SameStep), make(Autoreset::NextStep));
        let acts = vec![0.0; 2 * n];
        let (mut a, mut b) = (BatchStep::new(n), BatchStep::new(n));
        for _ in 0..limit {
            same.step(&acts, &mut a).unwrap();
            next.step(&acts, &mut b).unwrap();
        }
        assert!(a.truncated.iter().all(|&t| t) && b.truncated.iter().all(|&t| t));
        assert_eq!(a.terminal_states, b.terminal_states);
        assert_eq!(
            b.states, b.terminal_states,
            "NextStep returns the last state"
        );
        let first = a.states.clone();
        next.step(&acts, &mut b).unwrap();
        assert_eq!(b.states, first, "then the next episode's first state");
        assert_eq!(b.rewards, vec![0.0; n]);
        assert!(b.truncated.iter().all(|&t| !t) && b.outcomes.iter().all(|&o| o == 0));
    }

    #[test]
    fn reset_envs_reseeds_only_the_masked_envs() {
        let mut b =
            BatchEnv::new(Layout::moving_obstacles(), EnvConfig::default(), 3, 4, 0).unwrap();
        let mut s0 = vec![0.0; 18];
        b.states(&mut s0).unwrap();
        let mut s = vec![0.0; 18];
        b.reset_envs(&[Some(7), None, Some(7)], &[true, false, true], &mut s)
            .unwrap();
        assert_eq!(s[6..12], s0[6..12], "unmasked env keeps its episode");
        assert_eq!(s[0..6], s[12..18], "equal seeds give equal episodes");
        assert_ne!(s[0..6], s0[0..6]);
        assert!(b.reset_envs(&[None], &[true], &mut s).is_err());
    }
}
