"""A Gymnasium vector env over the Rust `BatchLander` (N envs per call)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from sasc import _sasc
from sasc.envs.lander import FPS, observation_space, renderer_for
from sasc.envs.layout import Layout, resolve_layout
from sasc.envs.render import Renderer

#: Autoreset modes the Rust batch implements, by Gymnasium's names.
_RUST_AUTORESET: dict[AutoresetMode, Literal["next_step", "same_step"]] = {
    AutoresetMode.NEXT_STEP: "next_step",
    AutoresetMode.SAME_STEP: "same_step",
}
#: Keys `reset(options=...)` understands.
RESET_OPTIONS = ("reset_mask",)


def _autoreset(mode: AutoresetMode | str) -> AutoresetMode:
    try:
        mode = AutoresetMode(mode)
    except ValueError:
        pass
    if mode not in _RUST_AUTORESET:
        names = [m.value for m in _RUST_AUTORESET]
        raise ValueError(f"autoreset_mode: expected one of {names}, got {mode!r}")
    return AutoresetMode(mode)


class LanderVectorEnv(VectorEnv):
    """`num_envs` lander episodes stepped together in Rust (GIL released).

    Follows :class:`gymnasium.vector.VectorEnv`. Autoreset (``autoreset_mode``):

    - ``NEXT_STEP`` (default, Gymnasium's): the step that ends an episode
      returns its last observation; the next step ignores that env's action
      and returns the first observation of its next episode, reward 0.
    - ``SAME_STEP``: the step that ends an episode already returns the next
      episode's first observation; ``info["final_obs"]`` and
      ``info["final_info"]`` hold the last ones where ``info["_final_obs"]``.

    ``info`` (every step and reset): ``outcome_code`` (uint8, 0 flying,
    1..4 = :data:`OUTCOMES`) with its mask ``_outcome_code``.

    Seeds: ``reset(seed=s)`` re-seeds env ``i``'s stream from ``(s, i)``;
    ``reset(seed=[s_0, ..., s_n-1])`` env ``i`` from ``s_i`` alone (equal
    seeds, equal episodes; ``None`` continues that env's stream);
    ``reset()`` starts the next episode of every stream, except right after
    construction, whose ``seed`` already started the first ones.
    ``options={"reset_mask": mask}`` resets only where ``mask``.

    Args:
        num_envs: Number of envs (>= 1).
        layout: Preset name or :class:`sasc.envs.Layout`.
        seed: Seed of the per-env seed streams of the first episodes.
        max_episode_steps: Truncate episodes after this many steps (0 = never).
        config: Optional physics/reward config dict (as :class:`LanderEnv`).
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` or ``SAME_STEP`` (or their values).
        render_mode: ``None`` or ``"rgb_array"`` (``render`` returns one frame per env).
    """

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": FPS,
    }

    def __init__(
        self,
        num_envs: int,
        layout: str | Layout = "open",
        seed: int = 0,
        max_episode_steps: int = 3000,
        config: dict[str, Any] | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer):
            raise TypeError(f"num_envs: expected an int >= 1, got {num_envs!r}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        mode = _autoreset(autoreset_mode)
        self.layout = resolve_layout(layout)
        self._batch = _sasc.BatchLander(
            self.layout.to_json(),
            int(num_envs),
            int(seed),
            json.dumps(config) if config else None,
            int(max_episode_steps),
        )
        self._batch.set_autoreset(_RUST_AUTORESET[mode])
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.num_envs = int(num_envs)
        self.single_observation_space = observation_space(self.layout)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self._renderer: Renderer | None = None
        # The constructor's seed started the first episodes; a seedless
        # first reset keeps them.
        self._fresh = True

    @property
    def batch(self) -> _sasc.BatchLander:
        """The Rust batch (returns float64 arrays and outcome codes)."""
        return self._batch

    @property
    def autoreset_mode(self) -> AutoresetMode:
        """When finished episodes reset (see the class docstring)."""
        return self.metadata["autoreset_mode"]

    def _all(self, value: bool) -> np.ndarray:
        return np.full(self.num_envs, value, dtype=bool)

    def _reset_mask(self, options: dict[str, Any] | None) -> np.ndarray | None:
        if not options:
            return None
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"options: unknown keys {unknown}; expected only {RESET_OPTIONS}")
        mask = np.asarray(options["reset_mask"])
        if mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
            raise ValueError(
                f"options['reset_mask']: expected a bool array of shape ({self.num_envs},), "
                f"got {mask.dtype} {mask.shape}"
            )
        return mask

    def _seed_list(self, seed: Sequence[int | None]) -> list[int | None]:
        seeds = list(seed)
        if len(seeds) != self.num_envs or not all(
            s is None or (isinstance(s, int | np.integer) and s >= 0) for s in seeds
        ):
            raise ValueError(
                f"seed: expected an int, None or a list of {self.num_envs} ints >= 0 or None, "
                f"got {seed!r}"
            )
        return [None if s is None else int(s) for s in seeds]

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every env (or those in ``options["reset_mask"]``); see the class docstring.

        Returns:
            ``(observations (num_envs, 6) float32, info)``.
        """
        mask = self._reset_mask(options)
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            if mask is not None:
                raise ValueError("seed: with options['reset_mask'] pass a list of seeds or None")
            if seed < 0:
                raise ValueError(f"seed: expected an int >= 0, got {seed}")
            states = self._batch.reset(int(seed))
        elif seed is None and mask is None and self._fresh:
            states = self._batch.states()
        elif seed is None or isinstance(seed, Sequence) and not isinstance(seed, str):
            seeds = [None] * self.num_envs if seed is None else self._seed_list(seed)
            on = self._all(True) if mask is None else mask
            states = self._batch.reset_envs(seeds, [bool(m) for m in on])
        else:
            raise TypeError(f"seed: expected an int, None or a list of ints, got {seed!r}")
        self._fresh = False
        codes = np.zeros(self.num_envs, dtype=np.uint8)
        return states.astype(np.float32), {"outcome_code": codes, "_outcome_code": self._all(True)}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps all envs with `actions` of shape (num_envs, 2)."""
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"actions: expected shape ({self.num_envs}, 2), got {a.shape}")
        self._fresh = False
        states, rewards, codes, truncated, terminal = self._batch.step(a)
        terminated = codes != 0
        info: dict[str, Any] = {"outcome_code": codes, "_outcome_code": self._all(True)}
        done = terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            info["final_obs"] = terminal.astype(np.float32)
            info["_final_obs"] = done
            info["final_info"] = {"outcome_code": codes.copy(), "_outcome_code": done.copy()}
            info["_final_info"] = done.copy()
        return states.astype(np.float32), rewards, terminated, truncated, info

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame (H, W, 3) per env with ``render_mode="rgb_array"``."""
        self._renderer = renderer_for(self, self._renderer)
        if self._renderer is None:
            return None
        return tuple(self._renderer.frame(self._batch.scene(i)) for i in range(self.num_envs))
