"""The lander env's reward, from recorded states and actions.

sasc-core's env computes the reward of every step in Rust
(``crates/sasc-core/src/env.rs``, ``LanderEnv::step``); the study's fused loop
(``LanderCore.step_record``) does not hand it back. This is that rule in Python,
the one Python home of it: the study and IL evaluation compute their trajectories'
``rewards`` with :func:`trajectory_rewards`, and the pymunk twin
(:mod:`sasc.envs.pymunk_lander`) rewards its steps with :func:`shaping` and
:func:`step_reward`. It repeats the Rust arithmetic operation for operation, so the
rewards are bit-identical to the env's (``tests/test_reward.py`` replays flights and
compares step by step).

A step's reward is ``shaping(s') - shaping(s) - main_fuel * main_power -
side_fuel * |side_power|`` with ``shaping(s) = -progress * (finish_x - x) /
(finish_x - x_min) - tilt * |theta|`` and the engine powers of
:func:`sasc.operators.base.engine_power`; the step that ends the episode gets
``success`` on success and ``crash`` on any other outcome instead.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sasc.errors import InvalidArgumentError


@dataclass(frozen=True)
class RewardWeights:
    """The env config's ``reward`` section (sasc-core ``RewardConfig``; its defaults)."""

    #: Shaping points for covering the whole distance from ``x_min`` to the line.
    progress: float = 100.0
    #: Shaping points lost per radian of tilt.
    tilt: float = 10.0
    #: Fuel cost per step of full main engine (Gymnasium's).
    main_fuel: float = 0.3
    #: Fuel cost per step of full side engine (Gymnasium's).
    side_fuel: float = 0.03
    #: Reward of the step that crosses the finish line.
    success: float = 100.0
    #: Reward of a crashing or out-of-bounds step.
    crash: float = -100.0

    @classmethod
    def from_config(cls, config: Mapping[str, Any] | None) -> RewardWeights:
        """The weights of an env ``config`` (as ``LanderEnv(config=...)``): its
        ``reward`` section over the defaults.

        Raises:
            InvalidArgumentError: ``config["reward"]`` is not a mapping or has an
                unknown key (the env itself refuses these too).
        """
        section = (config or {}).get("reward") or {}
        if not isinstance(section, Mapping):
            raise InvalidArgumentError(
                f"config['reward']: expected a mapping, got {type(section).__name__}"
            )
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(section) - set(names))
        if unknown:
            raise InvalidArgumentError(
                f"config['reward']: unknown keys {unknown}; expected some of {names}"
            )
        return cls(**{k: float(v) for k, v in section.items()})


#: The env's default reward weights.
DEFAULT_WEIGHTS = RewardWeights()


def shaping(x: Any, theta: Any, finish_x: float, x_min: float, w: RewardWeights) -> Any:
    """The shaping potential at hull position ``x`` and angle ``theta`` (floats or arrays)."""
    span = finish_x - x_min
    return -w.progress * (finish_x - x) / span - w.tilt * np.abs(theta)


def step_reward(
    shaping_after: Any, shaping_before: Any, power: Any, outcome: str | None, w: RewardWeights
) -> Any:
    """One step's reward (arrays: every step's, ``outcome`` then applies to none).

    Args:
        shaping_after, shaping_before: :func:`shaping` after and before the step.
        power: the applied engine powers ``(main, side)`` (or ``(T, 2)``).
        outcome: the outcome the step ended the episode with, or None.
        w: the reward weights.
    """
    if outcome is not None:
        return w.success if outcome == "success" else w.crash
    p = np.asarray(power, dtype=np.float64)
    # The Rust expression's order: shaping - prev - main_fuel * main - side_fuel * |side|.
    return (
        shaping_after - shaping_before - w.main_fuel * p[..., 0] - w.side_fuel * np.abs(p[..., 1])
    )


def trajectory_rewards(
    states: np.ndarray,
    u: np.ndarray,
    outcome: str | None,
    layout_json: str,
    weights: RewardWeights = DEFAULT_WEIGHTS,
) -> np.ndarray:
    """The env's reward of every step of a recorded episode.

    Args:
        states: ``(T+1, 6)`` float64 states, the reset state first (as recorded).
        u: ``(T, 2)`` applied actions.
        outcome: the episode's outcome (None: it ran out of time); the last step's.
        layout_json: the layout's JSON (``LanderCore.layout_json``).
        weights: the env's reward weights (default: the env's defaults).

    Returns:
        ``(T,)`` float64 rewards.
    """
    # Imported here: sasc.operators (whose trial loop calls this) imports this module.
    from sasc.operators.base import engine_power

    states = np.asarray(states, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    n = u.shape[0]
    if states.shape != (n + 1, 6) or u.shape != (n, 2):
        raise InvalidArgumentError(
            f"states, u: expected shapes (T+1, 6) and (T, 2), got {states.shape} and {u.shape}"
        )
    layout = json.loads(layout_json)
    pot = shaping(
        states[:, 0], states[:, 2], float(layout["finish_x"]), layout["bounds"][0], weights
    )
    power = np.array([engine_power(m, s) for m, s in u.tolist()]).reshape(n, 2)
    rewards = np.asarray(step_reward(pot[1:], pot[:-1], power, None, weights), dtype=np.float64)
    if n and outcome is not None:
        rewards[-1] = step_reward(0.0, 0.0, power[-1], outcome, weights)
    return rewards


def episode_ends(n_steps: int, outcome: str | None) -> dict[str, np.ndarray]:
    """``terminations`` and ``truncations`` (``(T,)`` bool) of a recorded episode: its
    last step terminated (an outcome) or was truncated (the time ran out)."""
    terminations = np.zeros(n_steps, dtype=bool)
    truncations = np.zeros(n_steps, dtype=bool)
    if n_steps:
        (terminations if outcome is not None else truncations)[-1] = True
    return {"terminations": terminations, "truncations": truncations}


__all__ = [
    "DEFAULT_WEIGHTS",
    "RewardWeights",
    "episode_ends",
    "shaping",
    "step_reward",
    "trajectory_rewards",
]
