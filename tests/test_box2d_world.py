"""The Box2D obstacle world: a Gymnasium env, its outcomes, and its adapter for SharedControl."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("Box2D")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from sasc.control import SharedControl  # noqa: E402
from sasc.control.adapters import adapter_for  # noqa: E402
from sasc.envs import box2d  # noqa: E402


@pytest.mark.parametrize("key", sorted(box2d.ENV_IDS))
def test_registered_ids_pass_gymnasiums_checker(key):
    env = gym.make(box2d.ENV_IDS[key])
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def _rollout(env, seed, action, steps=60):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(action)
        out.append(obs)
        if term or trunc:
            break
    return np.array(out), info


def test_equal_seeds_equal_rollouts_and_moving_obstacle_crosses():
    env = gym.make(box2d.ENV_IDS["moving"])
    a, info_a = _rollout(env, 3, np.array([0.3, 0.0]))
    b, _ = _rollout(env, 3, np.array([0.3, 0.0]))
    np.testing.assert_array_equal(a, b)
    ob = info_a["obstacles"]
    assert ob.shape == (1, 5) and ob[0, 2] == 1.0 and -3.5 <= ob[0, 3] <= -2.0


def test_leg_touching_ground_is_a_crash():
    # Main engine off: the lander falls legs first onto the flat ground.
    _, info = _rollout(gym.make(box2d.ENV_IDS["open"]), 0, np.array([-1.0, 0.0]), steps=300)
    assert info["outcome"] == "crash_ground"
    assert any(info["leg_contacts"])


def test_flying_into_the_gap_circle_is_an_obstacle_crash_and_crossing_the_line_succeeds():
    env = gym.make(box2d.ENV_IDS["gap"])
    env.reset(seed=0)
    lander = env.unwrapped.lander
    for body in (lander, *env.unwrapped.legs):  # aimed at the upper circle's centre
        body.position = (body.position[0] + 4.0, body.position[1] + 3.0)
        body.linearVelocity = (6.0, 0.0)
    for _ in range(200):
        _, _, term, _, info = env.step(np.array([0.0, 0.0]))
        if term:
            break
    assert info["outcome"] == "crash_obstacle"
    env = gym.make(box2d.ENV_IDS["open"])
    env.reset(seed=0)
    for body in (env.unwrapped.lander, *env.unwrapped.legs):
        body.position = (body.position[0] + 11.5, body.position[1])
        body.linearVelocity = (3.0, 1.0)
    for _ in range(50):
        _, reward, term, _, info = env.step(np.array([0.0, 0.0]))
        if term:
            break
    assert info["outcome"] == "success" and reward == 100.0


def test_shared_control_uses_the_worlds_own_adapter():
    env = gym.make(box2d.ENV_IDS["gap"])
    assert adapter_for(env) is box2d.obstacle_world_adapter
    obs, info = env.reset(seed=1)
    state, ctx = box2d.obstacle_world_adapter(obs, info, env)
    assert state.shape == (6,) and abs(state[0] - box2d.START[0]) < 0.5
    assert ctx["ground_y"] == box2d.GROUND_Y and ctx["obstacles"].shape == (2, 5)
    shared = SharedControl(gym.make(box2d.ENV_IDS["gap"]))
    shared.reset(seed=1)
    _, _, _, _, info = shared.step(np.array([1.0, 0.0]))
    assert info["mode"] in ("accepted", "blocked", "replaced")
    with pytest.raises(ValueError, match="world"):
        box2d.ObstacleLunarLander(world="nowhere")
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan, 0.0]))


def _vertical_bias(model, world: str, seeds=range(900, 903)) -> float:
    """Mean true minus predicted vertical acceleration (m/s^2) over the scripted
    pilot's episodes in ``world``."""
    from sasc.control.adapters import box2d_engine
    from sasc.envs import ScriptedPilot

    env = gym.make(box2d.ENV_IDS[world])
    adapter = adapter_for(env)
    errors = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        pilot = ScriptedPilot(height=box2d.GAP_Y)
        x, _ = adapter(obs, info, env)
        for _ in range(600):
            a = np.asarray(pilot.act(x, info), dtype=float)
            obs, _, term, trunc, info = env.step(a.astype(np.float32))
            x1, _ = adapter(obs, info, env)
            if term or trunc:
                break
            errors.append((x1[4] - model.predict(x, box2d_engine(a))[4]) / box2d.DT)
            x = x1
    env.close()
    return float(np.mean(errors))


def test_worlds_default_model_is_fitted_on_free_flight_and_unbiased_there():
    from sasc.control.models import default_model

    shared = SharedControl(gym.make(box2d.ENV_IDS["moving"]))
    assert shared.model.to_json() == default_model("box2d-obstacle").to_json()
    # Gymnasium's lander's model learnt a lift near the ground from legs-on-ground
    # transitions: in these worlds it under-predicts the fall; the world's own does not.
    assert _vertical_bias(default_model("box2d"), "moving") < -0.4
    assert abs(_vertical_bias(default_model("box2d-obstacle"), "moving")) < 0.15
