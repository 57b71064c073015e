//! SAC on a learned model with the safety-only cost keeps a lander-like
//! system upright and off the ground from tilted, falling starts, and never
//! outputs an action outside the bounds or a non-finite one.

mod common_model;

use common_model::{context, fitted, truth, Lcg};
use sasc_core::cost::SafetyCost;
use sasc_core::sac::{action_to_engine, Sac, SacConfig};
use sasc_core::{SafetyContext, SascError};
use std::sync::Arc;

fn ctx() -> SafetyContext {
    context(0.0, [0.0, 20.0, 0.0, 18.0], vec![])
}

#[test]
fn hovers_from_varied_starts_on_the_true_system() {
    let model = Arc::new(fitted());
    let mut sac = Sac::new(model, SafetyCost::default(), SacConfig::default()).unwrap();
    let mut r = Lcg(42);
    let c = ctx();
    let mut failed = Vec::new();
    for start in 0..40 {
        let mut x = r.state(
            [6.0, 6.0, -0.4, -1.5, -2.0, -0.5],
            [14.0, 12.0, 0.4, 1.5, 1.0, 0.5],
        );
        for _ in 0..500 {
            let out = sac.compute(&x, &c, &[0.0, 0.0]).unwrap();
            assert!(out.u_a.iter().all(|v| v.is_finite() && v.abs() <= 1.0));
            x = truth(&x, &action_to_engine(&out.u_a));
            if !(x[1] > 0.7 && x[2].abs() < 1.0 && x[0] > 0.5 && x[0] < 19.5) {
                failed.push((start, x));
                break;
            }
        }
    }
    // 10 s of hover from 40 tilted, moving starts: at least 95% kept.
    assert!(failed.len() <= 2, "{} of 40 lost: {failed:?}", failed.len());
}

#[test]
fn rejects_bad_input_and_config() {
    let model = Arc::new(fitted());
    let mut sac = Sac::new(model.clone(), SafetyCost::default(), SacConfig::default()).unwrap();
    let err = sac
        .compute(&[f64::NAN, 5.0, 0.0, 0.0, 0.0, 0.0], &ctx(), &[0.0, 0.0])
        .unwrap_err();
    assert!(matches!(err, SascError::InvalidArgument { ref name, .. } if name == "state"));
    let bad = SacConfig {
        gamma: 1.0,
        ..SacConfig::default()
    };
    assert!(Sac::new(model.clone(), SafetyCost::default(), bad).is_err());
    let bad = SacConfig {
        horizon: -1.0,
        ..SacConfig::default()
    };
    assert!(Sac::new(model, SafetyCost::default(), bad).is_err());
}
