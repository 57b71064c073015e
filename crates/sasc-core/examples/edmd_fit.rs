//! Times (and, under callgrind, counts instructions of) an EDMD fit of the
//! paper basis: `cargo run --release -p sasc-core --example edmd_fit -- [samples] [repeats]`.
//! Data: 10 trajectories of seeded pseudo-random states and inputs.

use std::sync::Arc;
use std::time::Instant;

use sasc_core::koopman::{Edmd, ModelInput, PaperBasis};

/// xorshift64* in [0, 1); deterministic and dependency-free.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let n = args.first().copied().unwrap_or(1_000_000);
    let repeats = args.get(1).copied().unwrap_or(5);
    let n_traj = 10;
    let t_len = n / n_traj;
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let data: Vec<(Vec<f64>, Vec<f64>)> = (0..n_traj)
        .map(|_| {
            let s = (0..(t_len + 1) * 6)
                .map(|_| rng.next() * 4.0 - 2.0)
                .collect();
            let a = (0..t_len * 2).map(|_| rng.next() * 2.0 - 1.0).collect();
            (s, a)
        })
        .collect();
    let mut best = f64::INFINITY;
    let mut check = 0.0;
    for _ in 0..repeats {
        let t = Instant::now();
        let mut e = Edmd::new(Arc::new(PaperBasis), 0.02, ModelInput::Engine).unwrap();
        for (s, a) in &data {
            e.add_trajectory(s, a).unwrap();
        }
        let m = e.fit(1e-10).unwrap();
        best = best.min(t.elapsed().as_secs_f64());
        check = m.coefficients().iter().sum::<f64>();
    }
    println!(
        "{n} samples: best {:.1} ms (checksum {check:.6e})",
        best * 1e3
    );
}
