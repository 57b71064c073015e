"""A Gymnasium vector env over the Rust `BatchLander` (N envs per call)."""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from sasc import _sasc
from sasc.envs.layout import Layout, resolve_layout

OUTCOMES = (None, "success", "crash_ground", "crash_obstacle", "out_of_bounds")


class LanderVectorEnv(VectorEnv):
    """`num_envs` lander episodes stepped together in Rust (GIL released).

    Episodes reset automatically in the same step (`AutoresetMode.SAME_STEP`):
    the returned observation of a finished env is the first of its next
    episode, and `info["final_obs"]` holds the last one.

    Args:
        num_envs: Number of envs.
        layout: Preset name or :class:`sasc.envs.Layout`.
        seed: Seed of the per-env seed streams (also settable by `reset`).
        max_episode_steps: Truncate episodes after this many steps (0 = never).
        config: Optional physics/reward config dict.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        layout: str | Layout = "open",
        seed: int = 0,
        max_episode_steps: int = 3000,
        config: dict[str, Any] | None = None,
    ) -> None:
        self.layout = resolve_layout(layout)
        self._batch = _sasc.BatchLander(
            self.layout.to_json(),
            int(num_envs),
            int(seed),
            json.dumps(config) if config else None,
            int(max_episode_steps),
        )
        self.num_envs = int(num_envs)
        x0, x1, y0, y1 = self.layout.bounds
        low = np.array([x0 - 20, y0 - 20, -3.1416, -1e4, -1e4, -1e4], dtype=np.float32)
        high = np.array([x1 + 20, y1 + 20, 3.1416, 1e4, 1e4, 1e4], dtype=np.float32)
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None

    @property
    def batch(self) -> _sasc.BatchLander:
        """The Rust batch (returns float64 arrays and outcome codes)."""
        return self._batch

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every env; `seed` re-seeds the per-env seed streams."""
        if seed is None:
            states = self._batch.states()
        else:
            states = self._batch.reset(int(seed))
        return states.astype(np.float32), {}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps all envs with `actions` of shape (num_envs, 2)."""
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"actions: expected shape ({self.num_envs}, 2), got {a.shape}")
        states, rewards, codes, truncated, terminal = self._batch.step(a)
        terminated = codes != 0
        info: dict[str, Any] = {"outcome_code": codes}
        done = terminated | truncated
        if done.any():
            info["final_obs"] = terminal.astype(np.float32)
            info["_final_obs"] = done
        return states.astype(np.float32), rewards, terminated, truncated, info
