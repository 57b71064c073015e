//! Prints a hash of every state, reward and outcome `BatchEnv` returns over
//! a fixed run (3 layouts, 3 seeds, 1 and 2 threads), to check that a change
//! keeps trajectories bit-identical:
//! `cargo run --release -p sasc-core --example batch_fingerprint`.

use std::hash::Hasher;

use sasc_core::batch::{BatchEnv, BatchStep};
use sasc_core::env::EnvConfig;
use sasc_core::layout::Layout;
use sasc_core::rng::Rng;

/// FNV-1a over the bits (stable across runs and Rust versions).
struct Fnv(u64);
impl Hasher for Fnv {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 ^ *b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
}

fn main() {
    let n = 53;
    for name in ["open", "moving", "passage"] {
        for seed in [0u64, 7, 101] {
            let mut line = format!("{name:8} seed {seed:3}:");
            for threads in [1, 2] {
                let layout = Layout::preset(name).unwrap();
                let mut b = BatchEnv::new(layout, EnvConfig::default(), n, seed, 400).unwrap();
                b.set_threads(threads);
                let mut out = BatchStep::new(n);
                let mut acts = Rng::new(seed ^ 0x5eed);
                let mut counts = [0usize; 10];
                let mut h = Fnv(0xcbf2_9ce4_8422_2325);
                let mut s = vec![0.0; 6 * n];
                b.states(&mut s).unwrap();
                for k in 0..800 {
                    // Random actions (ground contacts, crashes), then a noisy
                    // hover (random actions crash within ~2 s, before any
                    // moving obstacle arrives).
                    let random = k < 200;
                    let a: Vec<f64> = s
                        .chunks(6)
                        .flat_map(|x| {
                            let main = 0.4 * (10.0 - x[1]) - 0.8 * x[4] + acts.uniform(-0.3, 0.3);
                            let side = 3.0 * x[2] + 1.5 * x[5] + acts.uniform(-0.6, 0.6);
                            if random {
                                [acts.uniform(-1.0, 1.0), acts.uniform(-1.0, 1.0)]
                            } else {
                                [main, side]
                            }
                        })
                        .collect();
                    b.step(&a, &mut out).unwrap();
                    s.copy_from_slice(&out.states);
                    for (k, o) in out.outcomes.iter().enumerate() {
                        counts[*o as usize + 5 * out.truncated[k] as usize] += 1;
                    }
                    for x in out
                        .states
                        .iter()
                        .chain(&out.terminal_states)
                        .chain(&out.rewards)
                    {
                        h.write_u64(x.to_bits());
                    }
                    h.write(&out.outcomes);
                    for t in &out.truncated {
                        h.write_u8(*t as u8);
                    }
                }
                line += &format!(" t{threads} {:016x}", h.finish());
                if threads == 1 {
                    // Outcome counts 1..4 (success, ground, obstacle, bounds), then truncations.
                    line += &format!(" {:?} trunc {}", &counts[1..5], counts[5]);
                }
            }
            println!("{line}");
        }
    }
}
