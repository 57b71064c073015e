"""Randomised layouts: valid sasc layouts in the asked ranges, reproducible from the seed."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from sasc.envs import LanderEnv, Layout
from sasc.envs.random_layouts import GAP_RANGE, SPEED_RANGE, gap_width, random_layout
from sasc.errors import InvalidArgumentError


def test_layouts_are_valid_in_range_and_reproducible():
    layouts = [random_layout(7, i) for i in range(20)]
    assert layouts[3] == random_layout(7, 3)
    assert layouts[3] != random_layout(8, 3)
    for lay in layouts:
        assert Layout.from_json(lay.to_json()) == lay  # validated by the Rust core
        assert GAP_RANGE[0] <= gap_width(lay) <= GAP_RANGE[1]
        low, high = sorted(lay.obstacles, key=lambda o: o.center[1])
        assert low.center[1] - low.radius <= lay.ground_y  # the gap is the only way
        assert high.center[1] + high.radius >= lay.bounds[3]
        if lay.spawner is not None:
            assert SPEED_RANGE[0] <= lay.spawner.speed[0] <= lay.spawner.speed[1] <= SPEED_RANGE[1]
    assert 3 <= sum(lay.spawner is not None for lay in layouts) <= 17
    env = LanderEnv(layouts[0])
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert np.all(np.isfinite(obs))
    with pytest.raises(InvalidArgumentError, match="seed"):
        random_layout(-1)
