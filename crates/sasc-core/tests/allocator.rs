//! Sa-MDA applies Algorithm 1 exactly, and the predictive unsafe predicate
//! hands over earlier than the static one on a collision course.

mod common_model;

use common_model::{context, fitted, still};
use sasc_core::allocator::{Allocator, Mode, OnDisagree, Reason, UnsafePredicate};
use sasc_core::cost::SafetyCost;
use sasc_core::sac::SacConfig;
use sasc_core::shared::SharedController;
use sasc_core::SafetyContext;
use std::sync::Arc;

fn ctx() -> SafetyContext {
    context(0.0, [0.0, 20.0, 0.0, 18.0], vec![still([14.0, 10.0], 1.0)])
}

#[test]
fn rule_over_a_grid_of_inputs() {
    for od in [OnDisagree::Zero, OnDisagree::Autonomy, OnDisagree::Project] {
        let al = Allocator { on_disagree: od };
        for i in -4..=4 {
            for j in -4..=4 {
                let uh = [i as f64 / 4.0, j as f64 / 4.0];
                let ua = [0.5, -0.75];
                let (u, mode, why) = al.allocate(None, &uh, &ua);
                let dot = uh[0] * ua[0] + uh[1] * ua[1];
                if dot >= 0.0 {
                    assert_eq!((u, mode, why), (uh, Mode::Accepted, Reason::Agree));
                } else {
                    assert_eq!((mode, why), (Mode::Blocked, Reason::Disagree));
                    match od {
                        OnDisagree::Zero => assert_eq!(u, [0.0, 0.0]),
                        OnDisagree::Autonomy => assert_eq!(u, ua),
                        OnDisagree::Project => assert!(
                            (u[0] * ua[0] + u[1] * ua[1]).abs() < 1e-12
                                || u.iter().any(|v| v.abs() == 1.0)
                        ),
                    }
                }
                let (u, mode, _) = al.allocate(Some(Reason::ObstacleNear), &uh, &ua);
                assert_eq!((u, mode), (ua, Mode::Replaced));
            }
        }
    }
}

#[test]
fn predictive_predicate_hands_over_before_the_static_one() {
    let model = Arc::new(fitted());
    let mk = |p: UnsafePredicate| {
        SharedController::new(
            model.clone(),
            SafetyCost::default(),
            SacConfig::default(),
            p,
            Allocator::default(),
        )
        .unwrap()
    };
    let mut stat = mk(UnsafePredicate::paper(1.0));
    let mut pred = mk(UnsafePredicate {
        lookahead: 0.6,
        obstacle_lookahead: 0.6,
        ..UnsafePredicate::paper(1.0)
    });
    // Flying right at 4 m/s towards the obstacle, 3 m of clearance: statically safe.
    let x = [10.0, 10.0, 0.0, 4.0, 0.0, 0.0];
    let hover = [0.33, 0.0]; // roughly the hover throttle as an action
    let c = ctx();
    let d = stat.decide(&x, &c, hover).unwrap();
    assert_ne!(d.mode, Mode::Replaced);
    let d = pred.decide(&x, &c, hover).unwrap();
    assert_eq!(
        (d.mode, d.reason),
        (Mode::Replaced, Reason::PredictedObstacle)
    );
    // Close to the obstacle both replace, for the static reason.
    let near = [12.5, 10.0, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(
        stat.decide(&near, &c, hover).unwrap().reason,
        Reason::ObstacleNear
    );
    assert_eq!(
        pred.decide(&near, &c, hover).unwrap().reason,
        Reason::ObstacleNear
    );
    assert!(stat.decide(&[f64::NAN; 6], &c, hover).is_err());
    assert!(stat.decide(&x, &c, [f64::INFINITY, 0.0]).is_err());
}

#[test]
fn presets_are_named_configurations() {
    use sasc_core::shared::{ControllerConfig, PAPER_OBSTACLE_DISTANCE, PRESETS};
    assert_eq!(PRESETS, ["default", "paper"]);
    assert_eq!(
        ControllerConfig::preset("default").unwrap(),
        ControllerConfig::default()
    );
    let p = ControllerConfig::preset("paper").unwrap();
    assert_eq!(p.predicate, UnsafePredicate::paper(PAPER_OBSTACLE_DISTANCE));
    assert_eq!((p.cost.w_vx, p.cost.w_vy, p.cost.hull), (1.0, 1.0, false));
    assert!(ControllerConfig::preset("textbook").is_err());
    assert!(SharedController::from_config(Arc::new(fitted()), p).is_ok());
}

#[test]
fn recoverability_flags_a_dive_the_fixed_limits_miss() {
    let model = Arc::new(fitted());
    let only = UnsafePredicate {
        recover: Some(0.2),
        ..UnsafePredicate::paper(1.0)
    };
    let mut c = SharedController::new(
        model,
        SafetyCost::default(),
        SacConfig::default(),
        only,
        Allocator::default(),
    )
    .unwrap();
    let free = SafetyContext {
        legs_crash: false,
        obstacles: vec![],
        ..ctx()
    };
    // 3.5 m above the ground, falling at 6 m/s, engines cut.
    let dive = [10.0, 3.5, 0.0, 0.0, -6.0, 0.0];
    let d = c.decide(&dive, &free, [-1.0, 0.0]).unwrap();
    assert_eq!(
        (d.mode, d.reason),
        (Mode::Replaced, Reason::UnrecoverableGround)
    );
    let hover = [10.0, 9.0, 0.0, 0.0, 0.0, 0.0];
    assert_ne!(
        c.decide(&hover, &free, [0.2, 0.0]).unwrap().mode,
        Mode::Replaced
    );
}
