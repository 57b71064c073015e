"""The pymunk twin: LanderEnv's interface on pymunk; its agreement with rapier in free flight."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("pymunk")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from sasc.control import SharedControl  # noqa: E402
from sasc.control.adapters import adapter_for, sasc_adapter  # noqa: E402
from sasc.envs import LanderEnv  # noqa: E402
from sasc.envs import pymunk_lander as pl  # noqa: E402
from sasc.envs.reward import DEFAULT_WEIGHTS  # noqa: E402

START = np.array([10.0, 10.0, 0.0, 0.0, 0.0, 0.0])
#: Fixed action sequences of 1 s (50 steps).
SEQUENCES = {
    "engines off": np.tile([-1.0, 0.0], (50, 1)),
    "full main": np.tile([1.0, 0.0], (50, 1)),
    "near hover": np.tile([0.1, 0.0], (50, 1)),
    "side right": np.tile([0.3, 0.8], (50, 1)),
    "side left": np.tile([0.3, -0.8], (50, 1)),
    "random": np.random.default_rng(0).uniform(-1.0, 1.0, (50, 2)),
}
#: Agreement with rapier after 1 s (docs/worlds.md): position (m), angle (rad).
#: Measured: <= 2 mm without side engines, <= 4.5 cm / 0.078 rad (a 2 rad spin) with.
TOLERANCE = {
    "engines off": (0.005, 0.005),
    "full main": (0.005, 0.005),
    "near hover": (0.005, 0.005),
}
SPIN_TOLERANCE = (0.06, 0.1)


@pytest.mark.parametrize("key", sorted(pl.ENV_IDS))
def test_registered_ids_pass_gymnasiums_checker(key):
    env = gym.make(pl.ENV_IDS[key])
    check_env(env.unwrapped, skip_render_check=True)
    rapier = gym.make(f"sasc/Lander{'MovingObstacles' if key == 'moving' else key.title()}-v0")
    assert env.observation_space == rapier.observation_space
    assert env.action_space == rapier.action_space
    _, info = env.reset(seed=0)
    _, rinfo = rapier.reset(seed=0)
    assert set(info) == set(rinfo)


@pytest.mark.parametrize("name", sorted(SEQUENCES))
def test_free_flight_agrees_with_rapier_over_one_second(name):
    rapier = LanderEnv("open", config={"physics": {"dispersion": False}})
    twin = pl.PymunkLanderEnv("open", dispersion=False)
    rapier.reset(seed=0, options={"initial_state": START})
    twin.reset(seed=0, options={"initial_state": START})
    for a in SEQUENCES[name]:
        r_obs, *_ = rapier.step(a.astype(np.float32))
        t_obs, *_ = twin.step(a)
    err = np.asarray(t_obs, dtype=float) - np.asarray(r_obs, dtype=float)
    pos_tol, angle_tol = TOLERANCE.get(name, SPIN_TOLERANCE)
    assert np.hypot(err[0], err[1]) <= pos_tol, err
    assert abs(err[2]) <= angle_tol, err


def test_outcomes_and_seeding():
    env = gym.make(pl.ENV_IDS["passage"])
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=5)
        out = [obs]
        for _ in range(40):
            obs, *_ = env.step(np.array([0.2, 0.0]))
            out.append(obs)
        runs.append(np.array(out))
    np.testing.assert_array_equal(runs[0], runs[1])
    # Engines off: the legs touch first (allowed), then the hull (a crash).
    twin = pl.PymunkLanderEnv("open")
    twin.reset(seed=0, options={"initial_state": [10.0, 3.0, 0.0, 0.0, 0.0, 0.0]})
    legs_touched = False
    for _ in range(200):
        _, reward, terminated, _, info = twin.step(np.array([-1.0, 0.0]))
        legs_touched |= any(info["leg_contacts"]) and info["outcome"] is None
        if terminated:
            break
    assert legs_touched and info["outcome"] == "crash_ground" and reward == DEFAULT_WEIGHTS.crash
    # Straight into the passage's lower circle.
    twin = pl.PymunkLanderEnv("passage")
    twin.reset(seed=0, options={"initial_state": [15.0, 6.5, 0.0, 4.0, 0.0, 0.0]})
    for _ in range(200):
        _, _, terminated, _, info = twin.step(np.array([0.4, 0.0]))
        if terminated:
            break
    assert info["outcome"] == "crash_obstacle"
    twin.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        twin.step(np.array([np.nan, 0.0]))


def test_shared_control_flies_the_twin_with_the_rapier_model():
    env = SharedControl(gym.make(pl.ENV_IDS["moving"]))
    assert adapter_for(env.env) is sasc_adapter
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([1.0, 0.0]))
    assert info["mode"] in ("accepted", "blocked", "replaced")
