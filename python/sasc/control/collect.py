"""Exploratory data collection for fitting Koopman models.

The explorer is a stabilising PD hover controller (Gymnasium's lander
heuristic, written in physical units) tracking a random set point that moves
every 1-3 s, with a random perturbation held for random durations (0.1-0.5 s):
none, Gaussian noise (sigma 0.5) added to the PD action, or a uniformly random
action. Perturbations are suspended while the lander is tilted past 0.5 rad,
so it explores the state space without wrecking itself every few steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from sasc.control.adapters import StateAdapter, adapter_for, box2d_engine

if TYPE_CHECKING:
    from sasc._sasc import KoopmanModel


@dataclass
class Trajectory:
    """One uninterrupted stretch of an episode.

    Attributes:
        states: (T+1, 6) physical states.
        actions: (T, 2) commanded actions.
        engines: (T, 2) engine commands actually applied.
    """

    states: np.ndarray
    actions: np.ndarray
    engines: np.ndarray

    def inputs(self, kind: str) -> np.ndarray:
        """The model inputs: ``"action"`` or ``"engine"``."""
        if kind == "action":
            return self.actions
        if kind == "engine":
            return self.engines
        raise ValueError(f"input: expected 'action' or 'engine', got {kind!r}")


def pd_hover(state: np.ndarray, target: tuple[float, float]) -> np.ndarray:
    """Gymnasium's lander heuristic in physical units, hovering at ``target``.

    Args:
        state: [x, y, theta, vx, vy, omega].
        target: (x_ref, y_ref) in metres.

    Returns:
        action (2,) in [-1, 1].
    """
    x, y, th, vx, vy, om = state
    xn, yn = (x - target[0]) / 10.0, (y - target[1]) / 6.667
    vxn, vyn, omn = vx * 0.2, vy * 0.1333, om * 0.4
    angle_targ = np.clip(0.5 * xn + 1.0 * vxn, -0.4, 0.4)
    angle_todo = (angle_targ - th) * 0.5 - omn
    hover_todo = -0.5 * yn - 0.5 * vyn
    return np.clip([hover_todo * 20.0 - 1.0, -angle_todo * 20.0], -1.0, 1.0)


def _target(rng: np.random.Generator, ctx: dict) -> tuple[float, float]:
    x0, x1, _, y1 = np.asarray(ctx["bounds"], dtype=float)
    g = float(ctx["ground_y"])
    lo, hi = g + 2.5, y1 - 4.0
    margin = min(3.0, 0.3 * (x1 - x0))
    return float(rng.uniform(x0 + margin, x1 - margin)), float(rng.uniform(lo, max(lo, hi)))


def collect(
    env: Any,
    n_transitions: int,
    *,
    seed: int = 0,
    state_adapter: StateAdapter | None = None,
    max_episode_steps: int = 600,
) -> list[Trajectory]:
    """Runs the explorer until ``n_transitions`` transitions are recorded.

    Args:
        env: a Gymnasium env with 2-D thrust actions (sasc envs, Box2D lander).
        n_transitions: number of (x, u, x') transitions to record (>= 1).
        seed: seeds the env resets and the explorer.
        state_adapter: ``(obs, info, env) -> (state, context)``; default picks
            the built-in one for ``env``.
        max_episode_steps: an episode is cut after this many steps.

    Returns:
        list of Trajectory (episodes, never joined).
    """
    if int(n_transitions) < 1:
        raise ValueError(f"n_transitions: expected >= 1, got {n_transitions}")
    adapter = state_adapter or adapter_for(env)
    rng = np.random.default_rng(seed)
    out: list[Trajectory] = []
    total, episode = 0, 0
    while total < n_transitions:
        obs, info = env.reset(seed=int(seed) * 100_003 + episode)
        episode += 1
        x, ctx = adapter(obs, info, env)
        states, actions, engines = [np.array(x)], [], []
        target, t_next = _target(rng, ctx), int(rng.integers(50, 150))
        mode, hold = 0, 0
        noise = np.zeros(2)
        for t in range(max_episode_steps):
            if t >= t_next:
                target, t_next = _target(rng, ctx), t + int(rng.integers(50, 150))
            if hold <= 0:
                mode = int(rng.choice(3, p=[0.3, 0.4, 0.3]))
                noise = rng.normal(0.0, 0.5, 2) if mode == 1 else rng.uniform(-1, 1, 2)
                hold = int(rng.integers(5, 26))
            hold -= 1
            a = pd_hover(x, target)
            if abs(x[2]) < 0.5:
                if mode == 1:
                    a = a + noise
                elif mode == 2:
                    a = noise
            a = np.clip(a, -1.0, 1.0)
            obs, _, terminated, truncated, info = env.step(a.astype(np.float32))
            eng = info.get("engine")
            engines.append(np.asarray(eng, dtype=float) if eng is not None else box2d_engine(a))
            actions.append(a)
            x, ctx = adapter(obs, info, env)
            states.append(np.array(x))
            total += 1
            if terminated or truncated or total >= n_transitions:
                break
        if actions:
            out.append(Trajectory(np.array(states), np.array(actions), np.array(engines)))
    return out


def fit(
    trajectories: list[Trajectory],
    *,
    dt: float,
    input: Literal["action", "engine"] = "engine",
    ridge: float = 1e-8,
) -> KoopmanModel:
    """Fits a paper-basis Koopman model on collected trajectories.

    Args:
        trajectories: from :func:`collect`.
        dt: sampling period (s).
        input: ``"action"`` or ``"engine"`` (the applied command; sharper).
        ridge: Tikhonov term on the normalised Gram matrix.

    Returns:
        sasc._sasc.KoopmanModel.
    """
    from sasc._sasc import Edmd

    e = Edmd(dt, basis="paper", input=input)
    for tr in trajectories:
        e.add_trajectory(tr.states, tr.inputs(input))
    return e.fit(ridge)
