//! Each way an episode ends is detected in each environment: crash on the
//! ground (hull only; resting on the legs is fine), crash into a static or
//! moving obstacle, out of bounds, and success at the finish line.

mod common_model;

use common_model::spawner;
use sasc_core::env::{EnvConfig, LanderEnv, Outcome};
use sasc_core::layout::{Layout, Side};
use sasc_core::{Circle, SascError};

fn env(layout: Layout) -> LanderEnv {
    let mut c = EnvConfig::default();
    c.physics.initial_random = 0.0;
    LanderEnv::new(layout, c).unwrap()
}

/// The three study environments.
fn all_layouts() -> [Layout; 3] {
    [
        Layout::open(),
        Layout::moving_obstacles(),
        Layout::passage(),
    ]
}

fn run(env: &mut LanderEnv, action: [f64; 2], max: usize) -> Option<Outcome> {
    for _ in 0..max {
        if let Some(o) = env.step(action).unwrap().outcome {
            return Some(o);
        }
    }
    None
}

#[test]
fn upside_down_lander_crashes_on_the_ground() {
    for layout in all_layouts() {
        let mut e = env(layout);
        e.reset_to(0, &[8.0, 2.5, std::f64::consts::PI, 0.0, -1.0, 0.0])
            .unwrap();
        assert_eq!(run(&mut e, [0.0, 0.0], 200), Some(Outcome::CrashGround));
    }
}

#[test]
fn landing_on_the_legs_is_not_a_crash() {
    let mut e = env(Layout::open());
    e.reset_to(0, &[8.0, 1.8, 0.0, 0.0, 0.0, 0.0]).unwrap();
    assert_eq!(run(&mut e, [-1.0, 0.0], 150), None);
    assert_eq!(e.leg_contacts(), [true, true]);
    assert!(e.state()[1] > 1.3, "{:?}", e.state());
}

#[test]
fn leaving_the_world_is_out_of_bounds() {
    let mut e = env(Layout::open());
    e.reset_to(0, &[1.0, 10.0, 0.0, -6.0, 0.0, 0.0]).unwrap();
    assert_eq!(run(&mut e, [0.0, 0.0], 100), Some(Outcome::OutOfBounds));
    e.reset_to(0, &[10.0, 18.0, 0.0, 0.0, 12.0, 0.0]).unwrap();
    assert_eq!(run(&mut e, [0.0, 0.0], 100), Some(Outcome::OutOfBounds));
}

#[test]
fn crossing_the_finish_line_succeeds_and_ends_the_episode() {
    for layout in all_layouts() {
        let mut e = env(layout);
        e.reset_to(0, &[33.0, 10.0, 0.0, 4.0, 0.0, 0.0]).unwrap();
        assert_eq!(run(&mut e, [0.0, 0.0], 50), Some(Outcome::Success));
        assert!(e.state()[0] >= 34.0);
        assert!(matches!(e.step([0.0, 0.0]), Err(SascError::State(_))));
        e.reset(1);
        assert!(e.step([0.0, 0.0]).is_ok());
    }
}

#[test]
fn flying_into_a_static_obstacle_crashes() {
    let mut e = env(Layout::passage());
    e.reset_to(0, &[13.5, 12.0, 0.0, 4.0, 0.0, 0.0]).unwrap();
    let c0 = e.clearance();
    assert!(c0 > 0.5 && c0.is_finite());
    assert_eq!(run(&mut e, [0.0, 0.0], 100), Some(Outcome::CrashObstacle));
    assert!(e.clearance() <= 0.05);
}

#[test]
fn a_moving_obstacle_spawns_at_the_lander_height_and_hits_it() {
    let mut layout = Layout::moving_obstacles();
    layout.spawner = Some(spawner([1.5, 1.5], [10.0, 10.0], Side::Right));
    let mut e = env(layout);
    e.reset_to(0, &[30.0, 12.0, 0.0, 0.0, 5.0, 0.0]).unwrap();
    let ctx = e.safety_context();
    assert_eq!(ctx.obstacles.len(), 1);
    let c = ctx.obstacles[0];
    assert_eq!(c.center, [41.5, 12.0]);
    assert_eq!(c.velocity, [-10.0, 0.0]);
    assert_eq!(run(&mut e, [0.0, 0.0], 200), Some(Outcome::CrashObstacle));
}

#[test]
fn moving_obstacles_come_one_at_a_time_and_respawn() {
    // Without gravity the lander drifts up at 0.8 m/s, so each obstacle,
    // spawned at the lander's height, passes below it.
    let mut c = EnvConfig::default();
    c.physics.gravity = 0.0;
    c.physics.dispersion = false;
    let mut e = LanderEnv::new(Layout::moving_obstacles(), c).unwrap();
    e.reset_to(5, &[20.0, 3.0, 0.0, 0.0, 0.8, 0.0]).unwrap();
    let mut spawns = Vec::new();
    let mut prev: Option<Circle> = None;
    for _ in 0..1500 {
        let o = e.obstacles();
        assert!(o.len() <= 1, "one at a time");
        let cur = o.first().copied();
        if let (Some(c), None) = (cur, prev) {
            spawns.push((c, e.state()[1]));
        }
        prev = cur;
        if let Some(out) = e.step([0.0, 0.0]).unwrap().outcome {
            assert_eq!(out, Outcome::OutOfBounds);
            break;
        }
    }
    assert!(spawns.len() >= 2, "{spawns:?}");
    for (c, y) in spawns {
        assert!((1.0..=1.6).contains(&c.radius));
        assert!((2.5..=4.5).contains(&-c.velocity[0]));
        // Spawned just outside the right edge at the lander's height.
        assert!((c.center[0] - 40.0 - c.radius).abs() < 0.1);
        assert!(
            (c.center[1] - y.clamp(1.0 + c.radius, 20.0 - c.radius)).abs() < 0.05,
            "{c:?} {y}"
        );
    }
}

#[test]
fn invalid_actions_are_rejected_without_side_effects() {
    let mut e = env(Layout::open());
    e.reset(3);
    let before = e.state();
    let err = e.step([f64::NAN, 0.0]).unwrap_err();
    assert!(matches!(err, SascError::InvalidArgument { ref name, .. } if name == "action"));
    assert!(e.step([0.0, f64::INFINITY]).is_err());
    assert_eq!(e.state(), before);
    assert_eq!(e.time(), 0.0);
    // The next valid step matches a fresh env's first step.
    let mut f = env(Layout::open());
    f.reset(3);
    assert_eq!(e.step([0.3, 0.6]).unwrap(), f.step([0.3, 0.6]).unwrap());
}

#[test]
fn reset_to_rejects_bad_states() {
    let mut e = env(Layout::open());
    assert!(e.reset_to(0, &[f64::NAN, 5.0, 0.0, 0.0, 0.0, 0.0]).is_err());
    assert!(e.reset_to(0, &[-3.0, 5.0, 0.0, 0.0, 0.0, 0.0]).is_err());
    assert!(e.reset_to(0, &[5.0, 1.2, 0.0, 0.0, 0.0, 0.0]).is_err());
}
