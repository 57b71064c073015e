"""The Rust-batched vector env follows Gymnasium's VectorEnv contract."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import sasc.envs
from gymnasium.vector import AutoresetMode
from sasc.envs import ENV_IDS, LanderVectorEnv

N, LIMIT = 4, 12


def _run(env, steps, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    return [env.step(rng.uniform(-1, 1, (env.num_envs, 2))) for _ in range(steps)]


def test_make_vec_vector_entry_point_gives_the_rust_batched_env():
    env = gym.make_vec(ENV_IDS["passage"], num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(env, LanderVectorEnv)
    assert env.layout.name == "passage" and env.num_envs == 3
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = env.reset(seed=1)
    assert obs.shape == (3, 6) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    assert info["outcome_code"].shape == (3,) and info["_outcome_code"].all()
    env.close()


def test_reset_seeds_int_list_and_none():
    env = LanderVectorEnv(N, layout="moving", seed=3)
    first, _ = env.reset()  # right after construction: the constructor's seed
    np.testing.assert_array_equal(first, env.batch.states().astype(np.float32))
    a, _ = env.reset(seed=5)
    b, _ = env.reset(seed=5)
    np.testing.assert_array_equal(a, b)
    c, _ = env.reset()  # no seed: every stream's next episode
    assert not np.any(np.all(c == b, axis=1))
    d, _ = env.reset(seed=[7, 7, None, 8])
    np.testing.assert_array_equal(d[0], d[1])
    assert not np.array_equal(d[0], d[3])
    mask = np.array([False, True, False, False])
    e, _ = env.reset(seed=[None, 8, None, None], options={"reset_mask": mask})
    np.testing.assert_array_equal(e[1], d[3])
    np.testing.assert_array_equal(e[[0, 2, 3]], d[[0, 2, 3]])


def test_bad_reset_and_step_arguments_name_the_argument():
    env = LanderVectorEnv(N)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"initial_state": 0})
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": np.ones(N)})
    with pytest.raises(ValueError, match="actions"):
        env.step(np.zeros((N + 1, 2)))
    with pytest.raises(ValueError, match="autoreset_mode"):
        LanderVectorEnv(2, autoreset_mode=AutoresetMode.DISABLED)
    with pytest.raises(TypeError, match="num_envs"):
        LanderVectorEnv(2.5)


def test_autoreset_next_step_and_same_step_tell_the_same_episodes():
    same = LanderVectorEnv(N, seed=2, max_episode_steps=LIMIT, autoreset_mode="SameStep")
    nxt = LanderVectorEnv(N, seed=2, max_episode_steps=LIMIT)
    same.reset(seed=9)
    nxt.reset(seed=9)
    zeros = np.zeros((N, 2))
    for _ in range(LIMIT - 1):
        so, sr, st, su, _ = same.step(zeros)
        no, nr, nt, nu, _ = nxt.step(zeros)
        np.testing.assert_array_equal(so, no)
        np.testing.assert_array_equal(sr, nr)
    so, sr, st, su, sinfo = same.step(zeros)
    no, nr, nt, nu, ninfo = nxt.step(zeros)
    assert su.all() and nu.all() and not st.any()
    # SAME_STEP: the next episode's first obs now, the last one in final_obs.
    assert sinfo["_final_obs"].all() and sinfo["_final_info"].all()
    np.testing.assert_array_equal(sinfo["final_obs"], no)
    assert "final_obs" not in ninfo
    # NEXT_STEP: one step later, reward 0, the same first obs; the action is ignored.
    no2, nr2, nt2, nu2, _ = nxt.step(np.ones((N, 2)))
    np.testing.assert_array_equal(no2, so)
    assert (nr2 == 0).all() and not nt2.any() and not nu2.any()


def test_gymnasium_vector_wrappers_and_recorded_statistics():
    env = gym.make_vec(
        ENV_IDS["open"], num_envs=N, vectorization_mode="vector_entry_point", max_episode_steps=20
    )
    env = gym.wrappers.vector.RecordEpisodeStatistics(env)
    env = gym.wrappers.vector.NormalizeObservation(env)
    env.reset(seed=0)
    returns = []
    for _, _, term, trunc, info in _run(env, 45):
        if "episode" in info:
            done = info["_episode"]
            assert np.array_equal(done, term | trunc)
            returns.extend(info["episode"]["r"][done])
            assert (info["episode"]["l"][done] <= 20).all()
    assert len(returns) >= N
    assert np.isfinite(returns).all()


def test_seeded_vector_episodes_equal_single_cores_step_by_step():
    vec = LanderVectorEnv(2, layout="passage", seed=0, max_episode_steps=30)
    vec.reset(seed=4)
    seeds = vec.batch.episode_seeds()
    cores = [sasc._sasc.LanderCore(vec.layout.to_json()) for _ in seeds]
    states = [(c.reset(int(s)), c.state)[1] for c, s in zip(cores, seeds, strict=True)]
    np.testing.assert_array_equal(np.array(states), vec.batch.states())
    rng = np.random.default_rng(3)
    for _ in range(25):
        a = rng.uniform(-1, 1, (2, 2))
        obs, r, *_ = vec.step(a)
        for i, core in enumerate(cores):
            s, ri, *_ = core.step(a[i])
            np.testing.assert_array_equal(obs[i], s)
            assert r[i] == ri


def test_render_gives_one_frame_per_env():
    env = LanderVectorEnv(2, layout="moving", render_mode="rgb_array")
    env.reset(seed=0)
    frames = env.render()
    assert len(frames) == 2
    assert frames[0].ndim == 3 and frames[0].shape[2] == 3 and frames[0].dtype == np.uint8
    assert LanderVectorEnv(1).render() is None
