"""The episode loops: one operator flies one episode and its trajectory is recorded.

Two loops, one per kind of world, both over the same :class:`~sasc.operators.base.Operator`:

* :func:`fly_layout` (the study's and pi_il's evaluation loop) drives the Rust core
  (``sasc._sasc.LanderCore``) directly: one crossing into Rust per step
  (``LanderCore.step_record`` decides under shared control, steps and records, in
  Rust's ``rollout::Recorder``), without Gymnasium's wrapper stack and its per-step
  dicts. It calls the operator's :class:`~sasc.operators.base.CoreOperator` methods
  when it has them, else its plain ``act``/``observe``;
* :func:`fly` flies any Gymnasium env with the sasc info contract (a wrapped env, a
  custom layout, another world), recording in Python (:class:`TrajectoryRecorder`:
  Rust's recorder only sees a core).

Both reset the core from the same seed derivation as ``LanderEnv.reset(seed=...)``, so
a trial is the same flight through either loop.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

from sasc.envs.reward import DEFAULT_WEIGHTS, RewardWeights, episode_ends, trajectory_rewards
from sasc.errors import InvalidArgumentError
from sasc.operators.base import (
    DT,
    CoreOperator,
    Operator,
    StepLearner,
    Transition,
    visible_info,
)
from sasc.study.trajectory import MODE_CODES

_NO_OBSTACLES = np.zeros((0, 5))


def check_time_limit(limit: Any, what: str = "max_time_s") -> float:
    """An episode's time limit (s) as a float: finite seconds > 0.

    The one home of the rule for every command and function that takes a limit
    (``max_time_s``, ``--time-limit``, ``--max-time``).

    Raises:
        InvalidArgumentError: ``limit`` is not a real number (a bool is not), not
            finite, or not > 0; the message names ``what``.
    """
    number = isinstance(limit, (int, float, np.integer, np.floating))
    if isinstance(limit, bool) or not (number and math.isfinite(limit) and limit > 0):
        raise InvalidArgumentError(f"{what}: expected finite seconds > 0, got {limit!r}")
    return float(limit)


def max_steps(max_time_s: float) -> int:
    """Steps of an episode with time limit ``max_time_s`` (at least one)."""
    limit = check_time_limit(max_time_s)
    return max(1, int(math.ceil(limit / DT - 1e-9)))


def core_seed(seed: int) -> int:
    """The Rust core's episode seed for a Gymnasium reset seed (as ``LanderEnv.reset``)."""
    rng, _ = seeding.np_random(int(seed))
    return int(rng.integers(0, 2**63 - 1))


class TrajectoryRecorder:
    """The trajectory arrays of one episode of a Gymnasium env (CONTRACTS.md) plus the
    env's per-step clearance, from what ``reset`` and ``step`` return.

    Args:
        max_steps: Most steps the episode may have.
        obs: The reset observation (the physical state).
        info: The reset info (``obstacles``, ``clearance``).
    """

    def __init__(self, max_steps: int, obs: Any, info: Mapping[str, Any]) -> None:
        self.n = 0
        self.states = np.empty((max_steps + 1, 6))
        self.t = np.empty(max_steps + 1)
        self.u_h = np.empty((max_steps, 2))
        self.u_a = np.full((max_steps, 2), np.nan)
        self.u = np.empty((max_steps, 2))
        self.mode = np.zeros(max_steps, dtype=np.int8)
        self.rewards = np.empty(max_steps)
        self.clear = np.empty(max_steps + 1)
        self.obstacles = [_obstacles(info)]
        self.states[0] = np.asarray(obs, dtype=float)
        self.t[0] = 0.0
        self.clear[0] = float(info.get("clearance", math.inf))

    def add(self, a: Any, obs: Any, reward: float, info: Mapping[str, Any]) -> str:
        """Record one step: the operator's command ``a`` and the env's reply. Returns
        the step's allocator mode (``"accepted"`` without shared control)."""
        k = self.n
        self.n = k + 1
        self.rewards[k] = float(reward)
        self.u_h[k] = a
        mode = str(info.get("mode", "accepted"))
        applied = info.get("u")
        if applied is not None:
            self.u[k] = applied
            if info.get("u_a") is not None:
                self.u_a[k] = info["u_a"]
            self.mode[k] = MODE_CODES[mode]
        else:
            self.u[k] = np.clip(a, -1.0, 1.0)
        self.states[k + 1] = obs
        self.t[k + 1] = float(info.get("time", (k + 1) * DT))
        self.clear[k + 1] = float(info.get("clearance", math.inf))
        self.obstacles.append(_obstacles(info))
        return mode

    def finish(self, outcome: str | None) -> dict[str, np.ndarray]:
        """The arrays (obstacles NaN-padded to the most seen at once), with
        ``terminations``/``truncations`` for ``outcome`` (None: no env outcome)."""
        n = self.n
        kmax = max(o.shape[0] for o in self.obstacles[: n + 1])
        obs = np.full((n + 1, kmax, 5), np.nan)
        if kmax:
            for i, o in enumerate(self.obstacles[: n + 1]):
                if o.shape[0]:
                    obs[i, : o.shape[0]] = o
        return {
            "t": self.t[: n + 1].copy(),
            "states": self.states[: n + 1].copy(),
            "u_h": self.u_h[:n].copy(),
            "u_a": self.u_a[:n].copy(),
            "u": self.u[:n].copy(),
            "mode": self.mode[:n].copy(),
            "obstacles": obs,
            "rewards": self.rewards[:n].copy(),
            **episode_ends(n, outcome),
            "clearance": self.clear[: n + 1].copy(),
        }


def _obstacles(info: Mapping[str, Any]) -> np.ndarray:
    return np.asarray(info.get("obstacles", _NO_OBSTACLES), dtype=float).reshape(-1, 5)


def scene_info(core: Any, layout: Mapping[str, Any], obstacles: Any) -> dict[str, Any]:
    """What a person sees at the start of a core episode (the visible keys of the env's
    reset info)."""
    return {
        "time": 0.0,
        "obstacles": obstacles,
        "finish_x": float(layout["finish_x"]),
        "safety_context": {
            "ground_y": float(layout["ground_y"]),
            "bounds": np.asarray(layout["bounds"], dtype=float),
            "obstacles": obstacles,
        },
        "leg_contacts": tuple(core.leg_contacts),
        "outcome": None,
        "layout": layout.get("name"),
    }


class _PlainCore:
    """A plain :class:`Operator` in :class:`CoreOperator` form (the scene every step)."""

    def __init__(self, operator: Operator, scene: dict[str, Any]) -> None:
        self.operator = operator
        self.info = scene

    def command(self, s: Sequence[float], obstacles: Any, t: float) -> tuple[float, float]:
        info = {**self.info, "time": t, "obstacles": np.asarray(obstacles, dtype=float)}
        a = self.operator.act(np.asarray(s, dtype=float), info)
        return float(a[0]), float(a[1])

    def next_decides(self) -> bool:
        return True

    def step_learner(self) -> StepLearner:
        return self._observe

    def _observe(self, *step: Any) -> None:  # a StepLearner
        s0, main, side, s1, dt, airborne = step
        self.operator.observe(Transition(tuple(s0), (main, side), tuple(s1), dt, airborne))


def fly_layout(
    core: Any,
    operator: Operator,
    seed: int,
    max_time_s: float,
    controller: Any | None = None,
    reward_weights: RewardWeights = DEFAULT_WEIGHTS,
) -> tuple[str | None, dict[str, np.ndarray]]:
    """Fly one episode on a Rust lander core, optionally under shared control.

    One crossing into Rust per step: ``core.step_record`` decides (shared
    paradigm), steps and records the trajectory in Rust; ``core.record_finish``
    hands the arrays back.

    Args:
        core: A ``sasc._sasc.LanderCore`` (reused across trials; reset here).
        operator: Who flies; its :class:`CoreOperator` methods are used if it has them.
        seed: Episode seed (the same flight as ``LanderEnv.reset(seed=seed)``).
        max_time_s: Time limit (s).
        controller: A ``sasc._sasc.SafetyController`` for the shared paradigm, None
            for user-only. Each step it decides on the state and scene before the
            step, exactly as ``sasc.control.SharedControl`` does.
        reward_weights: The reward weights ``core`` was built with (its env config's
            ``reward`` section; the core does not report them). Default: the env's.

    Returns:
        ``(outcome, trajectory)``: outcome is None when the time ran out; trajectory
        holds ``t, states, u_h, u_a, u, mode, obstacles, rewards, terminations,
        truncations`` plus ``clearance`` (T+1,), the env's per-step hull-to-obstacle
        clearance (inf without obstacles).
    """
    n_max = max_steps(max_time_s)
    layout = json.loads(core.layout_json)
    core.reset(core_seed(seed))
    st = core.state
    scene0 = scene_info(core, layout, core.obstacles())
    operator.reset(scene0)
    pilot = operator if isinstance(operator, CoreOperator) else _PlainCore(operator, scene0)
    core.record_start(n_max)
    command, learn = pilot.command, pilot.step_learner()
    decides, step, scene = pilot.next_decides, core.step_record, core.obstacle_list
    s = tuple(st.tolist())
    t = 0.0
    outcome = None
    for _ in range(n_max):
        # The obstacles are only read on the operator's control ticks.
        m, sd = command(s, scene() if decides() else None, t)
        s1, t, outcome, airborne, a0, a1 = step(m, sd, controller)
        learn(s, a0, a1, s1, DT, airborne)
        s = s1
        if outcome is not None:
            break
    operator.end_trial(outcome)
    traj = core.record_finish()
    # step_record does not hand back the env's rewards: the same rule, in Python,
    # from the recorded states (bit-identical to the core's own).
    clearance = traj.pop("clearance")
    traj["rewards"] = trajectory_rewards(
        traj["states"], traj["u"], outcome, core.layout_json, reward_weights
    )
    traj.update(episode_ends(len(traj["u"]), outcome))
    traj["clearance"] = clearance
    return outcome, traj


def fly(
    env: gym.Env,
    operator: Operator,
    seed: int,
    max_time_s: float,
    on_step: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[str | None, dict[str, np.ndarray]]:
    """Fly one episode of a Gymnasium env with ``operator`` and record its trajectory.

    Args:
        env: A sasc lander env (any layout), optionally wrapped by ``SharedControl``.
        operator: Who flies.
        seed: Episode seed.
        max_time_s: Time limit (s); the episode also ends on the env's own truncation.
        on_step: Called with each step's info (e.g. to render).

    Returns:
        As :func:`fly_layout`.
    """
    obs, info = env.reset(seed=int(seed))
    operator.reset(visible_info(info))
    rec = TrajectoryRecorder(max_steps(max_time_s), obs, info)
    s = tuple(float(v) for v in obs)
    outcome = None
    for k in range(rec.u.shape[0]):
        a = operator.act(obs, visible_info(info))
        obs, reward, terminated, truncated, info = env.step(a)
        rec.add(a, obs, float(reward), info)
        s1 = tuple(float(v) for v in obs)
        legs = info.get("leg_contacts", (False, False))
        operator.observe(
            Transition(s, (float(rec.u[k, 0]), float(rec.u[k, 1])), s1, DT, not any(legs))
        )
        s = s1
        if on_step is not None:
            on_step(info)
        if terminated or truncated:
            outcome = info.get("outcome")
            break
    operator.end_trial(outcome)
    return outcome, rec.finish(outcome)


__all__ = [
    "MODE_CODES",
    "TrajectoryRecorder",
    "check_time_limit",
    "core_seed",
    "fly",
    "fly_layout",
    "max_steps",
    "scene_info",
]
