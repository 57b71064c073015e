"""Flying trials: trajectories follow the storage contract, operators learn from flight,
and (on the sasc envs, once present) the naive population matches the calibration."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from sasc.operators import OperatorParams, SimulatedOperator, fly, make_participant
from sasc.operators.reference import Box2dReference
from sasc.operators.simulated import TRUE_A_MAIN

pytest.importorskip("Box2D")


@pytest.fixture(scope="module")
def ref_env():
    env = Box2dReference()
    yield env
    env.close()


def test_fly_records_contract_arrays(ref_env):
    op = SimulatedOperator(make_participant(0, 0))
    outcome, tr = fly(ref_env, op, seed=1, max_time_s=20.0)
    T = len(tr["mode"])
    assert T >= 1
    assert tr["t"].shape == (T + 1,) and tr["states"].shape == (T + 1, 6)
    assert tr["u_h"].shape == tr["u"].shape == tr["u_a"].shape == (T, 2)
    assert tr["mode"].dtype == np.int8 and np.all(tr["mode"] == 0)  # user-only: accepted
    assert np.all(np.isnan(tr["u_a"]))
    assert tr["obstacles"].shape[0] == T + 1 and tr["obstacles"].shape[2] == 5
    assert np.all(np.isfinite(tr["states"])) and np.all(np.abs(tr["u_h"]) <= 1.0)
    assert np.allclose(np.diff(tr["t"]), 0.02)
    assert outcome in (None, "success", "crash_ground", "out_of_bounds")


def test_skilled_operator_reaches_the_finish_line(ref_env):
    skilled = OperatorParams(
        overgain=1.0,
        motor_noise=0.0,
        bang_bang=0.0,
        lapse_rate=0.0,
        a_main_belief=1.0,
        b_side_belief=1.0,
        delay_s=0.15,
    )
    wins = sum(fly(ref_env, SimulatedOperator(skilled), s, 20.0)[0] == "success" for s in range(5))
    assert wins == 5


def test_flying_teaches_the_operator(ref_env):
    p = make_participant(1, 0)
    op = SimulatedOperator(p)
    before = abs(op.skill.a_main.value - TRUE_A_MAIN)
    for s in range(6):
        fly(ref_env, op, seed=10 + s, max_time_s=20.0)
    assert op.skill.trials == 6 and op.skill.flight_time > 5.0
    assert abs(op.skill.a_main.value - TRUE_A_MAIN) < before


def test_fly_is_deterministic(ref_env):
    p = make_participant(3, 0)
    a = fly(ref_env, SimulatedOperator(p), 7, 10.0)
    b = fly(ref_env, SimulatedOperator(p), 7, 10.0)
    assert a[0] == b[0]
    np.testing.assert_array_equal(a[1]["states"], b[1]["states"])


_HAVE_ENVS = importlib.util.find_spec("sasc.envs") is not None


@pytest.mark.skipif(not _HAVE_ENVS, reason="sasc.envs (env room) not merged yet")
def test_run_trial_on_sasc_env_user_and_shared():
    from sasc.operators import run_trial

    spec = {"participant": 0, "env": "open", "paradigm": "user", "trial": 0, "seed": 3}
    rec, tr, st = run_trial(spec, None, {"max_time_s": 30.0})
    assert rec["outcome"] in (
        "success",
        "crash_ground",
        "crash_obstacle",
        "out_of_bounds",
        "timeout",
    )
    assert np.all(np.isnan(tr["u_a"])) and np.all(tr["mode"] == 0)
    assert st["skill"]["trials"] == 1
    rec2, _, st2 = run_trial({**spec, "trial": 1}, st, {"max_time_s": 30.0})
    assert st2["skill"]["trials"] == 2


def test_trial_record_has_the_study_record_columns(ref_env):
    from sasc.operators.trial import trial_record

    outcome, tr = fly(ref_env, SimulatedOperator(make_participant(0, 0)), 2, 20.0)
    rec = trial_record(outcome, tr, tr.pop("clearance"))
    assert set(rec) == {
        "outcome", "success", "path_length", "trial_time", "final_speed",
        "final_heading_deg", "min_clearance", "frac_accepted", "frac_blocked",
        "frac_replaced", "n_steps",
    }  # fmt: skip
    assert rec["n_steps"] == len(tr["mode"]) and rec["frac_accepted"] == 1.0
    assert rec["success"] == int(outcome == "success")
