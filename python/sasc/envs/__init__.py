"""Gymnasium envs of the lander in the paper's three environments.

Importing this package registers `sasc/LanderOpen-v0`,
`sasc/LanderMovingObstacles-v0` and `sasc/LanderPassage-v0` (time limit
3000 steps = 60 s), each with the Rust-batched :class:`LanderVectorEnv` as
its vector entry point: ``gym.make_vec(id, num_envs=8,
vectorization_mode="vector_entry_point")``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from sasc.envs.info import OUTCOMES
from sasc.envs.lander import LanderEnv
from sasc.envs.layout import PRESETS, Layout, Obstacle, Spawner, StartRegion, resolve_layout
from sasc.envs.scripted import ScriptedPilot
from sasc.envs.vector import LanderVectorEnv

#: Episode length limit of the registered ids (steps at 50 Hz).
MAX_EPISODE_STEPS = 3000

#: Registered id per layout preset (paper Env 1, 2, 3).
ENV_IDS: dict[str, str] = dict(
    zip(
        PRESETS,
        ("sasc/LanderOpen-v0", "sasc/LanderMovingObstacles-v0", "sasc/LanderPassage-v0"),
        strict=True,
    )
)


def register_ids(
    ids: Mapping[str, str], entry_point: str, key_arg: str, max_episode_steps: int, **extra: Any
) -> None:
    """Register each Gymnasium id of ``ids`` (key -> id) once, made with ``{key_arg: key}``."""
    for key, env_id in ids.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=entry_point,
                kwargs={key_arg: key},
                max_episode_steps=max_episode_steps,
                **extra,
            )


register_ids(
    ENV_IDS,
    "sasc.envs.lander:LanderEnv",
    "layout",
    MAX_EPISODE_STEPS,
    vector_entry_point="sasc.envs.vector:LanderVectorEnv",
)

__all__ = [
    "ENV_IDS",
    "MAX_EPISODE_STEPS",
    "OUTCOMES",
    "PRESETS",
    "LanderEnv",
    "LanderVectorEnv",
    "Layout",
    "Obstacle",
    "ScriptedPilot",
    "Spawner",
    "StartRegion",
    "register_ids",
    "resolve_layout",
]
