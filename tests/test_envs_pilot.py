"""The scripted pilot flies the presets: through the passage's narrow gap to
the finish line, and across the open world."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import sasc.envs  # noqa: F401  (registers the ids)
from sasc.envs import ScriptedPilot


def fly(env_id: str, seed: int, pilot: ScriptedPilot):
    env = gym.make(env_id)
    obs, info = env.reset(seed=seed)
    xs = [obs]
    while True:
        obs, r, term, trunc, info = env.step(pilot.act(obs, info))
        xs.append(obs)
        if term or trunc:
            break
    env.close()
    return info, np.array(xs)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scripted_pilot_flies_through_the_passage(seed):
    info, xs = fly("sasc/LanderPassage-v0", seed, ScriptedPilot())
    assert info["outcome"] == "success", info["outcome"]
    # It really went through the gap (between y = 6.7 and 9.3 at x = 20).
    k = np.argmin(np.abs(xs[:, 0] - 20.0))
    assert 6.7 < xs[k, 1] < 9.3
    assert 10.0 < info["time"] < 40.0


def test_scripted_pilot_crosses_the_open_world():
    info, xs = fly("sasc/LanderOpen-v0", 5, ScriptedPilot(height=10.0))
    assert info["outcome"] == "success"
    assert xs[-1, 0] - xs[0, 0] > 27.0


def test_pilot_rejects_bad_parameters():
    with pytest.raises(ValueError, match="speed"):
        ScriptedPilot(speed=0.0)
