"""Trajectories carry the env's own rewards and episode ends.

The study's fused loop computes the rewards in Python (``sasc.envs.reward``) from the
recorded states; these tests replay the recorded actions through the Gymnasium env
and compare its rewards step by step, bit for bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import sasc.envs  # noqa: F401  (registers the ids)
from sasc import _sasc
from sasc.envs import ENV_IDS, LanderEnv
from sasc.envs.reward import DEFAULT_WEIGHTS, RewardWeights, trajectory_rewards
from sasc.errors import InvalidArgumentError
from sasc.imitation.evaluate import rollout
from sasc.operators import SimulatedOperator, make_participant
from sasc.operators.trial import fly_layout, run_trial, trial_controller, trial_core
from sasc.study import storage


def _env_rewards(env: gym.Env, seed: int, u: np.ndarray) -> tuple[list[float], list[bool]]:
    env.reset(seed=seed)
    rewards, terminated = [], []
    for a in u:
        _, r, term, _, _ = env.step(a)
        rewards.append(r)
        terminated.append(term)
    return rewards, terminated


@pytest.mark.parametrize(
    "env_key,paradigm,seed",
    [
        ("open", "user", 2),
        ("moving", "shared", 4),
        ("passage", "shared", 3),
        ("passage", "user", 5),
    ],
)
def test_study_rewards_are_the_envs_step_by_step(env_key, paradigm, seed):
    op = SimulatedOperator(make_participant(seed, 0))
    ctrl = trial_controller(env_key) if paradigm == "shared" else None
    outcome, traj = fly_layout(trial_core(env_key), op, seed, 30.0, ctrl)
    env = gym.make(ENV_IDS[env_key]).unwrapped
    rewards, terminated = _env_rewards(env, seed, traj["u"])
    assert traj["rewards"].tolist() == rewards  # exact equality, every step
    assert traj["terminations"].tolist() == terminated
    assert traj["truncations"][-1] == (outcome is None) and not traj["truncations"][:-1].any()
    if outcome is not None:  # the terminal reward is in the comparison
        assert abs(traj["rewards"][-1]) == 100.0


def test_stored_trial_files_hold_the_step_arrays(tmp_path):
    spec = {"participant": 0, "env": "passage", "paradigm": "shared", "trial": 0, "seed": 3}
    record, traj, state = run_trial(spec, None, {"max_time_s": 10.0})
    row = {**spec, "trial_id": "t0", "group": "A", "block": 0, "position": 0, **record}
    storage.init_run(tmp_path, {"version": 1})
    storage.store_trial(tmp_path, row, traj, state)
    back = storage.load_trajectory(tmp_path, "t0")
    assert storage.has_step_arrays(back)
    for key, dtype in storage.STEP_KEYS.items():
        assert back[key].dtype == dtype and back[key].shape == (record["n_steps"],)
    np.testing.assert_array_equal(back["rewards"], traj["rewards"])


def test_a_reward_config_is_honoured_and_misspelt_weights_refused():
    config = {"reward": {"progress": 50.0, "main_fuel": 1.0, "crash": -7.0}}
    env = LanderEnv("moving", config=config)
    obs, _ = env.reset(seed=9)
    states, u, rewards = [env.core.state], [], []
    outcome = None
    for k in range(400):
        a = np.array([0.6 if k % 3 else -1.0, 0.8 if k % 5 == 0 else 0.0])
        _, r, term, _, info = env.step(a)
        states.append(env.core.state)
        u.append(a)
        rewards.append(r)
        if term:
            outcome = info["outcome"]
            break
    got = trajectory_rewards(
        np.array(states),
        np.array(u),
        outcome,
        env.core.layout_json,
        RewardWeights.from_config(config),
    )
    assert got.tolist() == rewards
    assert RewardWeights.from_config(None) == DEFAULT_WEIGHTS
    with pytest.raises(InvalidArgumentError, match="unknown keys \\['progres'\\]"):
        RewardWeights.from_config({"reward": {"progres": 1.0}})


def test_il_rollouts_record_the_envs_rewards_on_both_backends():
    class Hover:
        def act(self, state):
            return np.array([0.3, 0.0])

    env = gym.make(ENV_IDS["open"]).unwrapped
    for backend in ("core", "gym"):  # (pi_il sees float32 states on gym: another flight)
        ep = rollout("open", Hover(), shared=True, seed=6, max_time_s=3.0, backend=backend)
        # SharedControl steps its env with u cast to the action space's float32.
        u = ep.traj["u"].astype(np.float32) if backend == "gym" else ep.traj["u"]
        rewards, terminated = _env_rewards(env, 6, u)
        assert ep.traj["rewards"].tolist() == rewards, backend
        assert ep.traj["terminations"].tolist() == terminated, backend
        assert ep.traj["truncations"][-1] == (ep.outcome == "timeout"), backend


def test_old_files_without_step_arrays_still_load_and_partial_sets_are_refused(tmp_path):
    spec = {"participant": 0, "env": "open", "paradigm": "user", "trial": 0, "seed": 1}
    record, traj, state = run_trial(spec, None, {"max_time_s": 2.0})
    old = {k: v for k, v in traj.items() if k not in storage.STEP_KEYS}
    assert storage.validate_trajectory(old).keys() == old.keys()
    with pytest.raises(InvalidArgumentError, match="go together"):
        storage.validate_trajectory({**old, "rewards": traj["rewards"]})
    with pytest.raises(InvalidArgumentError, match="rewards"):
        storage.validate_trajectory({**traj, "rewards": traj["rewards"][:-1]})
    ends = {**traj, "truncations": np.zeros_like(traj["truncations"])}
    with pytest.raises(InvalidArgumentError, match="last step"):
        storage.validate_trajectory(ends)


def test_trajectory_rewards_refuses_mismatched_shapes():
    with pytest.raises(InvalidArgumentError, match="states, u"):
        trajectory_rewards(np.zeros((3, 6)), np.zeros((3, 2)), None, _sasc.preset_layout("open"))
