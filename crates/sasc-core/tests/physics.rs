//! The rapier lander obeys the physics it copies from Gymnasium: free fall at
//! g, engine impulses of the expected size and direction, finite states.

use sasc_core::env::{EnvConfig, LanderEnv};
use sasc_core::lander::{
    hull_local, polygon_area, FPS, HULL_DENSITY, LEG_DENSITY, LEG_H, LEG_W, SCALE,
};
use sasc_core::layout::Layout;
use sasc_core::rng::Rng;

fn quiet_config() -> EnvConfig {
    let mut c = EnvConfig::default();
    c.physics.dispersion = false;
    c.physics.initial_random = 0.0;
    c
}

fn total_mass() -> f64 {
    HULL_DENSITY * polygon_area(&hull_local())
        + 2.0 * LEG_DENSITY * (2.0 * LEG_W / SCALE) * (2.0 * LEG_H / SCALE)
}

#[test]
fn a_tilted_start_keeps_its_tilt_and_spin() {
    // rapier's free multibody root once rebuilt the hull upright on the first step.
    let dt = 1.0 / FPS;
    for (th, om) in [(0.3, 0.0), (-1.0, 0.5), (std::f64::consts::PI, 0.0)] {
        let mut env = LanderEnv::new(Layout::open(), quiet_config()).unwrap();
        let s0 = env.reset_to(1, &[10.0, 15.0, th, 1.0, 0.0, om]).unwrap();
        // The angle as a hull: pi and -pi are the same.
        let start = [s0[0] - 10.0, s0[1] - 15.0, (s0[2] - th).sin()];
        assert!(start.iter().all(|d| d.abs() < 1e-6), "started at {s0:?}");
        for k in 1..=5 {
            let s = env.step([-1.0, 0.0]).unwrap().state;
            let d = (s[2] - (th + om * k as f64 * dt)).sin().abs();
            assert!(d < 2e-3, "theta {} at step {k} from {th}", s[2]);
            assert!(
                (s[0] - (10.0 + k as f64 * dt)).abs() < 2e-3,
                "x {} at step {k}",
                s[0]
            );
        }
    }
}

#[test]
fn free_fall_matches_gravity_before_contact() {
    let mut env = LanderEnv::new(Layout::open(), quiet_config()).unwrap();
    env.reset_to(1, &[10.0, 15.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    let dt = 1.0 / FPS;
    for k in 1..=50 {
        let s = env.step([-1.0, 0.0]).unwrap().state;
        let kf = k as f64;
        // Semi-implicit Euler: v_k = -g k dt, y_k = y0 - g dt^2 k (k + 1) / 2.
        assert!(
            (s[4] + 10.0 * kf * dt).abs() < 1e-3,
            "vy {} at step {k}",
            s[4]
        );
        let y = 15.0 - 10.0 * dt * dt * kf * (kf + 1.0) / 2.0;
        assert!((s[1] - y).abs() < 2e-3, "y {} vs {y} at step {k}", s[1]);
        assert!(s[0] - 10.0 < 1e-4 && s[2].abs() < 1e-4);
    }
}

#[test]
fn main_engine_impulse_changes_momentum_as_expected() {
    let mut env = LanderEnv::new(Layout::open(), quiet_config()).unwrap();
    env.reset_to(1, &[10.0, 15.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    let m = total_mass();
    let r = env.step([1.0, 0.0]).unwrap();
    assert_eq!(r.engine, [1.0, 0.0]);
    // Gymnasium: impulse 13 * power * (4 / SCALE) upwards at the main engine,
    // plus gravity for one step on the whole lander (legs move rigidly).
    let expected = 13.0 * (4.0 / SCALE) - m * 10.0 / FPS;
    let got = m * r.state[4];
    assert!(
        (got - expected).abs() < 0.01 * expected.abs(),
        "dp {got} vs {expected}"
    );
    // Half throttle fires at power 0.75.
    env.reset_to(1, &[10.0, 15.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    let r = env.step([0.5, 0.0]).unwrap();
    assert_eq!(r.engine, [0.75, 0.0]);
    let got = m * r.state[4];
    let expected = 13.0 * 0.75 * (4.0 / SCALE) - m * 10.0 / FPS;
    assert!((got - expected).abs() < 0.01 * expected.abs());
}

#[test]
fn side_engine_pushes_and_turns_with_gymnasium_signs() {
    let mut env = LanderEnv::new(Layout::open(), quiet_config()).unwrap();
    env.reset_to(1, &[10.0, 15.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    let r = env.step([0.0, 1.0]).unwrap();
    assert_eq!(r.engine, [0.0, 1.0]);
    assert!(r.state[3] > 0.0 && r.state[5] < 0.0, "{:?}", r.state);
    let m = total_mass();
    // Horizontal impulse 0.6 * 12 / SCALE; the legs swing with the hull's
    // rotation, so the hull's own velocity only matches within ~10%.
    assert!((m * r.state[3] - 0.6 * 12.0 / SCALE).abs() < 0.1 * 0.24);
    env.reset_to(1, &[10.0, 15.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    let r = env.step([0.0, -0.7]).unwrap();
    assert_eq!(r.engine, [0.0, -0.7]);
    assert!(r.state[3] < 0.0 && r.state[5] > 0.0);
    // Dead zone: |side| <= 0.5 and main <= 0 fire nothing.
    let r = env.step([0.0, 0.5]).unwrap();
    assert_eq!(r.engine, [0.0, 0.0]);
}

#[test]
fn states_stay_finite_under_random_actions() {
    let mut rng = Rng::new(9);
    for layout in [
        Layout::open(),
        Layout::moving_obstacles(),
        Layout::passage(),
    ] {
        let mut env = LanderEnv::new(layout, EnvConfig::default()).unwrap();
        let mut seed = 0;
        for _ in 0..3000 {
            let a = [rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5)];
            let r = env.step(a).unwrap();
            assert!(r.state.iter().all(|v| v.is_finite()) && r.reward.is_finite());
            if r.outcome.is_some() {
                seed += 1;
                env.reset(seed);
            }
        }
    }
}

#[test]
fn wind_pushes_the_lander_when_enabled() {
    let mut c = quiet_config();
    c.physics.enable_wind = true;
    let mut a = LanderEnv::new(Layout::open(), c).unwrap();
    let mut b = LanderEnv::new(Layout::open(), quiet_config()).unwrap();
    a.reset_to(3, &[10.0, 15.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    b.reset_to(3, &[10.0, 15.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    for _ in 0..20 {
        a.step([0.0, 0.0]).unwrap();
        b.step([0.0, 0.0]).unwrap();
    }
    assert!((a.state()[0] - b.state()[0]).abs() > 1e-3);
    assert!(b.state()[0] - 10.0 < 1e-4);
}
