"""Flying trials on the sasc envs: trajectories follow the storage contract, the fast
core loop is the same flight as the Gymnasium env, operators learn from their own
flight, and the calibrated naive population keeps the paper's ordering of the envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import sasc.envs  # noqa: F401  (registers the ids)
from sasc.errors import InvalidArgumentError
from sasc.operators import OperatorParams, SimulatedOperator, fly, make_participant, run_trial
from sasc.operators.episode import check_time_limit, max_steps
from sasc.operators.simulated import TRUE_A_MAIN
from sasc.operators.trial import fly_layout, make_env, trial_core
from sasc.study.storage import RECORD_COLUMNS, validate_trajectory

SKILLED = OperatorParams(
    overgain=1.0,
    motor_noise=0.0,
    bang_bang=0.0,
    lapse_rate=0.0,
    a_main_belief=1.0,
    b_side_belief=1.0,
    anticipation=1.0,
    delay_s=0.2,
)


def test_run_trial_user_only_records_the_contract():
    spec = {"participant": 0, "env": "moving", "paradigm": "user", "trial": 0, "seed": 3}
    rec, tr, st = run_trial(spec, None, {"max_time_s": 30.0})
    assert list(rec) == list(RECORD_COLUMNS)
    validate_trajectory(tr)
    T = rec["n_steps"]
    assert tr["states"].shape == (T + 1, 6) and tr["obstacles"].shape[0] == T + 1
    assert np.all(np.isnan(tr["u_a"])) and np.all(tr["mode"] == 0)
    np.testing.assert_array_equal(tr["u"], tr["u_h"])
    assert np.allclose(np.diff(tr["t"]), 0.02)
    assert rec["outcome"] in ("success", "crash_ground", "crash_obstacle", "out_of_bounds")
    assert st["skill"]["trials"] == 1
    _, _, st2 = run_trial({**spec, "trial": 1}, st, {"max_time_s": 30.0})
    assert st2["skill"]["trials"] == 2 and st2["skill"]["flight_time"] > st["skill"]["flight_time"]


def test_run_trial_times_out_and_rejects_bad_specs():
    spec = {"participant": 0, "env": "open", "paradigm": "user", "trial": 0, "seed": 1}
    rec, tr, _ = run_trial(spec, None, {"participants": [SKILLED.to_dict()], "max_time_s": 1.0})
    assert rec["outcome"] == "timeout" and rec["n_steps"] == 50
    with pytest.raises(InvalidArgumentError, match="env must be"):
        run_trial({**spec, "env": "moon"}, None, {})
    with pytest.raises(InvalidArgumentError, match="paradigm"):
        run_trial({**spec, "paradigm": "auto"}, None, {})
    with pytest.raises(InvalidArgumentError, match="max_time_s"):
        run_trial(spec, None, {"max_time_s": -1.0})


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), True, "60", None])
def test_every_time_limit_is_checked_by_one_rule(bad):
    # check_time_limit is the rule's one home: a trial, the episode loop and the
    # commands' flags all refuse the same values, naming what they were given as.
    assert check_time_limit(2) == 2.0 and check_time_limit(np.float32(1.5)) == 1.5
    with pytest.raises(InvalidArgumentError, match="--time-limit: expected finite seconds > 0"):
        check_time_limit(bad, "--time-limit")
    spec = {"participant": 0, "env": "open", "paradigm": "user", "trial": 0, "seed": 1}
    if bad is not None:  # None is "unset" in a study's options: the default limit
        with pytest.raises(InvalidArgumentError, match="max_time_s: expected finite seconds"):
            run_trial(spec, None, {"max_time_s": bad})
    with pytest.raises(InvalidArgumentError, match="max_time_s: expected finite seconds"):
        max_steps(bad)


def test_core_loop_is_the_same_flight_as_the_gym_env():
    p = make_participant(4, 0)
    env = gym.make("sasc/LanderPassage-v0")
    try:
        o1, a = fly(env, SimulatedOperator(p), 11, 20.0)
    finally:
        env.close()
    o2, b = fly_layout(trial_core("passage"), SimulatedOperator(p), 11, 20.0)
    assert o1 == o2
    # The env's observation is float32; the core loop sees float64: same flight.
    np.testing.assert_allclose(a["states"], b["states"], atol=1e-3)
    np.testing.assert_array_equal(a["clearance"], b["clearance"])


def test_min_clearance_is_the_envs_clearance():
    rec, tr, _ = run_trial(
        {"participant": 1, "env": "passage", "paradigm": "user", "trial": 0, "seed": 2}, None, {}
    )
    assert 0.0 <= rec["min_clearance"] < 20.0
    if rec["outcome"] == "crash_obstacle":
        # Hull clearance: a tilted lander can touch with a leg first (legs reach
        # ~0.7 m beyond the hull), so the hull's clearance at a crash is small, not 0.
        assert rec["min_clearance"] < 0.8


@pytest.mark.slow
def test_skilled_operator_crosses_every_layout():
    for env in ("open", "passage"):
        wins = sum(
            fly_layout(trial_core(env), SimulatedOperator(SKILLED), s, 40.0)[0] == "success"
            for s in range(4)
        )
        assert wins >= 3, env


def test_flying_teaches_the_operator():
    op = SimulatedOperator(make_participant(1, 0))
    before = abs(op.skill.a_main.value - TRUE_A_MAIN)
    for s in range(6):
        fly_layout(trial_core("open"), op, 10 + s, 30.0)
    assert op.skill.trials == 6 and op.skill.flight_time > 5.0
    assert abs(op.skill.a_main.value - TRUE_A_MAIN) < before


def test_fly_is_deterministic():
    p = make_participant(3, 0)
    a = fly_layout(trial_core("moving"), SimulatedOperator(p), 7, 20.0)
    b = fly_layout(trial_core("moving"), SimulatedOperator(p), 7, 20.0)
    assert a[0] == b[0]
    np.testing.assert_array_equal(a[1]["states"], b[1]["states"])


NO_PUSH = {"physics": {"initial_random": 0.0, "dispersion": False}}


def test_the_study_world_options_reach_the_core_and_the_gym_env_alike():
    # --option env_kwargs='{"config": ...}': the simulated trial's core and the
    # Gymnasium env (human sessions, pi_il's gym backend) fly the same world.
    from sasc.operators.trial_env import env_config

    options = {"env_kwargs": {"config": NO_PUSH}}
    assert env_config(options) == NO_PUSH and env_config({}) is None
    p = make_participant(4, 0)
    env = make_env("open", "user", options)
    try:
        o1, a = fly(env, SimulatedOperator(p), 11, 6.0)
    finally:
        env.close()
    o2, b = fly_layout(trial_core("open", env_config(options)), SimulatedOperator(p), 11, 6.0)
    assert o1 == o2
    np.testing.assert_allclose(a["states"], b["states"], atol=1e-3)
    spec = {"participant": 4, "env": "open", "paradigm": "user", "trial": 0, "seed": 11}
    config = {"max_time_s": 6.0, "options": {"participants": [p.to_dict()] * 5}}
    _, c, _ = run_trial(spec, None, {**config, "options": {**config["options"], **options}})
    np.testing.assert_array_equal(c["states"], b["states"])
    # Without the push the lander starts at rest; with it (the default) it does not.
    _, d, _ = run_trial(spec, None, config)
    assert abs(b["states"][1, 3]) < 1e-9 and abs(d["states"][1, 3]) > 1e-3


def test_bad_world_options_are_refused_with_their_name():
    spec = {"participant": 0, "env": "open", "paradigm": "user", "trial": 0, "seed": 1}
    bad = [
        ({"env_kwargs": [1]}, "env_kwargs: expected a JSON object"),
        ({"env_kwargs": {"layout": "passage"}}, "'layout' is not a study option"),
        ({"env_kwargs": {"config": 3}}, r"env_kwargs\['config'\]: expected a JSON object"),
        ({"env_kwargs": {"config": {"physics": {"bogus": 1}}}}, "unknown field `bogus`"),
        ({"env_kwargs": {"config": {"physics": {"initial_random": -1}}}}, "initial_random"),
    ]
    for options, message in bad:
        with pytest.raises(InvalidArgumentError, match=message):
            run_trial(spec, None, {"options": options})
    with pytest.raises(InvalidArgumentError, match="'layout' is not a study option"):
        make_env("open", "user", {"env_kwargs": {"layout": "passage"}})


def test_run_trial_refuses_an_option_it_would_not_read():
    from sasc.operators.trial import check_trial_options

    spec = {"participant": 0, "env": "open", "paradigm": "user", "trial": 0, "seed": 1}
    with pytest.raises(InvalidArgumentError, match=r"\['populaton'\] not read"):
        run_trial(spec, None, {"options": {"populaton": "default"}})
    check_trial_options({"population": "view-extrapolation", "max_time_s": 5}, build=True)
    with pytest.raises(InvalidArgumentError, match="unknown population"):
        check_trial_options({"population": "nosuch"}, build=True)
    with pytest.raises(InvalidArgumentError, match="env_kwargs"):
        check_trial_options({"env_kwargs": {"config": {"physics": {"bogus": 1}}}}, build=True)
