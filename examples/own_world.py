"""Safety-aware shared control on your own env, through a state adapter.

    python examples/own_world.py               # full: 20 episodes
    python examples/own_world.py --episodes 2  # a smoke run (what CI runs)

``RelativeLander`` is a world of its own: a lander among three boulders
(a custom :class:`sasc.envs.Layout`) whose observation is *relative* -- the
offset to the finish line, the heading as (cos, sin), the velocities -- not
the physical state. :class:`sasc.control.SharedControl` needs the physical
state ``[x, y, theta, vx, vy, omega]`` and the safety context (ground,
bounds, obstacles); ``state_adapter`` recovers them from the observation and
info. The Koopman model is the lander's: the world is passed as ``layout=``
to the registered passage id, whose default model SharedControl looks up
(the dynamics do not depend on the world).
A blind operator that always fires main engine and pushes right crashes
alone; under shared control it is kept off the boulders and the ground.
"""

from __future__ import annotations

import argparse
from typing import Any

import gymnasium as gym
import numpy as np
from sasc.control import SharedControl
from sasc.envs import ENV_IDS, LanderEnv, Layout, Obstacle, StartRegion

WORLD = Layout(
    bounds=(-10.0, 60.0, 0.0, 40.0),
    ground_y=2.0,
    finish_x=50.0,
    start=StartRegion(x=(0.0, 2.0), y=(14.0, 16.0)),
    obstacles=(
        Obstacle(center=(15.0, 12.0), radius=3.0),
        Obstacle(center=(27.0, 18.0), radius=3.0),
        Obstacle(center=(38.0, 10.0), radius=3.0),
    ),
    name="boulders",
)


class RelativeLander(gym.ObservationWrapper):
    """Observation: [finish_x - x, y - ground_y, cos theta, sin theta, vx, vy, omega]."""

    def __init__(self, env: LanderEnv) -> None:
        super().__init__(env)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (7,), np.float64)

    def observation(self, obs: np.ndarray) -> np.ndarray:
        lay = self.env.unwrapped.layout
        x, y, th, vx, vy, om = (float(v) for v in obs)
        return np.array([lay.finish_x - x, y - lay.ground_y, np.cos(th), np.sin(th), vx, vy, om])


def relative_adapter(obs: np.ndarray, info: dict, env: Any) -> tuple[np.ndarray, dict]:
    """Physical state and safety context from a RelativeLander observation and info."""
    lay = env.unwrapped.layout
    dx, h, c, s, vx, vy, om = obs
    state = np.array([lay.finish_x - dx, lay.ground_y + h, np.arctan2(s, c), vx, vy, om])
    context = {
        "ground_y": lay.ground_y,
        "bounds": np.array(lay.bounds),
        "obstacles": np.asarray(info["obstacles"]),
    }
    return state, context


def fly(env: gym.Env, episodes: int, seed: int) -> list[str]:
    outcomes = []
    for k in range(episodes):
        env.reset(seed=seed + k)
        for _ in range(1500):
            _, _, term, trunc, info = env.step(np.array([1.0, 0.8]))  # blind: up and right
            if term or trunc:
                break
        outcomes.append(info["outcome"] or "timeout")
    return outcomes


def main(argv: list[str] | None = None) -> dict[str, list[str]]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=0, help="a development seed (< 100)")
    args = p.parse_args(argv)
    alone = RelativeLander(LanderEnv(WORLD))
    world = gym.make(ENV_IDS["passage"], layout=WORLD)
    shared = SharedControl(RelativeLander(world), state_adapter=relative_adapter)
    result = {"alone": fly(alone, args.episodes, args.seed)}
    result["shared"] = fly(shared, args.episodes, args.seed)
    for key, outs in result.items():
        print(f"{key:6s}: " + ", ".join(f"{o} x{outs.count(o)}" for o in sorted(set(outs))))
    return result


if __name__ == "__main__":
    main()
