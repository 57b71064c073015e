"""Env stepping speed: Gymnasium's Box2D lander vs sasc (single and batched).

Run: python benches/bench_env.py [--seconds 1.0]

Measures in one run (same machine, same load):
- Gymnasium `LunarLanderContinuous-v3` unwrapped `step` (Box2D);
- `sasc.envs.LanderEnv.step` unwrapped (Python API over the Rust core);
- `LanderCore.step` (the binding alone);
- `BatchLander.step` for N = 64, 256, 1024 (env-steps/s, all threads).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
from sasc import _sasc
from sasc.envs import LanderEnv


def rate(step, reset, seconds: float, per_call: int = 1) -> float:
    """Calls per second of `step` (times `per_call`), resetting on episode end."""
    n, t0 = 0, time.perf_counter()
    deadline = t0 + seconds
    while True:
        for _ in range(100):
            if step():
                reset()
        n += 100
        now = time.perf_counter()
        if now >= deadline:
            return n * per_call / (now - t0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=1.0)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (4096, 2)).astype(np.float32)
    k = [0]

    def next_action():
        k[0] = (k[0] + 1) % len(acts)
        return acts[k[0]]

    box_id = "LunarLanderContinuous-v3"
    if box_id in gym.registry:
        box = gym.make(box_id).unwrapped
    else:  # gymnasium >= 1.0 spells it LunarLander-v3(continuous=True)
        box = gym.make("LunarLander-v3", continuous=True).unwrapped
    box.reset(seed=0)
    r_box = rate(lambda: box.step(next_action())[2], lambda: box.reset(), args.seconds)

    env = LanderEnv(layout="moving")
    env.reset(seed=0)
    r_env = rate(lambda: env.step(next_action())[2], lambda: env.reset(), args.seconds)

    core = _sasc.LanderCore(_sasc.preset_layout("moving"))
    core.reset(0)
    a64 = acts.astype(np.float64)
    seed = [0]

    def core_reset():
        seed[0] += 1
        core.reset(seed[0])

    def core_step():
        k[0] = (k[0] + 1) % len(a64)
        return core.step(a64[k[0]])[2] is not None

    r_core = rate(core_step, core_reset, args.seconds)

    print(f"Gymnasium Box2D LunarLanderContinuous unwrapped step: {r_box:12,.0f} steps/s")
    print(
        f"sasc LanderEnv.step (unwrapped, Python API):          {r_env:12,.0f} steps/s"
        f"  ({r_env / r_box:.1f}x Box2D)"
    )
    print(
        f"sasc LanderCore.step (binding only):                   {r_core:12,.0f} steps/s"
        f"  ({r_core / r_box:.1f}x Box2D)"
    )
    for n in (64, 256, 1024):
        r_b = batch_rate(n, rng.uniform(-1, 1, (16, n, 2)), args.seconds)
        print(
            f"sasc BatchLander.step N={n:5d}:                        {r_b:12,.0f} env-steps/s"
            f"  ({r_b / r_box:.0f}x Box2D)"
        )


def batch_rate(n: int, actions: np.ndarray, seconds: float) -> float:
    """Env-steps per second of `BatchLander.step` with `n` envs."""
    b = _sasc.BatchLander(_sasc.preset_layout("moving"), n, 0, None, 3000)
    j = [0]

    def step() -> bool:
        j[0] = (j[0] + 1) % len(actions)
        b.step(actions[j[0]])
        return False

    return rate(step, lambda: None, seconds, per_call=n)


if __name__ == "__main__":
    main()
