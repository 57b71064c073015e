//! Times the parts of one SaSC decision on states met in flight, in pure
//! Rust: `cargo run --release -p sasc-core --example profile_sac [model.json] [layout]`.
//! A noisy hover feedback flies the env (moving obstacles by default);
//! every visited state is timed through the model step, the
//! Jacobian step, the cost, SAC and the full decision.

use std::sync::Arc;
use std::time::Instant;

use sasc_core::allocator::{Allocator, UnsafePredicate};
use sasc_core::cost::SafetyCost;
use sasc_core::env::{EnvConfig, LanderEnv};
use sasc_core::koopman::KoopmanModel;
use sasc_core::layout::Layout;
use sasc_core::rng::Rng;
use sasc_core::sac::{Sac, SacConfig};
use sasc_core::scene::{Action, SafetyContext, State};
use sasc_core::shared::SharedController;

fn per_call(t: Instant, n: usize) -> f64 {
    1e6 * t.elapsed().as_secs_f64() / n as f64
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "python/sasc/control/models/moving.json".into());
    let layout = match std::env::args().nth(2).as_deref() {
        Some("open") => Layout::open(),
        Some("passage") => Layout::passage(),
        _ => Layout::moving_obstacles(),
    };
    let model =
        Arc::new(KoopmanModel::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap());
    let mut ctl = SharedController::new(
        model.clone(),
        SafetyCost::default(),
        SacConfig::default(),
        UnsafePredicate::default(),
        Allocator::default(),
    )
    .unwrap();
    // Visit states: the shared controller flies with a noisy operator.
    let mut env = LanderEnv::new(layout, EnvConfig::default()).unwrap();
    let mut rng = Rng::new(1);
    let mut samples: Vec<(State, SafetyContext, Action)> = Vec::new();
    let mut seed = 0;
    env.reset(seed);
    while samples.len() < 5000 {
        let x = env.state();
        let ctx = env.safety_context();
        let uh = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        samples.push((x, ctx, uh));
        // A noisy hover feedback visits the states (independent of the
        // controller under test, so timings compare across code changes).
        let hover = [
            (0.2 - 0.8 * x[4] + 0.3 * uh[0]).clamp(-1.0, 1.0),
            (4.0 * x[2] + 1.5 * x[5] - 0.3 * x[3] + 0.4 * uh[1]).clamp(-1.0, 1.0),
        ];
        if env.step(hover).unwrap().outcome.is_some() {
            seed += 1;
            env.reset(seed);
        }
    }
    let n = samples.len();
    let mut ws = model.workspace();
    let mut sink = 0.0;
    let t = Instant::now();
    for (x, _, u) in &samples {
        for _ in 0..10 {
            sink += model.step_ws(x, u, &mut ws)[0];
        }
    }
    println!("model step      {:7.3} us", per_call(t, 10 * n));
    let t = Instant::now();
    for (x, _, u) in &samples {
        for _ in 0..10 {
            sink += model.step_jac_ws(x, u, &mut ws).1[0][0];
        }
    }
    println!("step+jacobians  {:7.3} us", per_call(t, 10 * n));
    let cost = SafetyCost::default();
    let mut g = [0.0; 6];
    let t = Instant::now();
    for (x, c, _) in &samples {
        for k in 0..10 {
            sink += cost.eval_grad(x, k as f64 * 0.1, c, &mut g);
        }
    }
    println!(
        "cost+gradient   {:7.3} us ({} obstacles)",
        per_call(t, 10 * n),
        samples[0].1.obstacles.len()
    );
    let pred = UnsafePredicate::default();
    let t = Instant::now();
    for (x, c, u) in &samples {
        sink += pred.check(x, c, u, &model, &mut ws).is_some() as u8 as f64;
    }
    println!("unsafe check    {:7.3} us", per_call(t, n));
    let mut sac = Sac::new(model.clone(), SafetyCost::default(), SacConfig::default()).unwrap();
    let t = Instant::now();
    let mut applied = 0;
    for (x, c, u) in &samples {
        let o = sac.compute(x, c, u).unwrap();
        applied += (o.duration > 0.0) as usize;
        sink += o.u_a[0];
    }
    println!(
        "SAC compute     {:7.3} us (action found {:.0}%)",
        per_call(t, n),
        100.0 * applied as f64 / n as f64
    );
    let mut lat = Vec::with_capacity(n);
    for (x, c, u) in &samples {
        let t = Instant::now();
        sink += ctl.decide(x, c, *u).unwrap().u[0];
        lat.push(t.elapsed().as_secs_f64() * 1e6);
    }
    lat.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "decide          median {:.2} us, p90 {:.2} us ({sink:.1})",
        lat[n / 2],
        lat[9 * n / 10]
    );
}
