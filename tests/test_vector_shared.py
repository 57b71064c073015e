"""SharedControlVector decides every env's shared action in one batched call."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from sasc._sasc import SafetyController
from sasc.control.models import default_model
from sasc.control.vector import SHARED_INFO_KEYS, SharedControlVector
from sasc.envs import LanderVectorEnv

N = 6


def test_batched_decisions_equal_one_by_one_decisions():
    base = LanderVectorEnv(N, layout="moving", seed=1, max_episode_steps=200)
    env = SharedControlVector(gym.wrappers.vector.RecordEpisodeStatistics(base))
    single = SafetyController(default_model("moving"))
    env.reset(seed=11)
    rng = np.random.default_rng(0)
    modes = []
    for _ in range(60):
        u_h = rng.uniform(-1, 1, (N, 2))
        states, contexts = base.batch.states(), base.batch.safety_contexts()
        obs, rewards, term, trunc, info = env.step(u_h)
        for i in range(N):
            d = single.decide(states[i], contexts[i], u_h[i])
            np.testing.assert_array_equal(info["u"][i], d["u"])
            np.testing.assert_array_equal(info["u_a"][i], d["u_a"])
        for key in SHARED_INFO_KEYS:
            assert info[f"_{key}"].all() and len(info[key]) == N
        np.testing.assert_array_equal(info["u_h"], u_h)
        modes.extend(info["mode"])
    assert obs.shape == (N, 6) and rewards.shape == (N,)
    assert set(modes) <= {0, 1, 2} and len(set(modes)) > 1, "the allocator intervened"


def test_rejects_other_vector_envs_and_bad_actions():
    other = gym.make_vec("CartPole-v1", num_envs=2, vectorization_mode="sync")
    with pytest.raises(TypeError, match="env"):
        SharedControlVector(other)
    env = SharedControlVector(LanderVectorEnv(2, layout="open"))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        env.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="actions"):
        env.step(np.full((2, 2), np.nan))
