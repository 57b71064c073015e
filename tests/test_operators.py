"""Operators: the interface helpers, skill learning, population and the pilot itself."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from sasc.errors import InvalidArgumentError
from sasc.operators import (
    OperatorParams,
    PopulationConfig,
    SimulatedOperator,
    SkillState,
    Transition,
    engine_power,
    make_participant,
    make_population,
    visible_info,
)
from sasc.operators.base import check_action
from sasc.operators.calibration import TARGETS, block_rates, naive_user_block
from sasc.operators.route import plan_route


def test_engine_power_matches_gymnasium_mapping():
    assert engine_power(-1.0, 0.0) == (0.0, 0.0)
    assert engine_power(0.0, 0.4) == (0.0, 0.0)
    assert engine_power(1.0, 1.0) == (1.0, 1.0)
    assert engine_power(0.5, -0.7) == (0.75, -0.7)


def test_visible_info_hides_autonomy_internals():
    info = {"obstacles": np.zeros((0, 5)), "finish_x": 33.0, "u_a": np.ones(2), "mode": "blocked"}
    seen = visible_info(info)
    assert "u_a" not in seen and "mode" not in seen and seen["finish_x"] == 33.0


def test_check_action_rejects_bad_input():
    with pytest.raises(InvalidArgumentError, match="shape"):
        check_action([1.0])
    with pytest.raises(InvalidArgumentError, match="finite"):
        check_action([math.nan, 0.0])
    with pytest.raises(InvalidArgumentError, match=r"\[-1, 1\]"):
        check_action([2.0, 0.0])


def test_skill_model_learns_true_engine_strengths_from_transitions():
    skill = SkillState.naive(9.0, -2.0, prior_weight_s=5.0)
    rng = np.random.default_rng(0)
    a_true, b_true = 18.4, -5.0
    for _ in range(3000):
        main, side = rng.uniform(-1, 1, 2)
        pm, ps = engine_power(main, side)
        th = rng.uniform(-0.3, 0.3)
        s0 = (0.0, 5.0, th, 0.0, 0.0, 0.0)
        vy = (a_true * pm * math.cos(th) - 10.0) * 0.02
        om = b_true * ps * 0.02
        skill.learn(Transition(s0, (main, side), (0.0, 5.0, th, 0.0, vy, om)))
    assert abs(skill.a_main.value - a_true) < 1.0
    assert abs(skill.b_side.value - b_true) < 0.3
    assert skill.flight_time == pytest.approx(60.0)


def test_skill_prior_weight_slows_learning():
    fast = SkillState.naive(9.0, -2.0, prior_weight_s=2.0)
    slow = SkillState.naive(9.0, -2.0, prior_weight_s=200.0)
    tr = Transition((0, 5, 0, 0, 0, 0), (1.0, 1.0), (0, 5, 0, 0, (18.4 - 10) * 0.02, -0.1))
    for _ in range(500):
        fast.learn(tr)
        slow.learn(tr)
    assert abs(fast.a_main.value - 18.4) < abs(slow.a_main.value - 18.4)


def test_skill_ignores_ground_contact_steps():
    skill = SkillState.naive(9.0, -2.0, 5.0)
    skill.learn(Transition((0,) * 6, (1.0, 1.0), (0, 0, 0, 0, 5.0, 0), airborne=False))
    assert skill.flight_time == 0.0 and skill.a_main.value == 9.0


def test_skill_state_round_trips_through_json():
    skill = SkillState.naive(15.0, -4.0, 30.0)
    skill.learn(Transition((0, 5, 0.1, 0, 0, 0), (0.5, 0.8), (0, 5, 0.1, 0, 0.1, -0.08)))
    d = json.loads(json.dumps(skill.to_dict()))
    again = SkillState.from_dict(d)
    assert again.a_main.value == skill.a_main.value and again.flight_time == skill.flight_time
    with pytest.raises(InvalidArgumentError, match="malformed"):
        SkillState.from_dict({"a_main": [1.0]})


def test_population_is_seeded_heterogeneous_and_index_stable():
    a = make_population(8, 3)
    assert a == make_population(8, 3)
    assert a != make_population(8, 4)
    assert make_population(20, 3)[5] == make_participant(5, 3)
    delays = [p.delay_s for p in a]
    assert all(0.15 <= d <= 0.35 for d in delays) and np.std(delays) > 0.02
    assert len({round(p.overgain, 6) for p in a}) == 8


def test_over_control_trait_is_lognormal_and_drawn_with_common_random_numbers():
    # tight_gain - 1 is log-normal around its median; it is drawn last, so changing its
    # distribution moves only it (the other traits keep their random numbers), and its
    # standard-normal draw is fixed (common random numbers for the calibration).
    from dataclasses import replace

    cfg = PopulationConfig()
    base = make_population(200, 3)
    other = make_population(200, 3, replace(cfg, tight_gain_median=1.0))
    excess = np.array([p.tight_gain - 1.0 for p in base])
    assert excess.min() > 0.0
    assert np.median(excess) == pytest.approx(cfg.tight_gain_median, rel=0.2)
    assert np.std(np.log(excess)) == pytest.approx(cfg.tight_gain_logsd, rel=0.2)
    for a, b in zip(base, other, strict=True):
        assert replace(a, tight_gain=1.0) == replace(b, tight_gain=1.0)
        assert (b.tight_gain - 1.0) * cfg.tight_gain_median == pytest.approx(a.tight_gain - 1.0)


def test_height_drift_is_drawn_last_and_off_in_the_view_extrapolation_population():
    # A range draws the height drift uniformly, last, so every other trait keeps its
    # random numbers; the view-extrapolation population has none.
    from dataclasses import replace

    from sasc.operators.population import POPULATIONS

    cfg = PopulationConfig()
    drifting = make_population(50, 3)
    still = make_population(50, 3, replace(cfg, height_drift_range=(0.0, 0.0)))
    drifts = np.array([p.height_drift for p in drifting])
    lo, hi = cfg.height_drift_range
    assert drifts.min() >= lo and drifts.max() <= hi and np.std(drifts) > 0.05
    for a, b in zip(still, drifting, strict=True):
        assert replace(b, height_drift=0.0) == a
    assert all(
        p.height_drift == 0.0 for p in make_population(20, 3, POPULATIONS["view-extrapolation"])
    )


def test_internal_model_and_taps_are_set_for_the_whole_population_not_drawn():
    # On in the calibrated population, off in the view-extrapolation one; either way
    # every participant gets the same and every drawn trait keeps its value (no random
    # number is used for them).
    from dataclasses import replace

    from sasc.operators.population import POPULATIONS

    view = POPULATIONS["view-extrapolation"]
    base = make_population(20, 3, view)
    assert not any(p.internal_model or p.tap_threshold for p in base)
    assert not any(p.practice_per_trial_s for p in base)
    assert all(p.internal_model and p.tap_threshold == 0.15 for p in make_population(20, 3))
    cfg = replace(view, internal_model=True, tap_threshold=0.15, practice_per_trial_s=13.0)
    assert PopulationConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    for a, b in zip(base, make_population(20, 3, cfg), strict=True):
        assert b.internal_model is True and b.tap_threshold == 0.15
        assert b.practice_per_trial_s == 13.0
        assert replace(b, internal_model=False, tap_threshold=0.0, practice_per_trial_s=0.0) == a
    # A study's `--option population=...` reaches run_trial's participants.
    from sasc.operators.population import participant_params

    opts = {"population": json.loads(json.dumps(cfg.to_dict())), "population_seed": 3}
    assert participant_params(4, opts) == make_population(20, 3, cfg)[4]
    assert participant_params(4, {"population_seed": np.int64(3)}) == make_population(20, 3)[4]
    named = {"population": "view-extrapolation", "population_seed": 3}
    assert participant_params(4, named) == base[4]
    # A path or a number where the JSON object belongs is named, not a TypeError.
    for bad in ({"population": "pop.json"}, {"population_seed": "3"}, {"population_seed": 2.5}):
        with pytest.raises(InvalidArgumentError, match="population"):
            participant_params(0, bad)
    for bad in ({"participants": "p.json"}, {"participants": [3]}):
        with pytest.raises(InvalidArgumentError, match="participants"):
            participant_params(0, bad)


def test_population_config_round_trip_and_validation():
    cfg = PopulationConfig(overgain_median=1.1)
    assert PopulationConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    with pytest.raises(InvalidArgumentError, match="unknown"):
        PopulationConfig.from_dict({"bogus": 1})
    with pytest.raises(InvalidArgumentError, match="delay_range"):
        PopulationConfig(delay_range=(0.4, 0.1))
    # A value of the wrong type (e.g. a string in JSON) is named, not a TypeError.
    for bad in ({"speed_median": "1.2"}, {"height_range": ["a", 2]}):
        with pytest.raises(InvalidArgumentError, match=next(iter(bad))):
            PopulationConfig.from_dict(bad)
    with pytest.raises(InvalidArgumentError, match="OperatorParams.delay_s must be a number"):
        OperatorParams.from_dict({"delay_s": "0.2"})
    with pytest.raises(InvalidArgumentError, match="n must be"):
        make_population(0, 0)
    # A share above 1 is refused by the config that holds it, not at the first draw.
    for bad in ({"wait_prob_range": [0.5, 1.2]}, {"anticipation_range": [0, 2]}):
        with pytest.raises(
            InvalidArgumentError, match=rf"PopulationConfig\.{next(iter(bad))}.*\[0, 1\]"
        ):
            PopulationConfig.from_dict(bad)
    assert PopulationConfig(bang_bang_max=1.5).bang_bang_max == 1.5  # capped when drawn


def test_operator_params_validation():
    with pytest.raises(InvalidArgumentError, match="bang_bang"):
        OperatorParams(bang_bang=1.5)
    with pytest.raises(InvalidArgumentError, match="delay_s"):
        OperatorParams(delay_s=math.nan)
    p = make_participant(0, 0)
    assert OperatorParams.from_dict(json.loads(json.dumps(p.to_dict()))) == p


def test_route_goes_through_the_gap_between_two_obstacles():
    # A floor-standing circle and a hanging one leave a gap between y = 7 and y = 10.
    circles = [(20.0, 2.0, 5.0), (20.0, 15.0, 5.0)]
    r = plan_route(4.0, 33.0, 0.0, 20.0, 14.0, circles, margin=1.0)
    y, _ = r.height(20.0)
    assert 7.0 < y < 10.0
    assert r.height(4.0)[0] == pytest.approx(14.0)  # its own cruise height elsewhere
    free = plan_route(4.0, 33.0, 0.0, 20.0, 5.0, [], margin=1.0)
    assert free.height(20.0)[0] == pytest.approx(5.0)


def _scene(obstacles=None):
    obstacles = np.zeros((0, 5)) if obstacles is None else np.asarray(obstacles, float)
    return {
        "safety_context": {"ground_y": 0.0, "bounds": np.array([0, 40, 0, 20.0])},
        "finish_x": 33.0,
        "obstacles": obstacles,
        "time": 0.0,
    }


def test_operator_reacts_on_delayed_observations():
    p = OperatorParams(delay_s=0.2, tick_steps=1, motor_noise=0.0, bang_bang=0.0, lapse_rate=0.0)
    op = SimulatedOperator(p)
    op.reset(_scene())
    level = np.array([4.0, 5.0, 0.0, 0.0, 0.0, 0.0])
    tipped = np.array([4.0, 5.0, 0.8, 0.0, 0.0, 0.0])
    first = op.act(level, _scene())
    for _ in range(5):
        a = op.act(tipped, _scene())
        assert a[1] == pytest.approx(first[1])  # still sees the level lander
    for _ in range(10):
        a = op.act(tipped, _scene())
    assert a[1] > 0.5  # now it sees the tilt and fires the side engine to right it


def test_operator_is_deterministic_and_actions_in_range():
    p = make_participant(2, 0)
    outs = []
    for _ in range(2):
        op = SimulatedOperator(p)
        op.reset(_scene())
        acts = [
            op.act(np.array([4.0, 1.0 + 0.01 * k, 0.05, 0.1, 0.2, 0.0]), _scene())
            for k in range(300)
        ]
        outs.append(np.array(acts))
    np.testing.assert_array_equal(outs[0], outs[1])
    assert np.all(np.abs(outs[0]) <= 1.0)


def test_operator_climbs_over_an_oncoming_obstacle():
    p = OperatorParams(dodge_up=1.0, wait_prob=0.0, motor_noise=0.0, bang_bang=0.0, lapse_rate=0.0)
    op = SimulatedOperator(p)
    op.reset(_scene())
    s = np.array([10.0, 5.0, 0.0, 3.0, 0.0, 0.0])
    calm = [op.act(s, _scene())[0] for _ in range(20)][-1]
    op2 = SimulatedOperator(p)
    op2.reset(_scene())
    threat = _scene([[16.0, 5.0, 1.0, -3.0, 0.0]])
    climb = [op2.act(s, threat)[0] for _ in range(20)][-1]
    assert climb > calm  # more main thrust: it climbs


def test_a_waiting_pilot_steps_out_of_the_obstacles_way_and_loses_time():
    # wait_aside: a calm pilot that waits for the moving world's obstacles (which come
    # at its height) holds its x at the height a dodger would take until each has
    # passed: it is not hit, and its crossings take longer than a dodger's on the move.
    # Hovering where it is (wait_aside False, both named populations' waiting) puts it
    # in the obstacle's path. Development seeds 1-6.
    from sasc.operators.trial import fly_layout, trial_core

    calm = {"motor_noise": 0.0, "bang_bang": 0.0, "lapse_rate": 0.0, "overgain": 1.0}
    calm |= {"a_main_belief": 1.0, "b_side_belief": 1.0, "margin": 0.8, "cruise_height": 7.0}
    calm |= {"cruise_speed": 1.5, "internal_model": True, "tap_threshold": 0.15}

    def flights(**traits):
        op = SimulatedOperator(OperatorParams(**calm, **traits))
        runs = [fly_layout(trial_core("moving"), op, seed, 60.0) for seed in range(1, 7)]
        return [o for o, _ in runs], [float(traj["t"][-1]) for _, traj in runs]

    in_path, _ = flights(wait_prob=1.0, wait_aside=False)
    aside, aside_t = flights(wait_prob=1.0, wait_aside=True)
    dodging, dodging_t = flights(wait_prob=0.0)
    assert in_path.count("crash_obstacle") >= 5, in_path
    assert aside.count("success") >= 5 and dodging.count("success") >= 5, (aside, dodging)
    assert np.mean(aside_t) > np.mean(dodging_t) + 5.0, (aside_t, dodging_t)


def test_waiting_aside_is_set_for_the_whole_population_and_off_by_default():
    from dataclasses import replace

    assert not any(p.wait_aside for p in make_population(10, 3))
    aside = make_population(10, 3, replace(PopulationConfig(), wait_aside=True))
    assert all(p.wait_aside for p in aside)
    assert [replace(p, wait_aside=False) for p in aside] == make_population(10, 3)
    lo, hi = PopulationConfig().wait_prob_range
    assert all(lo <= p.wait_prob <= hi for p in make_population(30, 3))


def test_operator_held_back_at_a_passage_aims_afresh():
    # Held in front of a gap (the autonomy keeps replacing its input), it re-plans
    # with a new aiming error after reaim_s of no progress; progressing, it does not.
    gap = [[20.0, 0.7, 6.0, 0.0, 0.0], [20.0, 15.3, 6.0, 0.0, 0.0]]
    p = OperatorParams(aim_sd=1.5, reaim_s=2.0, lapse_rate=0.0, tick_steps=1)
    op = SimulatedOperator(p)
    op.reset(_scene(gap))
    first = op._route
    stuck = np.array([13.5, 5.5, 0.0, 0.0, 0.0, 0.0])
    for _ in range(int(1.5 / 0.02)):
        op.act(stuck, _scene(gap))
    assert op._route is first  # 1.5 s: still the first plan
    for _ in range(int(1.0 / 0.02)):
        op.act(stuck, _scene(gap))
    assert op._route is not first and op._route.height(20.0) != first.height(20.0)
    moving = SimulatedOperator(p)
    moving.reset(_scene(gap))
    plan = moving._route
    for k in range(200):  # 4 s at 1.5 m/s: a metre every 0.67 s
        moving.act(np.array([6.0 + 0.03 * k, 8.0, 0.0, 1.5, 0.0, 0.0]), _scene(gap))
    assert moving._route is plan
    with pytest.raises(InvalidArgumentError):
        OperatorParams(reaim_s=0.0)


def test_operator_races_to_the_line_fast_and_tilted():
    # The dash: within dash_dist of the line (past every static obstacle) it flies flat
    # out at up to dash_tilt_deg, so it crosses faster and more tilted than without.
    from sasc.operators.trial import fly_layout, trial_core

    calm = {"motor_noise": 0.0, "bang_bang": 0.0, "lapse_rate": 0.0, "overgain": 1.0}
    calm |= {"a_main_belief": 1.0, "b_side_belief": 1.0, "cruise_speed": 2.0, "sprint": 0.0}
    core = trial_core("open")
    ends = {}
    for dash in (0.0, 12.0):
        op = SimulatedOperator(OperatorParams(dash_dist=dash, dash_tilt_deg=60.0, **calm))
        outcome, traj = fly_layout(core, op, 7, 60.0)
        assert outcome == "success"
        s = traj["states"][-1]
        ends[dash] = (math.hypot(s[3], s[4]), abs(math.degrees(s[2])), traj["t"][-1])
    assert ends[12.0][0] > 2.5 * ends[0.0][0] and ends[12.0][0] > 12.0
    assert ends[12.0][1] > 30.0 > ends[0.0][1]
    assert ends[12.0][2] < ends[0.0][2]
    with pytest.raises(InvalidArgumentError):
        OperatorParams(dash_dist=-1.0)
    with pytest.raises(InvalidArgumentError):
        OperatorParams(dash_tilt_deg=95.0)


def test_naive_operator_hesitates_at_the_start_and_practice_shortens_it():
    p = OperatorParams(hesitate_s=3.0, practice_tau_s=100.0, lapse_rate=0.0, motor_noise=0.0)
    at = np.array([6.0, 9.0, 0.0, 0.0, 0.0, 0.0])

    def wanted_tilt(op, t):  # side command at time t with the lander level and still
        op.reset(_scene())
        return [op.command(at.tolist(), None, t) for _ in range(40)][-1][1]

    naive = SimulatedOperator(p)
    assert wanted_tilt(naive, 1.0) == pytest.approx(0.0, abs=0.05)  # holds position
    assert abs(wanted_tilt(naive, 3.5)) > 0.2  # set off: tilts towards the line
    practised = SimulatedOperator(p)
    practised.skill.flight_time = 200.0  # hesitation 3 s * exp(-2) = 0.4 s
    assert abs(wanted_tilt(practised, 1.0)) > 0.2
    with pytest.raises(InvalidArgumentError):
        OperatorParams(hesitate_s=-1.0)


def test_internal_model_and_side_taps_steady_a_hold():
    # A calm pilot with a 0.3 s delay and full anticipation holds position for 10 s in
    # the open world. Seconds 4-8: waste = path flown minus net displacement, per
    # second. With the internal model and taps past the side engines' dead zone it
    # stays within a few degrees of upright. Without the taps its small side pushes do
    # nothing and it drifts; extrapolating the view's velocities instead of the model
    # (the calibrated population's pilot) its tilt swings several times as wide, and
    # acting on the 0.3 s old view alone wider still.
    from sasc.operators.trial import fly_layout, trial_core

    calm = {"motor_noise": 0.0, "bang_bang": 0.0, "lapse_rate": 0.0, "overgain": 1.0}
    calm |= {"a_main_belief": 1.0, "b_side_belief": 1.0, "delay_s": 0.3, "hesitate_s": 10.0}
    calm |= {"anticipation": 1.0}

    def hold(seed, **traits):
        op = SimulatedOperator(OperatorParams(**(calm | traits)))
        _, traj = fly_layout(trial_core("open"), op, seed, 9.0)
        s, t = traj["states"], traj["t"]
        w = s[(t >= 4.0) & (t < 8.0)]
        assert len(w) == 200  # still flying
        d = np.diff(w[:, :2], axis=0)
        waste = (np.hypot(d[:, 0], d[:, 1]).sum() - np.hypot(*(w[-1, :2] - w[0, :2]))) / 4.0
        return waste, math.degrees(np.abs(w[:, 2]).mean())

    for seed in (1, 2, 3):
        waste, tilt = hold(seed, internal_model=True, tap_threshold=0.15)
        assert waste < 0.5 and tilt < 5.0, (seed, waste, tilt)
        no_tap = hold(seed, internal_model=True)
        assert no_tap[0] > 2.0 * waste and no_tap[1] > 2.0 * tilt, (seed, no_tap)
        assert hold(seed)[1] > 3.0 * tilt, seed
        assert hold(seed, anticipation=0.0)[1] > 15.0, seed
    with pytest.raises(InvalidArgumentError):
        OperatorParams(tap_threshold=1.5)


def test_per_trial_practice_clock_counts_trials_not_seconds():
    # With practice_per_trial_s the flaws fade with the trials flown: the seconds
    # already flown change nothing, and a trial's own length does not advance it. On
    # the default clock the same pilot with the same record flies differently once it
    # has flight time behind it.
    from sasc.operators.trial import fly_layout, trial_core

    core = trial_core("open")
    naive = {"hesitate_s": 3.0, "lapse_rate": 0.5, "overgain": 2.0, "practice_tau_s": 60.0}

    def flight(per_trial, trials, flight_time):
        op = SimulatedOperator(OperatorParams(seed=5, practice_per_trial_s=per_trial, **naive))
        op.skill.trials, op.skill.flight_time = trials, flight_time
        _, traj = fly_layout(core, op, 27, 12.0)
        return traj["states"]

    per_trial = flight(13.0, 2, 0.0)
    np.testing.assert_array_equal(per_trial, flight(13.0, 2, 5000.0))
    # Two trials of 13 s each are 26 s of practice (and stay so through the trial).
    op = SimulatedOperator(OperatorParams(practice_per_trial_s=13.0))
    op.skill.trials, op.skill.flight_time = 2, 700.0
    assert op._practice_s() == 26.0
    assert not np.array_equal(per_trial, flight(13.0, 20, 0.0))
    assert not np.array_equal(flight(0.0, 2, 0.0), flight(0.0, 2, 5000.0))
    with pytest.raises(InvalidArgumentError):
        OperatorParams(practice_per_trial_s=-1.0)


def test_naive_over_control_in_a_gap_overshoots_and_fades_with_practice():
    # tight_gain stiffens the whole height loop while threading the passage; with the
    # pilot's delay it overshoots and oscillates there (vertical speed swings of several
    # m/s instead of under 1), it crashes a calm pilot that passes without it, it does
    # nothing in the open world, and practice removes it.
    from sasc.operators.trial import fly_layout, trial_core

    calm = {"motor_noise": 0.0, "bang_bang": 0.0, "lapse_rate": 0.0, "overgain": 1.0}
    calm |= {"a_main_belief": 1.0, "b_side_belief": 1.0, "aim_sd": 0.0, "margin": 0.8}
    calm |= {"cruise_height": 7.0, "practice_tau_s": 300.0}

    def flight(env, gain, flight_time):
        op = SimulatedOperator(OperatorParams(tight_gain=gain, **calm))
        op.skill.flight_time = flight_time
        outcome, traj = fly_layout(trial_core(env), op, 3, 60.0)
        s = traj["states"]
        in_gap = (s[:, 0] > 14.0) & (s[:, 0] < 26.0)  # the circles' x-span
        return outcome, np.ptp(s[in_gap, 4]), s

    calm_out, calm_swing, _ = flight("passage", 1.0, 0.0)
    tight_out, tight_swing, _ = flight("passage", 6.0, 0.0)
    assert calm_out == "success" and calm_swing < 1.5
    assert tight_out == "crash_obstacle" and tight_swing > 3.0 * calm_swing
    practised = [flight("passage", g, 1e5) for g in (1.0, 6.0)]  # exp(-333): none left
    assert practised[0][0] == practised[1][0] == "success"
    np.testing.assert_array_equal(practised[0][2], practised[1][2])
    np.testing.assert_array_equal(flight("open", 1.0, 0.0)[2], flight("open", 6.0, 0.0)[2])
    with pytest.raises(InvalidArgumentError):
        OperatorParams(tight_gain=0.5)


def test_a_drifting_height_misjudgement_wanders_the_height_and_fades_with_practice():
    # height_drift: the pilot's misjudgement of its own height wanders (an
    # Ornstein-Uhlenbeck error). A calm pilot cruising at the passage's gap height
    # wanders further off it with the trait (open world, x 12-28 m, development seeds
    # 1-8), practice shrinks the wander back towards the calm pilot's, and in the
    # passage, where the height matters to a fraction of a metre, it threads the gap
    # less often.
    from sasc.operators.trial import fly_layout, trial_core

    calm = {"motor_noise": 0.0, "bang_bang": 0.0, "lapse_rate": 0.0, "overgain": 1.0}
    calm |= {"a_main_belief": 1.0, "b_side_belief": 1.0, "aim_sd": 0.0, "margin": 0.8}
    calm |= {"cruise_height": 7.0, "practice_tau_s": 300.0, "cruise_speed": 1.0}
    calm |= {"internal_model": True, "tap_threshold": 0.15}

    def flight(env, drift, flight_time, seed):
        op = SimulatedOperator(OperatorParams(height_drift=drift, **calm))
        op.skill.flight_time = flight_time
        return fly_layout(trial_core(env), op, seed, 60.0)

    def wander(drift, flight_time):
        sds = []
        for seed in range(1, 9):
            s = flight("open", drift, flight_time, seed)[1]["states"]
            sds.append(np.std(s[(s[:, 0] > 12.0) & (s[:, 0] < 28.0), 1]))
        return float(np.mean(sds))

    still, naive, practised = wander(0.0, 0.0), wander(1.0, 0.0), wander(1.0, 1e5)
    assert naive > 1.4 * still and practised < 0.75 * naive, (still, naive, practised)

    def passes(drift):
        return sum(flight("passage", drift, 0.0, seed)[0] == "success" for seed in range(1, 9))

    assert passes(1.5) < passes(0.0)
    with pytest.raises(InvalidArgumentError, match="height_drift"):
        OperatorParams(height_drift=-0.1)


def test_operator_state_round_trip():
    op = SimulatedOperator(make_participant(0, 0))
    op.observe(Transition((0, 5, 0, 0, 0, 0), (1.0, 0.9), (0, 5, 0, 0, 0.17, -0.09)))
    st = json.loads(json.dumps(op.get_state()))
    op2 = SimulatedOperator(make_participant(0, 0), st)
    assert op2.get_state() == op.get_state()


def test_calibrated_naive_population_matches_the_paper_user_only_block():
    # Loose but falsifiable: a small seeded naive population (12 participants x 10
    # trials per env, Group A's counterbalanced block) must keep the paper's ordering
    # and land near Table 2's "user-only first" rates; the tolerances are about 2-3
    # participant-clustered standard errors of this sample size. The passage's (7
    # points) fails without the over-control trait (8.3% on this draw with
    # tight_gain_median=0, 4.2% with the default).
    block = naive_user_block(n=12, seed=3, trials_per_env=10)
    s, se = block_rates(block, 10)
    assert s["open"] > s["moving"] > s["passage"], s
    for env, tol in (("open", 0.2), ("moving", 0.2), ("passage", 0.07)):
        assert abs(s[env] - TARGETS[env]) <= tol, (env, s, se)
    assert all(0.0 <= v < 0.2 for v in se.values()), se


def test_engine_power_is_the_cores_rule_bit_for_bit():
    # Every Python user (operators, adapters, the pymunk twin, rewards) goes through
    # sasc._sasc.action_to_engine; this pins it to the env's physics, which applies the
    # same core function, and to Gymnasium's documented mapping.
    import numpy as np
    from sasc import _sasc
    from sasc.control.adapters import box2d_engine

    edges = [0.0, -0.0, 0.5, -0.5, 1.0, -1.0, np.nextafter(0.5, 1), np.nextafter(-0.5, -1)]
    for main in [*np.linspace(-1.5, 1.5, 61), *edges]:
        for side in [*np.linspace(-1.5, 1.5, 61), *edges]:
            pm = (min(main, 1.0) + 1.0) * 0.5 if main > 0.0 else 0.0
            ps = float(np.sign(side) * min(abs(side), 1.0)) if abs(side) > 0.5 else 0.0
            assert _sasc.action_to_engine(main, side) == engine_power(main, side) == (pm, ps)
            assert box2d_engine(np.array([main, side])).tolist() == [pm, ps]


@pytest.mark.slow
def test_a_near_ideal_pilot_flies_longer_paths_than_the_papers_passage_mean():
    # Why the passage's Table 1 path target (28.3 +- 0.8 m) is out of reach for any model
    # of people in this env: a calm pilot with a short delay, no noise or lapses, true
    # beliefs, the internal model and side taps, cruising at 3 m/s, flies about 3 m more
    # than the straight line from start to finish, most of it in the first 3 s,
    # recovering from Gymnasium's random initial push. Its mean path is above the paper's
    # passage mean + 1 sd; in the open world it is within the paper's 30.0 +- 2.4 m.
    from sasc.operators.trial import fly_layout, trial_core

    calm = {"motor_noise": 0.0, "bang_bang": 0.0, "lapse_rate": 0.0, "overgain": 1.0}
    calm |= {"a_main_belief": 1.0, "b_side_belief": 1.0, "delay_s": 0.15, "anticipation": 1.0}
    calm |= {"internal_model": True, "tap_threshold": 0.15, "cruise_height": 5.0}
    calm |= {"cruise_speed": 3.0}
    paths, first_3s = {}, []
    for env in ("open", "passage"):
        core = trial_core(env)
        paths[env] = []
        for seed in range(1, 11):
            outcome, traj = fly_layout(core, SimulatedOperator(OperatorParams(**calm)), seed, 60.0)
            if outcome != "success":
                continue
            s, t = traj["states"], traj["t"]
            step = np.hypot(np.diff(s[:, 0]), np.diff(s[:, 1]))
            paths[env].append(step.sum())
            straight = np.hypot(*(s[-1, :2] - s[0, :2]))
            early = step[t[:-1] < 3.0].sum() - np.hypot(*(s[t <= 3.0][-1, :2] - s[0, :2]))
            first_3s.append((step.sum() - straight, early))
        assert len(paths[env]) >= 8, env
    assert np.mean(paths["passage"]) > 28.3 + 0.8, paths["passage"]
    assert np.mean(paths["open"]) < 30.0 + 2.4, paths["open"]
    excess, early = np.mean(first_3s, axis=0)
    assert 2.0 < excess < 4.5 and early > 0.5 * excess, (excess, early)

    # Without the push (initial_random 0) the same pilot's passage paths spread by
    # under the paper's 0.8 m sd (3.1 m with it), 1.4 m over the straight line.
    def successful_paths(core):
        paths = []
        for seed in range(1, 11):
            outcome, traj = fly_layout(core, SimulatedOperator(OperatorParams(**calm)), seed, 60.0)
            if outcome == "success":
                s = traj["states"]
                paths.append(np.hypot(np.diff(s[:, 0]), np.diff(s[:, 1])).sum())
        return paths

    no_push = {"physics": {"initial_random": 0.0}}
    still = successful_paths(trial_core("passage", no_push))
    assert len(still) >= 8 and np.std(still) < 0.8 < np.std(paths["passage"]), still
    assert 28.3 + 0.8 < np.mean(still) < np.mean(paths["passage"]) - 1.0, still
    # With the line also 2 m nearer (finish_x 32, as the paper's shared open paths of
    # 27.7 m, shorter than this world's straight crossing, suggest), the same pilot flies
    # the paper's passage band.
    near = successful_paths(trial_core("passage", no_push, {"finish_x": 32.0}))
    assert len(near) >= 8 and abs(np.mean(near) - 28.3) < 0.8, near


def test_a_pilot_that_eases_off_while_it_dodges_takes_longer():
    # dodge_speed: a calm pilot that keeps a third of its speed while it dodges the
    # moving circles crosses later than one that dodges at full speed, and is not hit
    # more. Default 1 (no easing off), drawn last. Development seeds 1-6.
    from dataclasses import replace

    from sasc.operators.trial import fly_layout, trial_core

    calm = {"motor_noise": 0.0, "bang_bang": 0.0, "lapse_rate": 0.0, "overgain": 1.0}
    calm |= {"a_main_belief": 1.0, "b_side_belief": 1.0, "margin": 0.8, "cruise_height": 7.0}
    calm |= {"cruise_speed": 1.5, "internal_model": True, "tap_threshold": 0.15}
    calm |= {"wait_prob": 0.0}

    def flights(share):
        op = SimulatedOperator(OperatorParams(**calm, dodge_speed=share))
        runs = [fly_layout(trial_core("moving"), op, seed, 60.0) for seed in range(1, 7)]
        return [o for o, _ in runs], [float(traj["t"][-1]) for _, traj in runs]

    full, full_t = flights(1.0)
    eased, eased_t = flights(0.3)
    assert eased.count("success") >= full.count("success") - 1, (full, eased)
    assert np.mean(eased_t) > np.mean(full_t) + 1.0, (full_t, eased_t)
    assert all(p.dodge_speed == 1.0 for p in make_population(10, 3))
    eased_pop = make_population(10, 3, replace(PopulationConfig(), dodge_speed_range=(0.3, 0.7)))
    assert all(0.3 <= p.dodge_speed <= 0.7 for p in eased_pop)
    assert [replace(p, dodge_speed=1.0) for p in eased_pop] == make_population(10, 3)
    with pytest.raises(InvalidArgumentError, match="dodge_speed"):
        OperatorParams(dodge_speed=1.5)
    with pytest.raises(InvalidArgumentError, match="dodge_speed_range"):
        PopulationConfig(dodge_speed_range=(0.5, 1.2))


def test_correlated_flaws_tie_only_the_flaw_traits_to_one_skill_factor():
    # flaw_correlation: a participant bad at one flaw tends to be bad at the others;
    # each trait's distribution is kept, no other trait moves, and 0 is today's draw.
    from dataclasses import fields, replace

    from sasc.operators.population import FLAW_TRAITS
    from scipy.stats import spearmanr

    def pop(rho):
        return make_population(300, 3, replace(PopulationConfig(), flaw_correlation=rho))

    base, tied = make_population(300, 3), pop(0.8)
    assert pop(0.0) == base
    for f in fields(OperatorParams):
        same = [getattr(a, f.name) == getattr(b, f.name) for a, b in zip(base, tied, strict=True)]
        assert all(same) != (f.name in FLAW_TRAITS), f.name

    def mean_rank_correlation(people):
        m = np.array([[getattr(p, k) for k in FLAW_TRAITS] for p in people])
        r = spearmanr(m).correlation
        return r[np.triu_indices(len(FLAW_TRAITS), 1)].mean()

    assert abs(mean_rank_correlation(base)) < 0.1 < 0.7 < mean_rank_correlation(tied)
    for k in FLAW_TRAITS:  # the same marginal: medians within 15% of each other
        a, b = (np.median([getattr(p, k) for p in people]) for people in (base, tied))
        assert abs(b - a) <= 0.15 * abs(a), (k, a, b)
    with pytest.raises(InvalidArgumentError, match="flaw_correlation"):
        PopulationConfig(flaw_correlation=1.5)
