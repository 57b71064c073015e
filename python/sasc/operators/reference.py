"""Gymnasium's Box2D ``LunarLanderContinuous-v3`` seen through the sasc env contract.

The sasc envs share this lander's dynamics in a wider world. This wrapper exposes the
Box2D lander the way they do — the observation is the physical state ``[x, y, theta,
vx, vy, omega]`` and ``info`` carries the contract's scene keys — so operators can be
exercised and cross-checked on the reference physics. Its world is 20 m wide with
uneven terrain; the finish line is ``finish_x`` (default 17 m, 7 m right of the start).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from sasc.errors import InvalidArgumentError


class Box2dReference(gym.Wrapper):
    """Physical-state view of Gymnasium's continuous lunar lander.

    Args:
        finish_x: x of the finish line (m), inside the 20 m world.
        max_episode_steps: Truncation horizon.
    """

    def __init__(self, finish_x: float = 17.0, max_episode_steps: int = 3000) -> None:
        if not (math.isfinite(finish_x) and 10.0 < finish_x < 20.0):
            raise InvalidArgumentError(f"finish_x must lie in (10, 20) m, got {finish_x}")
        super().__init__(gym.make("LunarLanderContinuous-v3", max_episode_steps=max_episode_steps))
        self.finish_x = float(finish_x)
        self.dt = 0.02
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (6,), np.float64)
        self._t = 0.0

    def _state(self) -> np.ndarray:
        lander = self.env.unwrapped.lander
        p, v = lander.position, lander.linearVelocity
        return np.array([p.x, p.y, lander.angle, v.x, v.y, lander.angularVelocity])

    def _info(self, outcome: str | None) -> dict[str, Any]:
        u = self.env.unwrapped
        legs = (bool(u.legs[0].ground_contact), bool(u.legs[1].ground_contact))
        ctx = {
            "ground_y": float(u.helipad_y),
            "bounds": np.array([0.0, 20.0, 0.0, 20.0]),
            "obstacles": np.zeros((0, 5)),
        }
        return {
            "outcome": outcome,
            "time": self._t,
            "obstacles": ctx["obstacles"],
            "nearest_obstacle": None,
            "clearance": math.inf,
            "leg_contacts": legs,
            "safety_context": ctx,
            "finish_x": self.finish_x,
            "start_x": 10.0,
            "layout": "box2d",
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset; returns the physical state and the contract info."""
        self.env.reset(seed=seed, options=options)
        self._t = 0.0
        return self._state(), self._info(None)

    def step(self, action):
        """Step; success when the hull crosses the finish line."""
        _, reward, terminated, truncated, _ = self.env.step(np.asarray(action, np.float32))
        self._t += self.dt
        s = self._state()
        outcome = None
        if s[0] > self.finish_x:
            outcome, terminated = "success", True
        elif terminated:
            outcome = "out_of_bounds" if not 0.0 < s[0] < 20.0 else "crash_ground"
            if not self.env.unwrapped.lander.awake and not self.env.unwrapped.game_over:
                outcome = "crash_ground"  # came to rest on the ground before the line
        return s, reward, terminated, truncated, self._info(outcome)


__all__ = ["Box2dReference"]
