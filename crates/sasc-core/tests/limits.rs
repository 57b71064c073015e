//! The documented limits (`sasc_core::limits`) are enforced at every core
//! boundary, before anything is allocated, with errors naming the argument
//! (issue #13, failures 1, 2, 3, 7).

mod common_model;

use common_model::{context, still};
use sasc_core::batch::BatchEnv;
use sasc_core::env::{EnvConfig, LanderEnv};
use sasc_core::layout::Layout;
use sasc_core::limits::{MAX_BATCH_ENVS, MAX_RECORD_STEPS};
use sasc_core::rollout::Recorder;
use sasc_core::sac::SacConfig;
use sasc_core::SascError;

fn arg_name(r: Result<impl std::fmt::Debug, SascError>) -> String {
    match r {
        Err(SascError::InvalidArgument { name, .. }) => name,
        other => panic!("expected InvalidArgument, got {other:?}"),
    }
}

fn env() -> LanderEnv {
    LanderEnv::new(Layout::open(), EnvConfig::default()).unwrap()
}

#[test]
fn huge_initial_velocity_and_tilt_are_refused_and_state_kept() {
    let mut e = env();
    let before = e.state();
    for (s, name) in [
        ([6.0, 10.0, 0.0, 1e300, 0.0, 0.0], "(vx, vy)"),
        ([6.0, 10.0, 1e300, 0.0, 0.0, 0.0], "(theta)"),
        ([6.0, 10.0, 0.0, 0.0, 0.0, 2e4], "(omega)"),
    ] {
        assert!(arg_name(e.reset_to(1, &s)).contains(name));
        assert_eq!(e.state(), before);
    }
}

#[test]
fn absurd_and_misspelt_env_configs_are_refused() {
    let name = arg_name(EnvConfig::from_json(Some(
        r#"{"physics": {"gravity": 1e300}}"#,
    )));
    assert_eq!(name, "config.physics.gravity");
    let msg = EnvConfig::from_json(Some(r#"{"physics": {"gravty": -5}}"#))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("unknown field `gravty`"), "{msg}");
    assert!(EnvConfig::from_json(Some(r#"{"physics": {"gravity": -5}}"#)).is_ok());
}

#[test]
fn allocation_sizes_are_checked_before_allocating() {
    let batch = BatchEnv::new(Layout::open(), EnvConfig::default(), 10_000_000, 0, 0);
    let name = arg_name(batch.map(|b| b.len()));
    assert_eq!(name, "n");
    let over = BatchEnv::new(
        Layout::open(),
        EnvConfig::default(),
        MAX_BATCH_ENVS + 1,
        0,
        0,
    );
    assert_eq!(arg_name(over.map(|b| b.len())), "n");
    let ok = BatchEnv::new(Layout::open(), EnvConfig::default(), 2, 0, 0).unwrap();
    assert_eq!(ok.len(), 2);
    let e = env();
    let mut rec = Recorder::new();
    assert_eq!(arg_name(rec.start(&e, 1 << 62)), "max_steps");
    assert_eq!(arg_name(rec.start(&e, MAX_RECORD_STEPS + 1)), "max_steps");
    rec.start(&e, 3000).unwrap();
}

#[test]
fn context_with_negative_radius_or_disordered_bounds_is_refused() {
    let mut ctx = context(1.0, [0.0, 40.0, 0.0, 20.0], vec![still([12.0, 5.0], 1.5)]);
    ctx.validate().unwrap();
    ctx.obstacles[0].radius = -1.5;
    assert_eq!(arg_name(ctx.validate()), "context.obstacles[0].radius");
    ctx.obstacles[0].radius = 1.5;
    ctx.bounds = [40.0, 0.0, 0.0, 20.0];
    assert_eq!(arg_name(ctx.validate()), "context.bounds");
}

#[test]
fn nan_search_window_is_refused() {
    let cfg = SacConfig {
        search_window: f64::NAN,
        ..SacConfig::default()
    };
    assert_eq!(arg_name(cfg.validate()), "search_window");
}

#[test]
fn far_layout_bounds_are_refused() {
    let mut l = Layout::open();
    l.bounds[1] = 1e300;
    assert!(matches!(l.validate(), Err(SascError::InvalidLayout(m)) if m.contains("max_coord")));
    let json = Layout::open()
        .to_json()
        .replace("\"ground_y\"", "\"obstacels\":[],\"ground_y\"");
    let msg = Layout::from_json(&json).unwrap_err().to_string();
    assert!(msg.contains("unknown field `obstacels`"), "{msg}");
}
