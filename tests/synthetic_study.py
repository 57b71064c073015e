"""A synthetic trial function: exercises the study machinery without any flight.

:func:`synthetic_trial` is **not** a model of the lander or of a person. It draws a
plausible-looking 2-D path and an outcome from the trial seed and a tiny learning state
(practice counts), so that the protocol, storage, executors, resume and report can be
run and tested end to end without the Rust core. Shared trials succeed more often, and
practice raises the success probability, so the analysis has effects to find.

Use it with ``sasc study run --trial-fn synthetic_study:synthetic_trial``.
Options (``config["options"]``): ``synthetic_delay_s`` sleeps that long per trial
(used by the kill/resume test to have trials in flight).
"""

from __future__ import annotations

import math
import time

import numpy as np
from sasc.analysis.metrics import trial_metrics

_BASE = {"open": 0.55, "moving": 0.35, "passage": 0.1}
_OBSTACLES = {
    "open": np.empty((0, 5)),
    "moving": np.array([[10.0, 12.0, 1.5, -2.0, 0.0]]),
    "passage": np.array([[10.0, 7.0, 3.0, 0.0, 0.0], [10.0, 17.0, 3.0, 0.0, 0.0]]),
}


def synthetic_trial(spec, operator_state, config):
    """Run one synthetic trial (see the module docstring; not flight).

    Args:
        spec: the :class:`~sasc.study.protocol.TrialSpec`.
        operator_state: ``None`` or ``{"practice": {env: n}}``.
        config: the study config (``options.synthetic_delay_s`` optional).

    Returns:
        ``(record, trajectory, new_operator_state)`` as the runner expects.
    """
    state = {"practice": {}} if operator_state is None else operator_state
    practice = dict(state["practice"])
    n = practice.get(spec.env, 0)
    rng = np.random.default_rng(spec.seed)
    p_user = min(0.95, _BASE[spec.env] + 0.02 * n)
    p = 0.95 if spec.paradigm == "shared" else p_user
    success = rng.random() < p
    steps = int(rng.integers(40, 80)) if spec.paradigm == "user" else int(rng.integers(80, 140))
    if not success:
        steps = max(2, int(steps * rng.uniform(0.2, 0.9)))
    dt = 0.2
    t = np.arange(steps + 1) * dt
    s = np.linspace(0.0, 1.0, steps + 1)
    x = 2.0 + 18.0 * s * (1.0 if success else 0.8)
    y = 12.0 + 4.0 * np.sin(math.pi * s) * rng.uniform(-1.0, 1.0) + rng.normal(0, 0.05, steps + 1)
    theta = np.cumsum(rng.normal(0, 0.03 if spec.paradigm == "shared" else 0.08, steps + 1))
    vx, vy = np.gradient(x, dt), np.gradient(y, dt)
    states = np.column_stack([x, y, theta, vx, vy, np.gradient(theta, dt)])
    u_h = np.clip(rng.normal(0.0, 0.5, (steps, 2)), -1.0, 1.0)
    if spec.paradigm == "shared":
        mode = rng.choice(np.array([0, 1, 2], dtype=np.int8), size=steps, p=[0.7, 0.2, 0.1])
        u_a = np.clip(rng.normal(0.0, 0.3, (steps, 2)), -1.0, 1.0)
        u = np.where(mode[:, None] == 0, u_h, np.where(mode[:, None] == 1, 0.0, u_a))
    else:
        mode = np.zeros(steps, dtype=np.int8)
        u_a = np.zeros((steps, 2))
        u = u_h.copy()
    base = _OBSTACLES[spec.env]
    obstacles = np.repeat(base[None, :, :], steps + 1, axis=0)
    if len(base):
        obstacles[:, :, 0] += t[:, None] * base[None, :, 3]
    traj = {
        "t": t,
        "states": states,
        "u_h": u_h,
        "u_a": u_a,
        "u": u,
        "mode": mode,
        "obstacles": obstacles,
    }
    outcome = "success" if success else ("crash_obstacle" if len(base) else "crash_ground")
    # A made-up clearance (centre to surface): there is no hull outline to measure from.
    gap = np.hypot(x[:, None] - obstacles[:, :, 0], y[:, None] - obstacles[:, :, 1])
    clearance = np.min(gap - obstacles[:, :, 2], axis=1, initial=np.inf)
    record = trial_metrics(traj, outcome, clearance=clearance)
    practice[spec.env] = n + 1
    delay = float(config.get("options", {}).get("synthetic_delay_s", 0.0))
    if delay > 0:
        time.sleep(delay)
    return record, traj, {"practice": practice}
