//! A recorded shared-control step is exactly `decide` on the pre-step state and
//! safety context followed by `step` with the decided action (the study's loop).

mod common_model;

use common_model::fitted;
use sasc_core::allocator::{Allocator, UnsafePredicate};
use sasc_core::cost::SafetyCost;
use sasc_core::env::{EnvConfig, LanderEnv};
use sasc_core::layout::Layout;
use sasc_core::rollout::Recorder;
use sasc_core::sac::SacConfig;
use sasc_core::shared::SharedController;
use std::sync::Arc;

fn controller() -> SharedController {
    SharedController::new(
        Arc::new(fitted()),
        SafetyCost::default(),
        SacConfig::default(),
        UnsafePredicate::default(),
        Allocator::default(),
    )
    .unwrap()
}

#[test]
fn recorded_shared_steps_equal_decide_then_step() {
    let layout = Layout::moving_obstacles();
    let mut a = LanderEnv::new(layout.clone(), EnvConfig::default()).unwrap();
    let mut b = LanderEnv::new(layout, EnvConfig::default()).unwrap();
    a.reset(11);
    b.reset(11);
    let (mut ca, mut cb) = (controller(), controller());
    let mut rec = Recorder::new();
    rec.start(&a, 300).unwrap();
    let mut modes = Vec::new();
    for k in 0..300 {
        // An operator that drifts sideways and pulses the main engine.
        let u_h = [if k % 10 < 6 { 0.4 } else { -1.0 }, 0.8];
        let r = rec.step(&mut a, Some(&mut ca), u_h).unwrap();
        let d = cb.decide(&b.state(), &b.safety_context(), u_h).unwrap();
        let s = b.step(d.u).unwrap();
        assert_eq!(r.u, d.u);
        assert_eq!(r.state, s.state);
        assert_eq!(r.outcome, s.outcome);
        assert_eq!(r.time, b.time());
        let legs = b.leg_contacts();
        assert_eq!(r.airborne, !(legs[0] || legs[1]));
        modes.push(d.mode.code() as i8);
        assert_eq!(&rec.u_a()[2 * k..2 * k + 2], &d.u_a[..]);
        assert_eq!(rec.clearance()[k + 1], b.clearance());
        if r.outcome.is_some() {
            break;
        }
    }
    assert_eq!(rec.mode(), &modes[..]);
    let n = rec.n_steps();
    assert_eq!(rec.u_h().len(), 2 * n);
    assert_eq!(rec.t()[n], b.time());
}
