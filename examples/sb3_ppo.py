"""PPO (stable-baselines3) on the Rust-batched lander, alone and under shared control.

    pip install sasc[rl]
    python examples/sb3_ppo.py                      # full: 200k steps per run
    python examples/sb3_ppo.py --timesteps 512      # a smoke run (what CI runs)

Both runs use ``gym.make_vec(..., vectorization_mode="vector_entry_point")``:
the Rust ``BatchLander`` steps all envs in one call; under shared control
:class:`sasc.control.vector.SharedControlVector` decides every env's shared
action in one batched call too. SB3 has its own ``VecEnv`` API, so
:class:`GymVectorToSB3` adapts a Gymnasium vector env in ``SAME_STEP``
autoreset (SB3's convention: ``terminal_observation`` in the info).

A note on ``max_episode_steps``: an untrained agent under shared control
rarely crashes -- the allocator replaces its unsafe actions -- so its episodes
hover until the time limit. The registered limit (3000 steps = 60 s) makes
rollouts of hovering episodes long; ``--max-episode-steps`` (default 600)
keeps early training informative.
"""

from __future__ import annotations

import argparse
from typing import Any

import gymnasium as gym
import numpy as np
import sasc.envs
from gymnasium.vector import AutoresetMode, VectorEnv
from sasc.control.vector import SharedControlVector
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv


class GymVectorToSB3(VecEnv):
    """A Gymnasium ``VectorEnv`` (SAME_STEP autoreset) as an SB3 ``VecEnv``."""

    def __init__(self, env: VectorEnv) -> None:
        if env.metadata.get("autoreset_mode") != AutoresetMode.SAME_STEP:
            raise ValueError("env: SB3 needs AutoresetMode.SAME_STEP")
        self.env = env
        self._actions: np.ndarray | None = None
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

    def reset(self) -> np.ndarray:
        seed = self._seeds[0] if any(s is not None for s in self._seeds) else None
        obs, _ = self.env.reset(seed=seed)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> Any:
        obs, rewards, terminated, truncated, info = self.env.step(self._actions)
        done = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(done):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), done, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.env, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.env, method_name)(*args, **kwargs)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._get_indices(indices))


def make(env_id: str, num_envs: int, max_steps: int, shared: bool) -> VecEnv:
    env = gym.make_vec(
        env_id,
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        max_episode_steps=max_steps,
        autoreset_mode=AutoresetMode.SAME_STEP,
    )
    return GymVectorToSB3(SharedControlVector(env) if shared else env)


def main(argv: list[str] | None = None) -> dict[str, float]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env-id", default=sasc.envs.ENV_IDS["passage"])
    p.add_argument("--timesteps", type=int, default=200_000)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--max-episode-steps", type=int, default=600)
    p.add_argument("--seed", type=int, default=0, help="a development seed (< 100)")
    args = p.parse_args(argv)
    n_steps = max(8, min(256, args.timesteps // args.num_envs))
    result = {}
    for shared in (False, True):
        venv = make(args.env_id, args.num_envs, args.max_episode_steps, shared)
        venv.seed(args.seed)
        model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=n_steps, seed=args.seed)
        model.learn(total_timesteps=args.timesteps)
        obs = venv.reset()
        total = np.zeros(args.num_envs)
        for _ in range(n_steps):
            action, _ = model.predict(obs, deterministic=True)
            obs, rewards, _, _ = venv.step(action)
            total += rewards
        key = "shared" if shared else "alone"
        result[key] = float(total.mean())
        print(f"PPO {key:6s}: mean return over {n_steps} steps = {result[key]:.1f}")
        venv.close()
    return result


if __name__ == "__main__":
    main()
