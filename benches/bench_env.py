"""Env stepping speed: Gymnasium's Box2D lander vs sasc (single and batched).

Run: python benches/bench_env.py [--seconds 1.0] [--repeat 3]

Measures in one run (same machine, same load), `--repeat` times interleaved,
and prints the median rate and the median of the per-round ratios (a shared
machine's load changes from second to second; ratios within a round share it):
- Gymnasium `LunarLanderContinuous-v3` unwrapped `step` (Box2D);
- `sasc.envs.LanderEnv.step` unwrapped (Python API over the Rust core);
- `LanderCore.step` (the binding alone);
- `BatchLander.step` for N = 64, 256, 1024, 4096 in the moving and open
  layouts on 1 and 2 threads (env-steps/s), beside one `LanderEnv` stepped
  in a Rust loop (`_sasc.single_env_rate`, the per-core limit): the table
  gives the 2-thread/1-thread scaling and the 2-thread rate over twice the
  single-env rate;
- `gym.make_vec("sasc/LanderMovingObstacles-v0", num_envs=VEC_N)` in the
  modes "sync", "async" and "vector_entry_point" (the Rust batch), and the
  batch under `SharedControlVector` (one `decide_batch` per step) beside a
  single-env `SharedControl` loop (env-steps/s; `--vec-n`, default 64).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import numpy as np
from sasc import _sasc
from sasc.control import SharedControl
from sasc.control.vector import SharedControlVector
from sasc.envs import ENV_IDS, LanderEnv

VEC_MODES = ("sync", "async", "vector_entry_point")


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


BATCH_NS = (64, 256, 1024, 4096)
BATCH_LAYOUTS = ("moving", "open")


def batch_rate(
    n: int, actions: np.ndarray, seconds: float, threads: int, layout: str = "moving"
) -> float:
    """Env-steps per second of `BatchLander.step` with `n` envs."""
    b = _sasc.BatchLander(_sasc.preset_layout(layout), n, 0, None, 3000)
    b.set_threads(threads)
    b.step(actions[0])  # starts the worker threads
    j = [0]

    def step() -> bool:
        j[0] = (j[0] + 1) % len(actions)
        b.step(actions[j[0]])
        return False

    return rate(step, lambda: None, seconds, per_call=n)


def vector_rate(env, actions: np.ndarray, seconds: float) -> float:
    """Env-steps per second of a Gymnasium vector env (autoreset inside)."""
    env.reset(seed=0)
    j = [0]

    def step() -> bool:
        j[0] = (j[0] + 1) % len(actions)
        env.step(actions[j[0]])
        return False

    return rate(step, lambda: None, seconds, per_call=env.num_envs)


def make_vector(mode: str, n: int, shared: bool = False):
    # Python's vector envs stack the infos: they need the fixed-shape ones.
    kwargs = {} if mode == "vector_entry_point" else {"numeric_info": True}
    env = gym.make_vec(ENV_IDS["moving"], num_envs=n, vectorization_mode=mode, **kwargs)
    return SharedControlVector(env) if shared else env


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--vec-n", type=int, default=64, help="envs of the vector rows")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (4096, 2)).astype(np.float32)
    cursor = [0]  # index of the next action, shared by every timed loop

    def next_action():
        cursor[0] = (cursor[0] + 1) % len(acts)
        return acts[cursor[0]]

    box_id = "LunarLanderContinuous-v3"
    if box_id in gym.registry:
        box = gym.make(box_id).unwrapped
    else:  # gymnasium >= 1.0 spells it LunarLander-v3(continuous=True)
        box = gym.make("LunarLander-v3", continuous=True).unwrapped
    box.reset(seed=0)
    env = LanderEnv(layout="moving")
    env.reset(seed=0)
    core = _sasc.LanderCore(_sasc.preset_layout("moving"))
    core.reset(0)
    a64 = acts.astype(np.float64)
    seed = [0]

    def core_reset():
        seed[0] += 1
        core.reset(seed[0])

    def core_step():
        cursor[0] = (cursor[0] + 1) % len(a64)
        return core.step(a64[cursor[0]])[2]

    batch_actions = {n: rng.uniform(-1, 1, (16, n, 2)) for n in BATCH_NS}
    vec_actions = rng.uniform(-1, 1, (16, args.vec_n, 2)).astype(np.float32)
    vectors = {mode: make_vector(mode, args.vec_n) for mode in VEC_MODES}
    vectors["shared_vector"] = make_vector("vector_entry_point", args.vec_n, shared=True)
    shared = SharedControl(gym.make(ENV_IDS["moving"]))
    shared.reset(seed=0)
    rows: dict[str, list[float]] = {}
    ratios: dict[str, list[float]] = {}
    for _ in range(args.repeat):
        r = {
            "box": rate(lambda: box.step(next_action())[2], lambda: box.reset(), args.seconds),
            "env": rate(lambda: env.step(next_action())[2], lambda: env.reset(), args.seconds),
            "core": rate(core_step, core_reset, args.seconds),
        }
        for lay in BATCH_LAYOUTS:
            r[f"rust1_{lay}"] = _sasc.single_env_rate(
                _sasc.preset_layout(lay), int(150_000 * args.seconds)
            )
            for n, a in batch_actions.items():
                for t in (1, 2):
                    r[f"batch_{lay}_{n}_t{t}"] = batch_rate(n, a, args.seconds, t, lay)
        for key, venv in vectors.items():
            r[key] = vector_rate(venv, vec_actions, args.seconds)
        r["shared_single"] = rate(
            lambda: any(shared.step(next_action())[2:4]), lambda: shared.reset(), args.seconds
        )
        for key, v in r.items():
            rows.setdefault(key, []).append(v)
            ratios.setdefault(key, []).append(v / r["box"])
        for lay in BATCH_LAYOUTS:
            for n in BATCH_NS:
                k = f"batch_{lay}_{n}"
                ratios.setdefault(k + "_scaling", []).append(r[k + "_t2"] / r[k + "_t1"])
                ratios.setdefault(k + "_t1_limit", []).append(r[k + "_t1"] / r[f"rust1_{lay}"])
                ratios.setdefault(k + "_t2_limit", []).append(
                    r[k + "_t2"] / (2 * r[f"rust1_{lay}"])
                )

    def line(label: str, key: str, unit: str) -> None:
        v, q = statistics.median(rows[key]), statistics.median(ratios[key])
        print(f"{label:<54}{v:12,.0f} {unit}  ({q:.1f}x Box2D)")

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(
        f"median of {args.repeat} rounds of {args.seconds:g} s; cores {os.cpu_count()}, "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    )
    print(
        f"{'Gymnasium Box2D LunarLanderContinuous unwrapped step:':<54}"
        f"{statistics.median(rows['box']):12,.0f} steps/s"
    )
    line("sasc LanderEnv.step (unwrapped, Python API):", "env", "steps/s")
    line("sasc LanderCore.step (binding only):", "core", "steps/s")
    n = args.vec_n
    for mode in VEC_MODES:
        line(f"make_vec N={n} {mode}:", mode, "env-steps/s")
    line(f"SharedControlVector(make_vec N={n} vector_entry_point):", "shared_vector", "env-steps/s")
    line("SharedControl(gym.make) single-env loop:", "shared_single", "steps/s")
    print(
        "\nBatchLander.step, env-steps/s (median); scaling = 2 threads / 1 thread and"
        "\nlimit = batch / (threads x one Rust LanderEnv), medians of per-round ratios:"
    )
    print(
        f"{'layout':<8}{'N':>6}{'1 thread':>12}{'2 threads':>12}{'scaling':>9}"
        f"{'1T/limit':>10}{'2T/limit':>10}"
    )
    med = statistics.median
    for lay in BATCH_LAYOUTS:
        for n in BATCH_NS:
            k = f"batch_{lay}_{n}"
            print(
                f"{lay:<8}{n:>6}{med(rows[k + '_t1']):>12,.0f}{med(rows[k + '_t2']):>12,.0f}"
                f"{med(ratios[k + '_scaling']):>8.2f}x{med(ratios[k + '_t1_limit']):>10.2f}"
                f"{med(ratios[k + '_t2_limit']):>10.2f}"
            )
        print(
            f"{lay:<8}{'limit':>6}{med(rows[f'rust1_{lay}']):>12,.0f}"
            f"{2 * med(rows[f'rust1_{lay}']):>12,.0f}  (one Rust LanderEnv, x2 for 2 cores)"
        )
    for venv in vectors.values():
        venv.close()


if __name__ == "__main__":
    main()
