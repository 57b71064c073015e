//! Sa-MDA applies Algorithm 1 exactly, and the predictive unsafe predicate
//! hands over earlier than the static one on a collision course.

mod common_model;

use common_model::{context, fitted, still, Lcg};
use sasc_core::allocator::{Allocator, Mode, OnDisagree, Reason, UnsafePredicate};
use sasc_core::cost::SafetyCost;
use sasc_core::koopman::KoopmanModel;
use sasc_core::sac::SacConfig;
use sasc_core::shared::SharedController;
use sasc_core::SafetyContext;
use std::sync::Arc;

/// A controller on `model` with the default cost and SAC settings.
fn controller(model: &Arc<KoopmanModel>, p: UnsafePredicate, a: Allocator) -> SharedController {
    SharedController::new(
        model.clone(),
        SafetyCost::default(),
        SacConfig::default(),
        p,
        a,
    )
    .unwrap()
}

fn ctx() -> SafetyContext {
    context(0.0, [0.0, 20.0, 0.0, 18.0], vec![still([14.0, 10.0], 1.0)])
}

#[test]
fn rule_over_a_grid_of_inputs() {
    for od in [OnDisagree::Zero, OnDisagree::Autonomy, OnDisagree::Project] {
        let al = Allocator {
            on_disagree: od,
            ..Allocator::default()
        };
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
    let mk = |p: UnsafePredicate| controller(&model, p, Allocator::default());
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
    let mut c = controller(&model, only, Allocator::default());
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

/// `on_unsafe = certified`: when the state is unsafe, the applied rescue is
/// never predicted to meet the ground or an obstacle sooner than SAC's own
/// action, and often later (falling fast towards the ground, SAC's single
/// short action is often too little).
#[test]
fn certified_rescue_is_never_worse_than_sacs_action_and_often_certified() {
    use sasc_core::allocator::OnUnsafe;
    let model = Arc::new(fitted());
    let mk = |on_unsafe: OnUnsafe| {
        let a = Allocator {
            on_unsafe,
            ..Allocator::default()
        };
        controller(&model, UnsafePredicate::default(), a)
    };
    let (mut cert, mut sac) = (mk(OnUnsafe::Certified), mk(OnUnsafe::Autonomy));
    let c = ctx();
    let mut ws = KoopmanModel::workspace(&model);
    let mut rng = common_model::Lcg(11);
    let (mut replaced, mut rescued) = (0, 0);
    for _ in 0..400 {
        let x = rng.state(
            [2.0, 2.0, -0.5, -4.0, -7.0, -1.0],
            [12.0, 6.0, 0.5, 4.0, 0.0, 1.0],
        );
        let uh = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        let (dc, ds) = (
            cert.decide(&x, &c, uh).unwrap(),
            sac.decide(&x, &c, uh).unwrap(),
        );
        assert_eq!((dc.mode, dc.reason), (ds.mode, ds.reason));
        if dc.mode != Mode::Replaced {
            assert_eq!(dc.u, ds.u);
            continue;
        }
        replaced += 1;
        assert_eq!(dc.u, dc.u_a);
        let s = cert.sac();
        let p = cert.predicate();
        let mut contact = |u: &[f64; 2]| {
            p.recover_contact(&x, &c, u, &model, &mut ws, |xk| s.feedback_feasible(xk))
                .map_or(usize::MAX, |(_, k)| k)
        };
        let (k_cert, k_sac) = (contact(&dc.u), contact(&ds.u));
        assert!(
            k_cert >= k_sac,
            "{x:?}: rescue contact {k_cert} < SAC's {k_sac}"
        );
        if k_cert > k_sac {
            rescued += 1;
        }
    }
    assert!(replaced > 100, "{replaced}");
    assert!(rescued >= 5, "{rescued} of {replaced}");
}

/// `recover_feasible`: the backup of the recoverability check flies commands
/// the engines can produce (off or at least half thrust).
#[test]
fn the_feasible_backup_gives_only_producible_engine_commands() {
    let model = Arc::new(fitted());
    let mut c = controller(&model, UnsafePredicate::default(), Allocator::default());
    let mut rng = common_model::Lcg(5);
    let mut fractional = 0;
    for _ in 0..200 {
        let x = rng.state(
            [2.0, 3.0, -0.4, -2.0, -2.0, -1.0],
            [18.0, 15.0, 0.4, 2.0, 2.0, 1.0],
        );
        c.decide(&x, &ctx(), [0.0, 0.0]).unwrap();
        let [main, side] = c.sac().feedback_feasible(&x);
        assert!(main == 0.0 || (0.5..=1.0).contains(&main), "{main}");
        assert!(side == 0.0 || (0.5..=1.0).contains(&side.abs()), "{side}");
        let raw = c.sac().feedback(&x);
        if raw[1] != 0.0 && raw[1].abs() < 0.5 {
            fractional += 1;
        }
    }
    // The raw feedback does ask for side thrust the engine cannot give.
    assert!(fractional > 20, "{fractional}");
}

#[test]
fn decide_many_equals_deciding_each_row_whatever_the_threads() {
    // Rows safe and unsafe, near the obstacle and the ground, in one batch:
    // spread over threads they must give exactly the one-by-one decisions.
    let model = Arc::new(fitted());
    let c = ctx();
    let mut rng = Lcg(11);
    let n = 57;
    let mut states = Vec::new();
    let mut u_h = Vec::new();
    for _ in 0..n {
        let lo = [2.0, 0.5, -0.8, -3.0, -3.0, -1.0];
        states.extend_from_slice(&rng.state(lo, [18.0, 16.0, 0.8, 3.0, 2.0, 1.0]));
        u_h.extend_from_slice(&[rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)]);
    }
    let mut one = controller(&model, UnsafePredicate::default(), Allocator::default());
    let expected: Vec<_> = (0..n)
        .map(|i| {
            let x = states[6 * i..6 * i + 6].try_into().unwrap();
            one.decide(&x, &c, [u_h[2 * i], u_h[2 * i + 1]]).unwrap()
        })
        .collect();
    for threads in [1, 2, 3] {
        let mut many = controller(&model, UnsafePredicate::default(), Allocator::default());
        let got = many
            .decide_many(&states, std::slice::from_ref(&c), &u_h, threads)
            .unwrap();
        assert_eq!(got, expected, "threads {threads}");
    }
    let mut bad = controller(&model, UnsafePredicate::default(), Allocator::default());
    assert!(bad
        .decide_many(&states[..12], std::slice::from_ref(&c), &u_h, 2)
        .is_err());
}
