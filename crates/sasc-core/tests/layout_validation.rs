//! `Layout::validate` rejects inconsistent layouts with a message saying
//! what is wrong, and `LanderEnv::new` refuses them.

mod common_model;

use common_model::spawner;
use sasc_core::env::{EnvConfig, LanderEnv};
use sasc_core::layout::{Layout, Side};
use sasc_core::{Circle, SascError};

fn err(l: &Layout) -> String {
    match l.validate() {
        Err(SascError::InvalidLayout(m)) => m,
        other => panic!("expected InvalidLayout, got {other:?}"),
    }
}

fn circle(x: f64, y: f64, r: f64) -> Circle {
    Circle {
        center: [x, y],
        radius: r,
        velocity: [0.0, 0.0],
    }
}

#[test]
fn bad_layouts_are_rejected_with_clear_messages() {
    let mut l = Layout::open();
    l.obstacles.push(circle(6.0, 10.0, 1.0));
    assert!(err(&l).contains("overlaps the start region"));
    assert!(LanderEnv::new(l, EnvConfig::default()).is_err());

    let mut l = Layout::open();
    l.obstacles.push(circle(20.0, 10.0, 0.0));
    assert!(err(&l).contains("radius must be positive"));
    let mut l = Layout::open();
    l.obstacles.push(circle(20.0, 10.0, -1.0));
    assert!(err(&l).contains("radius must be positive"));

    let mut l = Layout::open();
    l.finish_x = 45.0;
    assert!(err(&l).contains("finish line"));
    let mut l = Layout::open();
    l.finish_x = 5.0;
    assert!(err(&l).contains("right of the start region"));

    let mut l = Layout::open();
    l.start.x = [-2.0, 1.0];
    assert!(err(&l).contains("outside the world"));
    let mut l = Layout::open();
    l.start.y = [0.5, 1.5];
    assert!(err(&l).contains("below or too close to the ground"));

    let mut l = Layout::open();
    l.bounds[1] = f64::NAN;
    assert!(err(&l).contains("finite"));
    let mut l = Layout::open();
    l.bounds = [10.0, 0.0, 0.0, 20.0];
    assert!(err(&l).contains("x_min < x_max"));
    let mut l = Layout::open();
    l.ground_y = 25.0;
    assert!(err(&l).contains("ground_y"));

    let mut l = Layout::open();
    l.spawner = Some(spawner([2.0, 1.0], [1.0, 2.0], Side::Left));
    assert!(err(&l).contains("spawner.radius"));
    let mut l = Layout::open();
    l.spawner = Some(spawner([1.0, 1.0], [0.0, 2.0], Side::Left));
    assert!(err(&l).contains("spawner.speed"));

    let mut l = Layout::open();
    l.obstacles.push(Circle {
        center: [20.0, 10.0],
        radius: 1.0,
        velocity: [1.0, 0.0],
    });
    assert!(err(&l).contains("zero velocity"));

    assert!(
        matches!(Layout::from_json("{\"bounds\": 3}"), Err(SascError::InvalidLayout(m)) if m.contains("parse"))
    );
}

#[test]
fn custom_layouts_work_from_json() {
    let json = r#"{"name": "mine", "bounds": [0, 30, 0, 15], "ground_y": 0.5,
        "obstacles": [{"center": [15, 6], "radius": 1.5}],
        "finish_x": 25, "start": {"x": [3, 4], "y": [6, 8]}}"#;
    let l = Layout::from_json(json).unwrap();
    assert_eq!(l.obstacles[0].velocity, [0.0, 0.0]);
    let mut e = LanderEnv::new(l, EnvConfig::default()).unwrap();
    let s = e.reset(2);
    assert!((3.0..=4.0).contains(&s[0]) || (s[0] - 3.5).abs() < 1.0);
}
