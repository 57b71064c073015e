"""The recoverability predicate (``recover``): unsafe exactly when the
autonomy's backup, taking over after the action that would be applied, can
no longer keep the hull clear; a slow upright leg touch-down stays allowed."""

from __future__ import annotations

import numpy as np
import pytest
from bench_cells import cell_crashes, crashes_with_and_without
from sasc import InvalidArgumentError
from sasc._sasc import SafetyController
from sasc.control import default_model

# Only the recoverability check: every fixed limit and look-ahead off.
ONLY = {
    "obstacle_clearance": None,
    "ground_distance": None,
    "edge_distance": None,
    "tilt": None,
    "edge_tilt": None,
    "lookahead": None,
    "obstacle_lookahead": None,
}
FREE = {"ground_y": 1.0, "bounds": np.array([0.0, 40.0, 0.0, 20.0]), "obstacles": np.zeros((0, 5))}


@pytest.fixture(scope="module")
def ctrl() -> SafetyController:
    return SafetyController(default_model("open"), recover=0.2, **ONLY)


def test_on_by_default_off_in_the_paper_preset_and_validated():
    m = default_model("open")
    config = SafetyController(m).config
    assert (config["recover"], config["recover_horizon"]) == (0.2, 2.5)
    # the fixed ground, edge and tilt limits are left to it
    assert config["tilt"] is None and config["ground_distance"] is None
    assert SafetyController(m, preset="paper").config["recover"] is None
    with pytest.raises(InvalidArgumentError, match="recover_margin"):
        SafetyController(m, recover=0.2, recover_margin=-1.0)
    with pytest.raises(InvalidArgumentError, match="recover"):
        SafetyController(m, recover=9.0)


def test_hovering_in_free_space_is_recoverable(ctrl):
    d = ctrl.decide(np.array([20.0, 10.0, 0.0, 0.0, 0.0, 0.0]), FREE, [0.2, 0.0])
    assert d["mode"] != "replaced"


def test_diving_at_the_ground_is_not(ctrl):
    # 3.5 m above ground, falling at 6 m/s, engines cut by the operator.
    d = ctrl.decide(np.array([20.0, 4.5, 0.0, 0.0, -6.0, 0.0]), FREE, [-1.0, 0.0])
    assert (d["mode"], d["reason"]) == ("replaced", "unrecoverable_ground")


def test_a_spinning_hull_high_up_is_not(ctrl):
    # Development seed 5, open env, pi_il-sc: 14 m up, tilted 0.6 rad and spinning at
    # 2 rad/s; the operator's input is blocked (engines off). On the model the backup
    # straightens it only by tilting to 1.2 rad first, where the model is not to be
    # trusted (docs/control.md, `recover_tilt`); without that limit nothing is near
    # within 2.5 s and the spin is certified until no rescue is left.
    x = np.array([14.31, 15.13, 0.6, 5.76, -3.36, 2.07])
    d = ctrl.decide(x, FREE, [0.0, -1.0])
    assert (d["mode"], d["reason"]) == ("replaced", "unrecoverable_tilt")
    unlimited = SafetyController(default_model("open"), recover=0.2, recover_tilt=None, **ONLY)
    assert unlimited.decide(x, FREE, [0.0, -1.0])["mode"] != "replaced"
    # the same tilt without the spin straightens within the limit
    still = np.array([14.31, 15.13, 0.6, 0.0, 0.0, 0.0])
    assert ctrl.decide(still, FREE, [0.0, 0.0])["mode"] != "replaced"
    with pytest.raises(InvalidArgumentError, match="recover_tilt"):
        SafetyController(default_model("open"), recover_tilt=-1.0)


def test_a_crossing_obstacle_is_seen_before_the_fixed_limits_would(ctrl):
    # An obstacle 5 m away closing at 4 m/s: statically clear by far.
    ctx = {**FREE, "obstacles": np.array([[25.5, 10.0, 1.0, -4.0, 0.0]])}
    x = np.array([20.0, 10.0, 0.0, 0.0, 0.0, 0.0])
    static = SafetyController(
        default_model("open"), **{**ONLY, "obstacle_clearance": 0.4, "recover": None}
    )
    assert static.decide(x, ctx, [0.2, 0.0])["mode"] != "replaced"
    assert ctrl.decide(x, ctx, [0.2, 0.0])["reason"] == "unrecoverable_obstacle"
    # the same obstacle moving away is no threat
    away = {**FREE, "obstacles": np.array([[25.5, 10.0, 1.0, 4.0, 0.0]])}
    assert ctrl.decide(x, away, [0.2, 0.0])["mode"] != "replaced"


def test_a_slow_upright_touch_down_is_a_landing(ctrl):
    # Feet 0.15 m above ground, sinking at 0.3 m/s, upright, some throttle.
    x = np.array([20.0, 1.0 + 0.71 + 0.15, 0.0, 0.0, -0.3, 0.0])
    assert ctrl.decide(x, FREE, [0.2, 0.0])["mode"] != "replaced"
    # engines cut there, the legs meet the ground too fast: the hull follows
    assert ctrl.decide(x, FREE, [-1.0, 0.0])["reason"] == "unrecoverable_ground"


def test_a_landing_in_a_crossing_circles_path_is_not(ctrl):
    # Development seed 3, moving env, pi_il-sc: the lander set down near the start and a
    # circle rolled along the ground into it; the check ended at the touch-down as safe.
    # Resting there, the hull is checked against the moving obstacles to the horizon.
    x = np.array([20.0, 1.0 + 0.71 + 0.15, 0.0, 0.0, -0.3, 0.0])
    rolling = dict(FREE, obstacles=np.array([[26.0, 2.2, 1.2, -3.0, 0.0]]))
    assert ctrl.decide(x, rolling, [0.2, 0.0])["reason"] == "unrecoverable_obstacle"
    # the same circle rolling away leaves the landing safe
    away = dict(FREE, obstacles=np.array([[26.0, 2.2, 1.2, 3.0, 0.0]]))
    assert ctrl.decide(x, away, [0.2, 0.0])["mode"] != "replaced"


def test_a_fast_skimming_touch_is_not_a_landing(ctrl):
    # Feet just above the ground, upright and barely sinking, but sliding at 8 m/s:
    # the legs fold and the hull meets the ground.
    x = np.array([20.0, 1.0 + 0.71 + 0.05, 0.0, 8.0, -0.3, 0.0])
    assert ctrl.decide(x, FREE, [-1.0, 0.0])["reason"] == "unrecoverable_ground"


def test_where_legs_crash_no_touch_down_is_a_landing(ctrl):
    # The slow upright touch-down above, in a world where a leg's touch is a crash.
    x = np.array([20.0, 1.0 + 0.71 + 0.15, 0.0, 0.0, -0.3, 0.0])
    assert ctrl.decide(x, {**FREE, "legs_crash": True}, [0.2, 0.0])["mode"] == "replaced"
    assert ctrl.decide(x, {**FREE, "legs_crash": False}, [0.2, 0.0])["mode"] != "replaced"
    with pytest.raises(InvalidArgumentError, match="legs_crash"):
        ctrl.decide(x, {**FREE, "legs_crash": "yes"}, [0.2, 0.0])


def test_the_autonomy_steps_out_of_a_crossing_obstacles_path():
    # An r = 1.4 m obstacle at the hovering lander's height, 8 m away, closing at
    # 3.7 m/s. Flown on the model, the autonomy must leave its path in time.
    model = default_model("moving")
    ctrl = SafetyController(model)
    x = np.array([20.0, 6.0, 0.0, 0.0, 0.0, 0.0])
    obstacle = np.array([[28.0, 6.0, 1.4, -3.7, 0.0]])
    closest = np.inf
    for _ in range(150):
        ctx = {"ground_y": 1.0, "bounds": np.array([0.0, 40.0, 0.0, 20.0]), "obstacles": obstacle}
        x = model.predict(x, ctrl.autonomy(x, ctx))
        obstacle = obstacle + np.array([[-3.7 * 0.02, 0.0, 0.0, 0.0, 0.0]])
        closest = min(closest, np.hypot(*(x[:2] - obstacle[0, :2])) - obstacle[0, 2])
    assert closest > 1.2  # the hull reaches 1.21 m from the centre


def test_a_landed_lander_tilted_within_the_landing_limit_stays_allowed(ctrl):
    # Tilted 0.2 rad with the lower foot (0.985, -0.71 from the centre) on the ground:
    # the lowest hull corner is 0.36 m up, clear of recover_margin; a hull corner
    # within the margin (the same tilt 0.3 m lower) is not.
    x = np.array([20.0, 1.0 + 0.90, 0.2, 0.0, 0.0, 0.0])
    assert ctrl.decide(x, FREE, [0.2, 0.0])["mode"] != "replaced"
    x_low = np.array([20.0, 1.0 + 0.60, 0.2, 0.0, 0.0, 0.0])
    assert ctrl.decide(x_low, FREE, [0.2, 0.0])["reason"] == "unrecoverable_ground"


def test_the_box2d_adapter_reads_the_centre_of_mass():
    # BODY_POINTS are about the centre of mass; Box2D's `position` is the body origin.
    import gymnasium as gym
    from sasc.control.adapters import box2d_lander_adapter

    env = gym.make("LunarLanderContinuous-v3")
    obs, info = env.reset(seed=0)
    state, _ = box2d_lander_adapter(obs, info, env)
    lander = env.unwrapped.lander
    np.testing.assert_allclose(state[:2], tuple(lander.worldCenter))
    assert abs(lander.worldCenter[1] - lander.position[1]) > 0.05  # they differ
    env.close()


def test_the_look_ahead_leaves_static_obstacles_to_recoverability():
    # Flying at 2 m/s towards a static obstacle 2.4 m ahead: with the input held for
    # 1 s the look-ahead would touch it, but the backup can still stop in time.
    ctx = {**FREE, "obstacles": np.array([[24.0, 10.0, 1.0, 0.0, 0.0]])}
    x = np.array([20.0, 10.0, 0.0, 2.0, 0.0, 0.0])
    old = SafetyController(default_model("open"), recover=None)
    assert old.decide(x, ctx, [0.2, 0.0])["reason"] == "predicted_obstacle"
    new = SafetyController(default_model("open"))
    assert new.decide(x, ctx, [0.2, 0.0])["reason"] != "predicted_obstacle"
    # a moving one at the same place is still looked ahead for
    moving = {**FREE, "obstacles": np.array([[24.0, 10.0, 1.0, -0.5, 0.0]])}
    assert new.decide(x, moving, [0.2, 0.0])["reason"] == "predicted_obstacle"


def test_on_unsafe_and_recover_feasible_are_options_off_in_the_paper_preset():
    m = default_model("open")
    config = SafetyController(m).config
    assert (config["on_unsafe"], config["recover_feasible"]) == ("certified", True)
    assert SafetyController(m, preset="paper").config["on_unsafe"] == "autonomy"
    with pytest.raises(InvalidArgumentError, match="on_unsafe"):
        SafetyController(m, on_unsafe="sac")


@pytest.mark.slow
def test_the_certified_rescue_keeps_the_noisy_pilot_off_the_box2d_gap_circles(monkeypatch):
    # Development seed 7 (benchmark cell box2d-gap / noisy), flown on Gymnasium's
    # lander's model, which under-predicts the fall there (the world's own model does
    # not; docs/worlds.md): with SAC's own action as the rescue and fractional backup
    # commands in the check, the lander sinks into the lower circle below the gap; with
    # the defaults it does not.
    import dataclasses

    from sasc.bench import safety
    from sasc.bench.matrix import WORLDS

    world = dataclasses.replace(WORLDS["box2d-gap"], model_key="box2d")
    monkeypatch.setitem(WORLDS, "box2d-gap", world)

    def crashes(config: dict) -> int:
        monkeypatch.setitem(safety.CONFIGS, "sasc", config)
        return cell_crashes("box2d-gap", "noisy", "shared:sasc", 12, 7)

    assert crashes({}) <= 1
    assert crashes({"on_unsafe": "autonomy", "recover_feasible": False}) >= 3


def test_rescue_pulse_is_on_by_default_and_off_in_the_paper_preset():
    m = default_model("open")
    assert SafetyController(m).config["rescue_pulse"] is True
    assert SafetyController(m, preset="paper").config["rescue_pulse"] is False
    assert SafetyController(m, rescue_pulse=False).config["rescue_pulse"] is False


def test_an_upright_hull_gets_a_side_pulse_only_when_it_is_certified():
    # Development seed 8, random-1 / adversarial: upright (0.02 rad), drifting at
    # 0.4 m/s towards the gap's lower wall, a circle coming along the gap at 3.6 m/s;
    # the adversary pushes on. The backup's own commands and SAC's cannot recover, a
    # full side pulse the way the backup turns can: on an upright hull it is taken
    # because the check certifies it (an uncertified pulse is taken on a tilted hull only).
    ctx = {
        "ground_y": 1.0,
        "bounds": np.array([0.0, 40.0, 0.0, 20.0]),
        "obstacles": np.array(
            [
                [24.009, 2.8564, 5.6999, 0.0, 0.0],
                [24.009, 16.4844, 4.1266, 0.0, 0.0],
                [27.4795, 7.9889, 1.3748, -3.6375, 0.0],
            ]
        ),
    }
    x = np.array([16.6344, 5.0069, -0.0188, 0.3945, 0.1767, -0.1842])
    model = default_model("passage")
    d = SafetyController(model).decide(x, ctx, [-1.0, 1.0])
    assert d["mode"] == "replaced" and abs(d["u"][1]) == 1.0, d
    without = SafetyController(model, rescue_pulse=False).decide(x, ctx, [-1.0, 1.0])
    assert without["mode"] == "replaced" and without["u"][1] == 0.0, without


@pytest.mark.slow
def test_rescue_pulse_beats_the_adversary_in_the_box2d_gap(monkeypatch):
    # Development seed 7 (benchmark cell box2d-gap / adversarial): the rescue's small
    # attitude corrections fall in the side engine's dead zone and the adversary pins
    # the lander against the lower circle; with full side pulses among the candidates
    # of a tilted hull it rarely does (docs/control.md, `rescue_pulse`).
    pytest.importorskip("Box2D")
    with_pulse, without = crashes_with_and_without("box2d-gap", "adversarial", "no-pulse", (7,))
    assert with_pulse <= 1 and without >= 2, (with_pulse, without)
