//! Equal seeds give bit-identical episodes, and the batched API equals
//! single-env stepping whatever the thread count.

use sasc_core::batch::{BatchEnv, BatchStep};
use sasc_core::env::{EnvConfig, LanderEnv};
use sasc_core::layout::Layout;
use sasc_core::rng::{derive_seed, Rng};

fn rollout(layout: Layout, seed: u64, steps: usize) -> Vec<[f64; 6]> {
    let mut env = LanderEnv::new(layout, EnvConfig::default()).unwrap();
    let mut out = vec![env.reset(seed)];
    let mut rng = Rng::new(77);
    for _ in 0..steps {
        let r = env
            .step([rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)])
            .unwrap();
        out.push(r.state);
        if r.outcome.is_some() {
            break;
        }
    }
    out
}

#[test]
fn same_seed_same_bits_different_seed_differs() {
    for layout in [
        Layout::open(),
        Layout::moving_obstacles(),
        Layout::passage(),
    ] {
        let a = rollout(layout.clone(), 11, 300);
        let b = rollout(layout.clone(), 11, 300);
        let bits = |v: &Vec<[f64; 6]>| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
        let c = rollout(layout, 12, 300);
        assert_ne!(a[0], c[0]);
    }
}

#[test]
fn reusing_an_env_equals_a_fresh_env() {
    let mut env = LanderEnv::new(Layout::moving_obstacles(), EnvConfig::default()).unwrap();
    env.reset(1);
    for _ in 0..100 {
        if env.step([0.9, 0.2]).unwrap().outcome.is_some() {
            break;
        }
    }
    let mut fresh = LanderEnv::new(Layout::moving_obstacles(), EnvConfig::default()).unwrap();
    assert_eq!(env.reset(5), fresh.reset(5));
    for _ in 0..50 {
        assert_eq!(
            env.step([0.4, -0.8]).unwrap(),
            fresh.step([0.4, -0.8]).unwrap()
        );
        assert_eq!(env.obstacles(), fresh.obstacles());
    }
}

fn batch_run(threads: usize, n: usize, steps: usize) -> Vec<BatchStep> {
    let mut b = BatchEnv::new(Layout::passage(), EnvConfig::default(), n, 3, 200).unwrap();
    b.set_threads(threads);
    let mut rng = Rng::new(4);
    let mut out = BatchStep::new(n);
    let mut all = Vec::new();
    for _ in 0..steps {
        let acts: Vec<f64> = (0..2 * n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        b.step(&acts, &mut out).unwrap();
        all.push(out.clone());
    }
    all
}

#[test]
fn batch_is_thread_count_independent_and_equals_single_envs() {
    let n = 80;
    let one = batch_run(1, n, 250);
    let two = batch_run(2, n, 250);
    assert_eq!(one, two);
    assert!(
        one.iter().any(|s| s.outcomes.iter().any(|&o| o != 0)),
        "some episode should end"
    );
    assert!(
        one.iter().any(|s| s.truncated.iter().any(|&t| t)),
        "some episode should be truncated"
    );

    // Env 7 replayed alone: seeds from its own stream, reset on end.
    let i = 7;
    let mut seeds = Rng::new(derive_seed(3, i as u64));
    let mut env = LanderEnv::new(Layout::passage(), EnvConfig::default()).unwrap();
    env.reset(seeds.next_u64());
    let mut rng = Rng::new(4);
    for step in one.iter() {
        let acts: Vec<f64> = (0..2 * n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let r = env.step([acts[2 * i], acts[2 * i + 1]]).unwrap();
        assert_eq!(&step.terminal_states[6 * i..6 * i + 6], &r.state);
        assert_eq!(step.outcomes[i], r.outcome.map_or(0, |o| o.code()));
        if r.outcome.is_some() || env.steps() >= 200 {
            env.reset(seeds.next_u64());
        }
        assert_eq!(&step.states[6 * i..6 * i + 6], &env.state());
    }
}

#[test]
fn batch_rejects_bad_actions_without_moving() {
    let mut b = BatchEnv::new(Layout::open(), EnvConfig::default(), 4, 0, 0).unwrap();
    let mut before = vec![0.0; 24];
    b.states(&mut before).unwrap();
    let mut out = BatchStep::new(4);
    assert!(b.step(&[0.0; 6], &mut out).is_err());
    let mut acts = vec![0.0; 8];
    acts[5] = f64::NAN;
    assert!(b.step(&acts, &mut out).is_err());
    let mut after = vec![0.0; 24];
    b.states(&mut after).unwrap();
    assert_eq!(before, after);
    assert!(BatchEnv::new(Layout::open(), EnvConfig::default(), 0, 0, 0).is_err());
}
