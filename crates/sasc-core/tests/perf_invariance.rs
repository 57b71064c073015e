//! Speed work does not change the physics: fixed seeds and fixed
//! pseudo-random actions give exactly the float64 trajectories (states,
//! rewards, outcomes, engines, contacts, obstacles) and the batched outputs
//! recorded from the unoptimised code (tests/data/fingerprint.json).
//!
//! Re-record only for an intended physics change:
//! `SASC_RECORD_FINGERPRINT=1 cargo test -p sasc-core --test perf_invariance`.

use sasc_core::batch::{BatchEnv, BatchStep};
use sasc_core::env::{EnvConfig, LanderEnv};
use sasc_core::layout::Layout;
use sasc_core::rng::Rng;
use serde_json::{json, Value};

const STEPS: usize = 500;
const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/fingerprint.json");

/// FNV-1a over f64 bit patterns (for the quantities not stored in full).
struct Fnv(u64);
impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn add(&mut self, x: f64) {
        for b in x.to_bits().to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// `STEPS` steps with random actions; a finished episode is reset with the
/// next seed. Returns sampled states and rewards and a hash of everything.
fn single(layout: Layout, config: &str, seed: u64, reset_to: bool) -> Value {
    let cfg = EnvConfig::from_json(Some(config)).unwrap();
    let mut env = LanderEnv::new(layout, cfg).unwrap();
    let mut seed = seed;
    let first = if reset_to {
        env.reset_to(seed, &[8.0, 9.0, 0.1, 1.0, -0.5, 0.2])
            .unwrap()
    } else {
        env.reset(seed)
    };
    let mut states = vec![first.to_vec()];
    let mut rewards = Vec::new();
    let mut h = Fnv::new();
    let mut acts = Rng::new(seed ^ 0x5eed);
    for _ in 0..STEPS {
        let a = [acts.uniform(-1.0, 1.0), acts.uniform(-0.3, 1.0)];
        let r = env.step(a).unwrap();
        r.state.iter().for_each(|x| h.add(*x));
        h.add(r.reward);
        // Every 10th state and reward in full, to show how far a change drifts.
        if env.steps().rem_euclid(10) == 0 {
            states.push(r.state.to_vec());
            rewards.push(r.reward);
        }
        h.add(r.outcome.map_or(0.0, |o| o.code() as f64));
        r.engine.iter().for_each(|x| h.add(*x));
        env.leg_contacts()
            .iter()
            .for_each(|c| h.add(*c as u8 as f64));
        h.add(env.clearance());
        h.add(env.time());
        for c in env.obstacles() {
            [
                c.center[0],
                c.center[1],
                c.radius,
                c.velocity[0],
                c.velocity[1],
            ]
            .iter()
            .for_each(|x| h.add(*x));
        }
        if r.outcome.is_some() {
            seed += 1;
            let s = env.reset(seed);
            s.iter().for_each(|x| h.add(*x));
            states.push(s.to_vec());
        }
    }
    json!({"states": states, "rewards": rewards, "hash": h.0.to_string()})
}

fn batch(layout: Layout, seed: u64, threads: usize) -> Value {
    let n = 37;
    let mut b = BatchEnv::new(layout, EnvConfig::default(), n, seed, 80).unwrap();
    b.set_threads(threads);
    let mut out = BatchStep::new(n);
    let mut acts = Rng::new(seed ^ 0xba7c);
    let mut h = Fnv::new();
    for _ in 0..200 {
        let a: Vec<f64> = (0..2 * n).map(|_| acts.uniform(-1.0, 1.0)).collect();
        b.step(&a, &mut out).unwrap();
        out.states
            .iter()
            .chain(&out.rewards)
            .chain(&out.terminal_states)
            .for_each(|x| h.add(*x));
        out.outcomes.iter().for_each(|x| h.add(*x as f64));
        out.truncated.iter().for_each(|x| h.add(*x as u8 as f64));
    }
    let seeds: Vec<String> = b.episode_seeds().iter().map(|s| s.to_string()).collect();
    json!({"final_states": out.states, "seeds": seeds, "hash": h.0.to_string()})
}

fn fingerprint() -> Value {
    let d = "{}";
    let wind = r#"{"physics": {"enable_wind": true}}"#;
    let nodisp = r#"{"physics": {"dispersion": false, "initial_random": 0.0}}"#;
    json!({
        "open": single(Layout::open(), d, 3, false),
        "moving": single(Layout::moving_obstacles(), d, 4, false),
        "passage": single(Layout::passage(), d, 5, false),
        "open_wind": single(Layout::open(), wind, 6, false),
        "passage_reset_to": single(Layout::passage(), nodisp, 7, true),
        "batch_moving_1": batch(Layout::moving_obstacles(), 1, 1),
        "batch_moving_2": batch(Layout::moving_obstacles(), 2, 2),
        "batch_passage_3": batch(Layout::passage(), 3, 2),
    })
}

/// Largest |a - b| over two equally shaped nested arrays of numbers.
fn max_diff(a: &Value, b: &Value) -> f64 {
    match (a, b) {
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .map(|(p, q)| max_diff(p, q))
            .fold(0.0, f64::max),
        (Value::Number(x), Value::Number(y)) => (x.as_f64().unwrap() - y.as_f64().unwrap()).abs(),
        _ if a == b => 0.0,
        _ => f64::INFINITY,
    }
}

#[test]
fn trajectories_equal_the_recorded_fingerprint() {
    let now = fingerprint();
    if std::env::var_os("SASC_RECORD_FINGERPRINT").is_some() {
        std::fs::write(PATH, serde_json::to_string(&now).unwrap()).unwrap();
        return;
    }
    let text = std::fs::read_to_string(PATH).expect("tests/data/fingerprint.json");
    let want: Value = serde_json::from_str(&text).unwrap();
    let mut bad = Vec::new();
    for (name, w) in want.as_object().unwrap() {
        let g = &now[name];
        for (field, wv) in w.as_object().unwrap() {
            if &g[field] != wv {
                bad.push(format!(
                    "{name}.{field}: max |diff| {:e}",
                    max_diff(&g[field], wv)
                ));
            }
        }
    }
    assert!(bad.is_empty(), "physics changed:\n{}", bad.join("\n"));
}
