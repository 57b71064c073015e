"""Gymnasium conventions: RecordVideo, play's key map, recorders that stack infos."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from sasc.control import SharedControl
from sasc.envs import ENV_IDS, LanderEnv
from sasc.envs.info import NUMERIC_INFO_KEYS
from sasc.envs.keys import KEYBOARD


def test_record_video_writes_a_video_file(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.make(ENV_IDS["moving"], render_mode="rgb_array", max_episode_steps=15)
    env = gym.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True)
    env.reset(seed=0)
    done = False
    while not done:
        *_, term, trunc, _ = env.step(np.array([1.0, 0.0], dtype=np.float32))
        done = term or trunc
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_keys_to_action_maps_every_key_combination():
    pygame = pytest.importorskip("pygame")
    mapping = LanderEnv().get_keys_to_action()
    assert len(mapping) == 2 * 7  # arrows and W/A/D, every non-empty combination
    up, right = pygame.K_UP, pygame.K_RIGHT
    np.testing.assert_array_equal(mapping[(up,)], [1.0, 0.0])
    np.testing.assert_array_equal(mapping[tuple(sorted((up, right)))], [1.0, 1.0])
    np.testing.assert_array_equal(mapping[(pygame.K_a,)], [-1.0, -1.0])
    assert set(KEYBOARD) == {"up", "left", "right"}


def _assert_numeric(infos, keys):
    first = infos[0]
    assert set(keys) <= set(first)
    for info in infos:
        assert set(info) == set(first)
        for k, v in info.items():
            assert np.shape(v) == np.shape(first[k]), k
            assert np.asarray(v).dtype.kind in "biuf", k


def test_numeric_infos_keep_keys_and_shapes_at_reset_and_every_step():
    env = LanderEnv("moving", numeric_info=True)
    shared = SharedControl(gym.make(ENV_IDS["moving"]), numeric_info=True)
    rng = np.random.default_rng(0)
    for e in (env, shared):
        infos = [e.reset(seed=1)[1]]
        for _ in range(200):
            *_, term, trunc, info = e.step(rng.uniform(-1, 1, 2).astype(np.float32))
            infos.append(info)
            if term or trunc:
                break
        _assert_numeric(infos, NUMERIC_INFO_KEYS)
    assert np.isnan(infos[0]["u_h"]).all() and infos[0]["mode"] == -1
    assert {i["mode"] for i in infos[1:]} <= {0, 1, 2}
    with pytest.raises(TypeError, match="numeric_info"):
        LanderEnv(numeric_info="yes")


def test_minari_data_collector_records_numeric_infos(tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    env = gym.make(ENV_IDS["moving"], max_episode_steps=40)
    env = minari.DataCollector(SharedControl(env, numeric_info=True), record_infos=True)
    for seed in (0, 1):
        env.reset(seed=seed)
        for _ in range(40):
            *_, term, trunc, _ = env.step(np.array([1.0, 0.0], dtype=np.float32))
            if term or trunc:
                break
    ds = env.create_dataset("sasc/collector-test-v0")
    ep = next(ds.iterate_episodes())
    assert ep.infos["u"].shape[1:] == (2,) and len(ep.infos["mode"]) == len(ep.actions) + 1
