"""Closed-loop behaviour of the safety autonomy and the shared-control wrapper
in every supported environment (Gymnasium's Box2D lander; the sasc envs once
registered)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from sasc.control import SafetyAutonomy, SharedControl, default_model
from sasc.control.adapters import adapter_for, default_config_for
from sasc.control.collect import pd_hover

#: Upright means |theta| below this (rad): not tipped past ~57 degrees.
UPRIGHT = 1.0


def _env_ids() -> list[str]:
    ids = ["LunarLanderContinuous-v3"]
    try:
        import sasc.envs  # noqa: F401
    except ImportError:
        return ids
    return ids + [
        i
        for i in ("sasc/LanderOpen-v0", "sasc/LanderMovingObstacles-v0", "sasc/LanderPassage-v0")
        if i in gym.registry
    ]


def _model(env_id: str):
    return default_model(env_id)


def hover_fraction(
    env_id: str, n_starts: int, seconds: float = 20.0, seed_base: int = 10_000
) -> float:
    """Fraction of seeded starts the autonomy alone keeps airborne and upright."""
    env = gym.make(env_id, max_episode_steps=10**6)
    adapter = adapter_for(env)
    pi = SafetyAutonomy(_model(env_id), **default_config_for(env))
    steps = int(round(seconds * 50))
    ok = 0
    for seed in range(n_starts):
        obs, info = env.reset(seed=seed_base + seed)
        alive = True
        for _ in range(steps):
            x, ctx = adapter(obs, info, env)
            obs, _, terminated, truncated, info = env.step(
                pi.act(x, {"safety_context": ctx}).astype(np.float32)
            )
            x, _ = adapter(obs, info, env)
            legs = info.get("leg_contacts", (False, False))
            if terminated or abs(x[2]) > UPRIGHT or any(legs):
                alive = False
                break
        ok += alive
    env.close()
    return ok / n_starts


@pytest.mark.slow
@pytest.mark.parametrize("env_id", _env_ids())
def test_autonomy_alone_keeps_lander_up_from_varied_starts(env_id):
    # The safety issue's bar: >= 95% of 50 varied starts in every env.
    assert hover_fraction(env_id, 50) >= 0.95


def _noisy_operator_crashes(env_id: str, wrapped: bool, n: int = 16) -> int:
    crashes = 0
    for seed in range(n):
        env = gym.make(env_id)
        if wrapped:
            env = SharedControl(env)
        adapter = adapter_for(env)
        rng = np.random.default_rng(seed)
        obs, info = env.reset(seed=seed)
        hold, burst = 0, np.zeros(2)
        for _ in range(500):
            x, ctx = adapter(obs, info, env)
            a = pd_hover(x, (x[0] + 4.0, ctx["ground_y"] + 3.0)) + rng.normal(0, 0.6, 2)
            if hold > 0:
                a, hold = burst, hold - 1
            elif rng.random() < 0.03:
                burst, hold = rng.uniform(-1, 1, 2), int(rng.integers(10, 30))
            obs, reward, terminated, truncated, info = env.step(
                np.clip(a, -1, 1).astype(np.float32)
            )
            if terminated or truncated:
                outcome = info.get("outcome")
                crashes += (outcome is not None and outcome != "success") or reward == -100
                break
        env.close()
    return crashes


@pytest.mark.slow
@pytest.mark.parametrize("env_id", _env_ids())
def test_noisy_operator_crashes_far_less_with_shared_control(env_id):
    alone = _noisy_operator_crashes(env_id, wrapped=False)
    shared = _noisy_operator_crashes(env_id, wrapped=True)
    assert alone >= 6, "the scripted operator should be bad enough to crash alone"
    assert shared <= alone // 3


def test_wrapper_info_and_validation():
    env = SharedControl(gym.make("LunarLanderContinuous-v3"))
    with pytest.raises(RuntimeError):
        env.step(np.zeros(2))
    env.reset(seed=3)
    _, _, _, _, info = env.step(np.array([0.5, 0.0]))
    for k in ("u_h", "u_a", "u"):
        assert info[k].shape == (2,) and np.all(np.isfinite(info[k]))
    assert info["mode"] in ("accepted", "blocked", "replaced")
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="horizon"):
        SharedControl(gym.make("LunarLanderContinuous-v3"), horizon=-1.0)
    with pytest.raises(ValueError, match="Box action space"):
        SharedControl(gym.make("LunarLander-v3"))
    with pytest.raises(ValueError, match="shape \\(2,\\)"):
        SharedControl(gym.make("MountainCarContinuous-v0"))


def test_wrapper_is_deterministic_for_a_seed():
    def run():
        env = SharedControl(gym.make("LunarLanderContinuous-v3"))
        obs, _ = env.reset(seed=5)
        out = []
        for t in range(60):
            obs, *_, info = env.step(np.array([np.sin(t / 5), np.cos(t / 7)]))
            out.append(info["u"])
        return np.array(out), obs

    (a, oa), (b, ob) = run(), run()
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(oa, ob)
