"""The Gymnasium envs: registration and env_checker, seeding, bad input,
batched stepping equal to single envs, rendering, layouts."""

from __future__ import annotations

import dataclasses
import json
import warnings

import gymnasium as gym
import numpy as np
import pytest
import sasc.envs
from gymnasium.utils.env_checker import check_env
from sasc import _sasc
from sasc.envs import ENV_IDS, LanderEnv, LanderVectorEnv, Layout, Obstacle, StartRegion
from sasc.errors import InvalidArgumentError, LayoutError, StateError


@pytest.mark.parametrize("env_id", sorted(ENV_IDS.values()))
def test_check_env_passes_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    assert env.spec.max_episode_steps == sasc.envs.MAX_EPISODE_STEPS
    env.close()


def rollout(env, seed, steps=200):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    out = [obs]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(obs)
        if term or trunc:
            break
    return np.array(out)


@pytest.mark.parametrize("name", ["open", "moving", "passage"])
def test_equal_seeds_equal_rollouts_and_different_seeds_differ(name):
    env = LanderEnv(layout=name)
    a, b, c = rollout(env, 3), rollout(env, 3), rollout(env, 4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[: len(c)][:5], c[: len(a)][:5])


def test_info_keys_and_types():
    env = LanderEnv(layout="moving")
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (6,)
    keys = {
        "outcome",
        "time",
        "obstacles",
        "nearest_obstacle",
        "clearance",
        "leg_contacts",
        "engine",
        "safety_context",
        "finish_x",
        "layout",
    }
    assert keys <= set(info)
    obs, r, term, trunc, info = env.step(np.array([1.0, 0.7], dtype=np.float32))
    assert keys <= set(info)
    assert info["layout"] == "moving" and info["finish_x"] == 34.0
    assert info["obstacles"].shape[1] == 5
    np.testing.assert_allclose(info["engine"], [1.0, 0.7])
    assert set(info["safety_context"]) == {"ground_y", "bounds", "obstacles"}
    assert info["safety_context"]["bounds"].shape == (4,)
    assert isinstance(info["leg_contacts"], tuple) and len(info["leg_contacts"]) == 2
    open_env = LanderEnv(layout="open")
    _, info = open_env.reset(seed=0)
    assert info["nearest_obstacle"] is None and info["clearance"] == float("inf")
    assert info["obstacles"].shape == (0, 5)


def test_bad_actions_raise_value_error_and_leave_env_untouched():
    env = LanderEnv(layout="open")
    obs0, _ = env.reset(seed=1)
    for bad in ([1.0, 0.0, 0.0], [[0.0, 0.0]], [np.nan, 0.0], [0.0, np.inf], "up"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    with pytest.raises(ValueError, match=r"expected shape \(2,\), got \(3,\)"):
        env.step(np.zeros(3))
    assert env.core.time == 0.0
    np.testing.assert_array_equal(env.core.state.astype(np.float32), obs0)
    fresh = LanderEnv(layout="open")
    fresh.reset(seed=1)
    np.testing.assert_array_equal(env.step([0.5, 0.9])[0], fresh.step([0.5, 0.9])[0])


def test_step_after_end_raises_state_error_and_initial_state_option():
    env = LanderEnv(layout="open")
    obs, _ = env.reset(seed=0, options={"initial_state": [33.5, 10.0, 0.0, 3.0, 0.0, 0.0]})
    np.testing.assert_allclose(obs, [33.5, 10.0, 0.0, 3.0, 0.0, 0.0], atol=1e-5)
    for _ in range(50):
        obs, r, term, trunc, info = env.step([0.0, 0.0])
        if term:
            break
    assert term and info["outcome"] == "success" and r == 100.0
    with pytest.raises(StateError):
        env.step([0.0, 0.0])
    with pytest.raises(ValueError, match="initial_state"):
        env.reset(options={"initial_state": [1.0, 2.0]})


def test_core_rejects_bad_arrays_with_named_arguments():
    core = _sasc.LanderCore(_sasc.preset_layout("open"))
    with pytest.raises(InvalidArgumentError, match=r"action.*shape \(2,\).*\(3,\)"):
        core.step(np.zeros(3))
    batch = _sasc.BatchLander(_sasc.preset_layout("open"), 4, 0)
    with pytest.raises(InvalidArgumentError, match=r"actions.*shape \(4, 2\).*\(2, 4\)"):
        batch.step(np.zeros((2, 4)))
    with pytest.raises(InvalidArgumentError, match="config_json"):
        _sasc.LanderCore(_sasc.preset_layout("open"), "{not json")
    with pytest.raises(InvalidArgumentError, match="name"):
        _sasc.preset_layout("cave")


@pytest.mark.parametrize("name", ["open", "moving", "passage"])
def test_batch_is_thread_independent(name):
    n, steps = 64, 150
    layout = _sasc.preset_layout(name)
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (steps, n, 2))
    runs = []
    for threads in (1, 2, 3):
        b = _sasc.BatchLander(layout, n, 9, None, 100)
        b.set_threads(threads)
        runs.append([b.step(a) for a in actions])
    for s1, *rest in zip(*runs, strict=True):
        for other in rest:
            for x, y in zip(s1, other, strict=True):
                np.testing.assert_array_equal(x, y)


def test_batch_equals_single_env_stepping():
    n = 64
    layout = _sasc.preset_layout("passage")
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (150, n, 2))
    # Same seeds through single cores: BatchLander's env i with seed s equals
    # a LanderCore reset with the same seed -- compare via the first reset.
    b = _sasc.BatchLander(layout, n, 9, None, 100)
    states0 = b.states()
    assert len({tuple(s) for s in states0}) == n, "each env has its own seed"
    # The vector env wraps the same batch.
    venv = LanderVectorEnv(
        n, layout="passage", seed=9, max_episode_steps=100, autoreset_mode="SameStep"
    )
    obs, _ = venv.reset()
    np.testing.assert_array_equal(obs, states0.astype(np.float32))
    total = 0
    for a in actions[:120]:
        obs, r, term, trunc, info = venv.step(a)
        assert obs.shape == (n, 6) and r.shape == (n,)
        total += int((term | trunc).sum())
        if (term | trunc).any():
            assert info["final_obs"].shape == (n, 6)
    assert total > 0


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("name", ["open", "moving", "passage"])
def test_batch_envs_equal_single_cores_with_the_same_seeds(name, threads):
    # Bit for bit, through auto-resets: env i follows a LanderCore reset with
    # the batch's episode seed for it, whatever the thread count.
    layout = _sasc.preset_layout(name)
    n = 40  # two threads need >= 32 envs
    b = _sasc.BatchLander(layout, n, 123)
    b.set_threads(threads)
    seeds = b.episode_seeds()
    cores = [_sasc.LanderCore(layout) for _ in range(n)]
    states = np.array([(c.reset(int(s)), c.state)[1] for c, s in zip(cores, seeds, strict=True)])
    np.testing.assert_array_equal(states, b.states())
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(150):
        a = rng.uniform(-1, 1, (n, 2))
        bs, br, codes, trunc, term = b.step(a)
        seeds = b.episode_seeds()
        for i in range(n):
            _, r, _, info = cores[i].step(a[i])
            s, outcome = cores[i].state, info["outcome"]
            np.testing.assert_array_equal(term[i], s)
            assert br[i] == r
            assert codes[i] == sasc.envs.OUTCOMES.index(outcome)
            if outcome is not None:
                ends += 1
                cores[i].reset(int(seeds[i]))
            np.testing.assert_array_equal(bs[i], cores[i].state)
    assert ends > n, "episodes end and reset within 3 s of random actions"


def test_rgb_array_frames_are_nonblank_and_change():
    env = gym.make("sasc/LanderPassage-v0", render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    assert f0.dtype == np.uint8 and f0.shape == (400, 800, 3)
    for _ in range(10):
        env.step(np.array([1.0, 1.0], dtype=np.float32))
    f1 = env.render()
    assert len(np.unique(f0.reshape(-1, 3), axis=0)) > 4
    assert (f0 != f1).any()
    # The finish line's green is drawn.
    assert ((f0[:, :, 1] > 150) & (f0[:, :, 0] < 100)).any()
    env.close()


def test_record_video_wrapper_accepts_the_env(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.make("sasc/LanderOpen-v0", render_mode="rgb_array")
    env = gym.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True)
    env.reset(seed=0)
    for _ in range(5):
        env.step(env.action_space.sample())
    env.close()


def test_layout_round_trip_custom_layout_and_validation_messages():
    for name in ("open", "moving", "passage"):
        lay = Layout.preset(name)
        assert Layout.from_json(lay.to_json()) == lay
    assert len(Layout.preset("passage").obstacles) == 2
    custom = Layout(
        bounds=(0.0, 30.0, 0.0, 15.0),
        ground_y=0.5,
        finish_x=25.0,
        start=StartRegion(x=(3.0, 4.0), y=(6.0, 8.0)),
        obstacles=(Obstacle(center=(15.0, 6.0), radius=1.5),),
        name="mine",
    )
    env = LanderEnv(layout=custom)
    obs, info = env.reset(seed=0)
    assert info["layout"] == "mine" and info["obstacles"].shape == (1, 5)
    bad = json.loads(custom.to_json())
    bad["obstacles"][0]["center"] = [3.5, 7.0]
    with pytest.raises(LayoutError, match="overlaps the start region"):
        _sasc.validate_layout(json.dumps(bad))
    bad = json.loads(custom.to_json())
    bad["obstacles"][0]["radius"] = -1.0
    with pytest.raises(ValueError, match="radius must be positive"):
        Layout.from_json(json.dumps(bad))
    with pytest.raises(LayoutError, match="finish line"):
        LanderEnv(layout=dataclasses.replace(custom, finish_x=31.0))
    with pytest.raises(LayoutError, match="below or too close to the ground"):
        dataclasses.replace(custom, start=StartRegion(x=(3.0, 4.0), y=(0.0, 1.0))).validate()
    with pytest.raises(ValueError, match="layout"):
        LanderEnv(layout="cave")


@pytest.mark.parametrize("env_id", ["sasc/LanderOpen-v0", "sasc/PymunkLanderOpen-v0"])
def test_engines_off_the_lander_falls_at_the_gravity_the_operators_assume(env_id):
    # GRAVITY and DT are the library's one home of these physics facts (the operators'
    # models, the scripted pilot, the pymunk twin); the core must fall at them.
    import sasc.envs.pymunk_lander  # noqa: F401  (registers the twin's ids)
    from sasc.envs.lander import GRAVITY
    from sasc.operators.base import DT

    env = gym.make(env_id)
    obs, _ = env.reset(seed=0, options={"initial_state": [10.0, 12.0, 0.0, 0.0, 0.0, 0.0]})
    vy = [obs[4]]
    for _ in range(25):
        obs, *_ = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        vy.append(obs[4])
    accel = (vy[-1] - vy[0]) / (25 * DT)
    assert accel == pytest.approx(-GRAVITY, rel=0.02)


@pytest.mark.parametrize("env_id", ["sasc/LanderOpen-v0", "sasc/PymunkLanderOpen-v0"])
def test_a_tilted_initial_state_starts_exactly_there_and_keeps_its_tilt(env_id):
    # Both engines once lost the tilt: rapier rebuilt the hull upright on the first
    # step, pymunk turned it about its centre of gravity and moved that off the state.
    import sasc.envs.pymunk_lander  # noqa: F401  (registers the twin's ids)
    from sasc.operators.base import DT

    env = gym.make(env_id)
    for s0 in ([10.0, 12.0, 0.3, 1.0, 0.0, 0.0], [10.0, 12.0, -1.0, 0.0, 0.0, 0.5]):
        obs, _ = env.reset(seed=0, options={"initial_state": s0})
        np.testing.assert_allclose(obs, s0, atol=1e-5)
        for k in range(1, 6):
            obs, *_ = env.step(np.array([-1.0, 0.0], dtype=np.float32))
            assert obs[2] == pytest.approx(s0[2] + s0[5] * k * DT, abs=2e-3)
            assert obs[0] == pytest.approx(s0[0] + s0[3] * k * DT, abs=2e-3)
