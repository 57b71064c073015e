//! Shared helper: an exactly known control-affine lander-like system that the
//! paper basis can represent, and data from it.
#![allow(dead_code)]

use sasc_core::koopman::{Edmd, KoopmanModel, ModelInput, PaperBasis};
use sasc_core::layout::{Side, Spawner};
use sasc_core::{Circle, SafetyContext};
use std::sync::Arc;

pub const DT: f64 = 0.02;
pub const THRUST: f64 = 15.0;
pub const GRAVITY: f64 = 10.0;
pub const TORQUE: f64 = 4.0;

/// True dynamics in engine-input form (main in [0, 1], side in [-1, 1]).
pub fn truth(x: &[f64; 6], u: &[f64; 2]) -> [f64; 6] {
    let (s, c) = x[2].sin_cos();
    [
        x[0] + DT * x[3],
        x[1] + DT * x[4],
        x[2] + DT * x[5],
        x[3] + DT * (-THRUST * u[0] * s),
        x[4] + DT * (THRUST * u[0] * c - GRAVITY),
        x[5] + DT * (-TORQUE * u[1]),
    ]
}

/// Tiny deterministic LCG in [0, 1).
pub struct Lcg(pub u64);
impl Lcg {
    pub fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// A state drawn component by component (in index order) from
    /// `[lo[i], hi[i])`.
    pub fn state(&mut self, lo: [f64; 6], hi: [f64; 6]) -> [f64; 6] {
        std::array::from_fn(|i| self.range(lo[i], hi[i]))
    }
}

/// A safety context with the given ground, bounds and obstacles, legs never
/// crashing.
pub fn context(ground_y: f64, bounds: [f64; 4], obstacles: Vec<Circle>) -> SafetyContext {
    SafetyContext {
        legs_crash: false,
        ground_y,
        bounds,
        obstacles,
    }
}

/// A still circular obstacle.
pub fn still(center: [f64; 2], radius: f64) -> Circle {
    Circle {
        center,
        radius,
        velocity: [0.0, 0.0],
    }
}

/// `n_traj` trajectories of `len` steps with random inputs from random starts.
pub fn data(n_traj: usize, len: usize, seed: u64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut r = Lcg(seed);
    (0..n_traj)
        .map(|_| {
            let mut x = r.state(
                [2.0, 3.0, -0.5, -2.0, -2.0, -1.0],
                [18.0, 15.0, 0.5, 2.0, 2.0, 1.0],
            );
            let mut s = x.to_vec();
            let mut a = Vec::new();
            for _ in 0..len {
                let u = [r.range(0.0, 1.0), r.range(-1.0, 1.0)];
                x = truth(&x, &u);
                s.extend_from_slice(&x);
                a.extend_from_slice(&u);
            }
            (s, a)
        })
        .collect()
}

/// The exactly fitted model of [`truth`].
pub fn fitted() -> KoopmanModel {
    let mut e = Edmd::new(Arc::new(PaperBasis), DT, ModelInput::Engine).unwrap();
    for (s, a) in data(8, 200, 7) {
        e.add_trajectory(&s, &a).unwrap();
    }
    e.fit(0.0).unwrap()
}

/// A spawner of obstacles with the given radius and speed ranges, from the
/// given side, without delay.
pub fn spawner(radius: [f64; 2], speed: [f64; 2], side: Side) -> Spawner {
    Spawner {
        radius,
        speed,
        side,
        delay: [0.0, 0.0],
    }
}
