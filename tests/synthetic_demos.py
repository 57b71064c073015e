"""Scripted demonstrations in the study storage format, for tests and benchmarks
(a test fixture, not part of the package).

A scripted pilot with a known deterministic state -> action rule flies a simple
planar rigid-body model (gravity, a body-fixed main thruster, a torque from the
side thruster). Its trials are written as a run directory exactly as the study
writes them, so the whole imitation pipeline (reading, filtering, training,
export) can be checked against a rule whose answer is known. These are not the
lander's physics; evaluation against the real envs lives in
:mod:`sasc.imitation.evaluate`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from sasc.analysis.metrics import trial_metrics
from sasc.study import storage

DT = 0.1


def scripted_action(states: np.ndarray) -> np.ndarray:
    """The pilot's continuous command ``(n, 2)`` for states ``(n, 6)``.

    Main throttle holds a height and fights the sink rate; the side thruster
    levels the hull (``-theta``, ``-omega``) and steers the drift towards
    ``vx = 1``; both saturate at +-1.
    """
    s = np.atleast_2d(states)
    main = np.clip(0.5 - 0.5 * s[:, 4] + 0.3 * (8.0 - s[:, 1]) + 0.5 * np.cos(0.5 * s[:, 0]), -1, 1)
    side = np.clip(-2.0 * s[:, 2] - 1.0 * s[:, 5] + 0.3 * (s[:, 3] - 1.0), -1.0, 1.0)
    return np.stack([main, side], axis=1)


def rollout(seed: int, steps: int = 120, noise: float = 0.05) -> dict[str, np.ndarray]:
    """One scripted flight: arrays in the study's trajectory format.

    Args:
        seed: seeds the start state and the command noise.
        steps: number of control steps T.
        noise: standard deviation of the noise added to the pilot's command.
    """
    rng = np.random.default_rng(seed)
    x = np.array(
        [rng.uniform(-8, -4), rng.uniform(8, 12), rng.uniform(-0.5, 0.5),
         rng.uniform(-2.0, 4.0), rng.uniform(-1, 1), rng.uniform(-0.3, 0.3)]
    )  # fmt: skip
    states, commands = [x.copy()], []
    for _ in range(steps):
        u = np.clip(scripted_action(x)[0] + rng.normal(0, noise, 2), -1, 1)
        thrust = 20.0 * max(u[0], 0.0)
        acc = np.array([-np.sin(x[2]) * thrust, np.cos(x[2]) * thrust - 10.0])
        x = x.copy()
        x[5] += DT * 2.0 * u[1]
        x[2] += DT * x[5]
        x[3:5] += DT * acc
        x[0:2] += DT * x[3:5]
        states.append(x.copy())
        commands.append(u)
    u_h = np.asarray(commands)
    T = len(u_h)
    return {
        "t": np.arange(T + 1) * DT,
        "states": np.asarray(states),
        "u_h": u_h,
        "u_a": np.zeros((T, 2)),
        "u": u_h.copy(),
        "mode": np.zeros(T, dtype=np.int8),
        "obstacles": np.full((T + 1, 1, 5), np.nan),
    }


def write_run(
    run_dir: str | Path,
    *,
    n_participants: int = 2,
    trials: int = 5,
    envs: tuple[str, ...] = ("open",),
    paradigms: tuple[str, ...] = ("shared", "user"),
    fail_every: int = 4,
    steps: int = 120,
) -> Path:
    """Writes a run directory of scripted trials.

    Every ``fail_every``-th trial is stored with outcome ``"crash_ground"``.

    Returns:
        The run directory.
    """
    run_dir = storage.init_run(run_dir, {"synthetic": "synthetic_demos"})
    k = 0
    for p in range(n_participants):
        for e, env in enumerate(envs):
            for q, par in enumerate(paradigms):
                for i in range(trials):
                    k += 1
                    seed = 1000 * p + 100 * e + 10 * q + i
                    traj = rollout(seed, steps)
                    outcome = "crash_ground" if k % fail_every == 0 else "success"
                    row = {
                        "trial_id": f"p{p:02d}-{env}-{par}-{i:02d}", "participant": p,
                        "group": "A", "env": env, "paradigm": par, "block": q, "trial": i,
                        "position": k - 1, "seed": seed,
                        **trial_metrics(traj, outcome),
                    }  # fmt: skip
                    storage.save_trajectory(run_dir, row["trial_id"], traj)
                    storage.append_row(run_dir, row)
    return run_dir


__all__ = ["DT", "rollout", "scripted_action", "write_run"]
