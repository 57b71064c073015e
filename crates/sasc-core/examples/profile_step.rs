//! Times env steps and resets in pure Rust (no Python), for profiling:
//! `cargo run --release -p sasc-core --example profile_step [steps]`, or
//! under `valgrind --tool=callgrind` for a load-independent instruction count.

use std::time::Instant;

/// CPU time (s) of every thread of this process so far, from the scheduler's
/// per-thread run time (load-independent, unlike wall time, on a shared
/// machine); 0 where /proc is missing.
fn cpu_seconds() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0.0;
    };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        * 1e-9
}

fn layout() -> Layout {
    let name = std::env::var("LAYOUT").unwrap_or_else(|_| "moving".into());
    Layout::preset(&name).expect("LAYOUT: open, moving or passage")
}

use sasc_core::batch::{BatchEnv, BatchStep};
use sasc_core::env::{EnvConfig, LanderEnv};
use sasc_core::layout::Layout;
use sasc_core::rng::Rng;

fn main() {
    let steps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200_000);
    let mode = std::env::args().nth(2).unwrap_or_else(|| "all".into());
    let mut acts = Rng::new(0);
    if mode == "all" || mode == "step" {
        let mut env = LanderEnv::new(layout(), EnvConfig::default()).unwrap();
        let (mut resets, mut seed) = (0u64, 0u64);
        env.reset(seed);
        let (t0, c0) = (Instant::now(), cpu_seconds());
        for _ in 0..steps {
            let a = [acts.uniform(-1.0, 1.0), acts.uniform(-1.0, 1.0)];
            if env.step(a).unwrap().outcome.is_some() {
                seed += 1;
                resets += 1;
                env.reset(seed);
            }
        }
        let dt = t0.elapsed().as_secs_f64();
        let cpu = cpu_seconds() - c0;
        println!(
            "LanderEnv: {steps} steps + {resets} resets in {dt:.3} s: {:.2} us/step (incl. resets), {:.2} CPU-us/step",
            1e6 * dt / steps as f64,
            1e6 * cpu / steps as f64
        );
    }
    if mode == "all" || mode == "reset" {
        let mut env = LanderEnv::new(layout(), EnvConfig::default()).unwrap();
        let n = steps / 10;
        let t0 = Instant::now();
        for s in 0..n {
            env.reset(s as u64);
        }
        let dt = t0.elapsed().as_secs_f64();
        println!("reset: {:.2} us", 1e6 * dt / n as f64);
    }
    if mode == "all" || mode.starts_with("batch") {
        let n: usize = std::env::var("N")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(256);
        let threads_list: Vec<usize> = if mode == "batch1" {
            vec![1]
        } else {
            vec![1, 2]
        };
        for threads in threads_list {
            let mut b = BatchEnv::new(layout(), EnvConfig::default(), n, 0, 3000).unwrap();
            b.set_threads(threads);
            let mut out = BatchStep::new(n);
            let a: Vec<f64> = (0..2 * n).map(|_| acts.uniform(-1.0, 1.0)).collect();
            let calls = (steps / n).max(1);
            let mut ends = 0;
            b.step(&a, &mut out).unwrap(); // starts the worker threads
            let (t0, c0) = (Instant::now(), cpu_seconds());
            for c in 0..calls {
                // Fresh random actions every call (as a policy would give).
                let a: Vec<f64> = a
                    .iter()
                    .map(|x| x * if c % 2 == 0 { 1.0 } else { -0.5 })
                    .collect();
                b.step(&a, &mut out).unwrap();
                ends += out.outcomes.iter().filter(|o| **o != 0).count();
                ends += out.truncated.iter().filter(|t| **t).count();
            }
            let dt = t0.elapsed().as_secs_f64();
            let cpu = cpu_seconds() - c0;
            println!(
                "batch N={n} threads={threads}: {:.0} env-steps/s, {:.2} CPU-us/env-step ({ends} resets)",
                (calls * n) as f64 / dt,
                1e6 * cpu / (calls * n) as f64
            );
        }
    }
}
