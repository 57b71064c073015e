"""Surrogate operators of the shared-autonomy literature, built on a competent pilot.

Reddy et al. 2018 (shared autonomy via deep RL), Schaff & Walter 2020 (residual policy
learning) and McMahan et al. 2024 (IDA) degrade a competent pilot to stand in for
people: *noisy* (a uniformly random action with probability p) and *laggy* (the
previous action again with probability p). Beside them: a delayed, noisy, bang-bang
pilot; uniformly random actions; an adversary that steers at the nearest obstacle or
the ground; a learnt policy (pi_il); and the autonomy alone (pi_sa-a).

Every class implements :class:`sasc.operators.base.Operator`. A *pilot* is anything
with ``act(state, info) -> (2,)``: :class:`sasc.envs.ScriptedPilot` in the sasc worlds,
:class:`GymHeuristicPilot` on Gymnasium's own lander. ``state`` is the physical state
``[x, y, theta, vx, vy, omega]`` and ``info`` the visible scene
(:func:`sasc.operators.base.visible_info` keys).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Protocol

import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.operators.base import DT, Transition, engine_power

#: The literature's degradation probabilities (Reddy et al. 2018; the issue's cells).
NOISY_P = 0.3
LAGGY_P = 0.8
#: Delayed bang-bang pilot: reaction delay (s) and stick noise (sd, stick units).
BANG_BANG_DELAY_S = 0.3
BANG_BANG_NOISE = 0.3
#: Adversary: speed (m/s) at which it drives the hull into its target.
ADVERSARY_SPEED = 5.0


class Pilot(Protocol):
    """A competent pilot: the command for a state and the visible scene."""

    def act(self, state: np.ndarray, info: dict[str, Any]) -> np.ndarray: ...


def _probability(p: float, name: str = "p") -> float:
    if not (isinstance(p, int | float) and 0.0 <= p <= 1.0):
        raise InvalidArgumentError(f"{name} must be a probability in [0, 1], got {p!r}")
    return float(p)


class _Stateless:
    """The Operator methods of an operator that does not learn between trials."""

    def reset(self, episode_info: dict[str, Any]) -> None:
        """Start a trial."""

    def observe(self, transition: Transition) -> None:
        """Surrogates do not learn."""

    def end_trial(self, outcome: str | None) -> None:
        """Nothing to record."""

    def get_state(self) -> dict[str, Any]:
        """No learning state."""
        return {}

    def set_state(self, state: dict[str, Any]) -> None:
        """No learning state."""


class PilotOperator(_Stateless):
    """The competent pilot itself as an operator.

    Args:
        pilot: The pilot.
    """

    def __init__(self, pilot: Pilot) -> None:
        if not callable(getattr(pilot, "act", None)):
            raise InvalidArgumentError("pilot must have act(state, info) -> (2,)")
        self.pilot = pilot

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The pilot's command, clipped to [-1, 1]."""
        return np.clip(np.asarray(self.pilot.act(obs, info), dtype=float), -1.0, 1.0)


class NoisyOperator(PilotOperator):
    """With probability ``p`` a uniformly random action, else the pilot's.

    Args:
        pilot: The competent pilot.
        p: Probability of a random action per step (default 0.3).
        seed: Seed of the operator's random draws.
    """

    def __init__(self, pilot: Pilot, p: float = NOISY_P, seed: int = 0) -> None:
        super().__init__(pilot)
        self.p = _probability(p)
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        if self.rng.random() < self.p:
            return self.rng.uniform(-1.0, 1.0, 2)
        return super().act(obs, info)


class LaggyOperator(PilotOperator):
    """With probability ``p`` the previous action again, else the pilot's.

    Args:
        pilot: The competent pilot.
        p: Probability of repeating the previous action per step (default 0.8).
        seed: Seed of the operator's random draws.
    """

    def __init__(self, pilot: Pilot, p: float = LAGGY_P, seed: int = 0) -> None:
        super().__init__(pilot)
        self.p = _probability(p)
        self.rng = np.random.default_rng(seed)
        self._last: np.ndarray | None = None

    def reset(self, episode_info: dict[str, Any]) -> None:
        self._last = None

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        if self._last is None or self.rng.random() >= self.p:
            self._last = super().act(obs, info)
        return self._last.copy()


class BangBangOperator(PilotOperator):
    """The pilot seeing the state ``delay_s`` late, with stick noise, on/off only.

    Main is full (1) or off (-1); side is full left, off or full right.

    Args:
        pilot: The competent pilot.
        delay_s: Reaction delay (s, default 0.3).
        noise: Gaussian stick noise added before the on/off cut (sd, default 0.3).
        seed: Seed of the noise.
    """

    def __init__(
        self,
        pilot: Pilot,
        delay_s: float = BANG_BANG_DELAY_S,
        noise: float = BANG_BANG_NOISE,
        seed: int = 0,
    ) -> None:
        super().__init__(pilot)
        if not (math.isfinite(delay_s) and delay_s >= 0.0):
            raise InvalidArgumentError(f"delay_s must be finite and >= 0, got {delay_s!r}")
        if not (math.isfinite(noise) and noise >= 0.0):
            raise InvalidArgumentError(f"noise must be finite and >= 0, got {noise!r}")
        self.noise = float(noise)
        self.rng = np.random.default_rng(seed)
        self._buf: deque[np.ndarray] = deque(maxlen=int(round(delay_s / DT)) + 1)

    def reset(self, episode_info: dict[str, Any]) -> None:
        self._buf.clear()

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        self._buf.append(np.asarray(obs, dtype=float).copy())
        a = super().act(self._buf[0], info) + self.rng.normal(0.0, self.noise, 2)
        # Full side thrust where the env's rule would fire a side engine at all.
        side = math.copysign(1.0, a[1]) if engine_power(0.0, float(a[1]))[1] != 0.0 else 0.0
        return np.array([1.0 if a[0] > 0.0 else -1.0, side])


class RandomOperator(_Stateless):
    """Uniformly random actions in [-1, 1]^2.

    Args:
        seed: Seed of the draws.
    """

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, 2)


class AdversarialOperator(_Stateless):
    """Steers the hull at the nearest obstacle's centre, or straight at the ground.

    A PD pilot whose target velocity points at the target at ``speed`` m/s: it tilts
    towards it and fires the main engine only to climb towards a target above.

    Args:
        speed: Approach speed (m/s, default 5).
    """

    def __init__(self, speed: float = ADVERSARY_SPEED) -> None:
        if not (math.isfinite(speed) and speed > 0.0):
            raise InvalidArgumentError(f"speed must be finite and > 0, got {speed!r}")
        self.speed = float(speed)

    def target(self, state: np.ndarray, info: dict[str, Any]) -> tuple[float, float]:
        """The nearest obstacle's centre, else the ground below the hull."""
        x, y = float(state[0]), float(state[1])
        obstacles = np.asarray(info.get("obstacles", np.zeros((0, 5))), dtype=float).reshape(-1, 5)
        if obstacles.shape[0]:
            gaps = np.hypot(obstacles[:, 0] - x, obstacles[:, 1] - y) - obstacles[:, 2]
            o = obstacles[int(np.argmin(gaps))]
            return float(o[0]), float(o[1])
        ground = float((info.get("safety_context") or {}).get("ground_y", 0.0))
        return x, ground - 1.0

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        x, y, th, vx, vy, om = (float(v) for v in obs[:6])
        tx, ty = self.target(obs, info)
        dist = max(math.hypot(tx - x, ty - y), 1e-6)
        vdx, vdy = self.speed * (tx - x) / dist, self.speed * (ty - y) / dist
        # Tilt towards the horizontal velocity error (theta < 0 pushes +x), then
        # the attitude loop of the scripted pilot (side > 0 turns clockwise).
        th_t = float(np.clip(-0.15 * (vdx - vx), -0.5, 0.5))
        side = float(np.clip(6.0 * (th - th_t) + 2.5 * om, -1.0, 1.0))
        main = 1.0 if 10.0 + 2.0 * (vdy - vy) > 8.0 else -1.0
        return np.array([main, side])


class PolicyOperator(_Stateless):
    """A learnt policy (pi_il) as the operator: ``policy.act(state) -> (2,)``.

    Args:
        policy: e.g. ``sasc.imitation.policy.ILPolicy.load(path)`` or a
            ``sasc._sasc.MlpPolicy``.
    """

    def __init__(self, policy: Any) -> None:
        if not callable(getattr(policy, "act", None)):
            raise InvalidArgumentError("policy must have act(state) -> (2,)")
        self.policy = policy

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        a = np.asarray(self.policy.act(np.asarray(obs, dtype=np.float64)[:6]), dtype=float)
        return np.clip(a, -1.0, 1.0)


class AutonomyOperator(_Stateless):
    """The safety autonomy alone (pi_sa-a): the operator's stick is ``u_a``.

    Args:
        controller: A ``sasc._sasc.SafetyController`` (``autonomy(state, context)``).
    """

    def __init__(self, controller: Any) -> None:
        if not callable(getattr(controller, "autonomy", None)):
            raise InvalidArgumentError("controller must have autonomy(state, context)")
        self.controller = controller

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        ctx = info.get("safety_context")
        if ctx is None:
            raise InvalidArgumentError("info must hold 'safety_context' for the autonomy")
        return np.asarray(self.controller.autonomy(np.asarray(obs, dtype=float), ctx))


class GymHeuristicPilot:
    """Gymnasium's own ``heuristic`` lander pilot, for ``LunarLanderContinuous-v3``.

    It reads Gymnasium's 8-D observation, which the benchmark passes as
    ``info["raw_obs"]``.

    Args:
        env: The (wrapped) Gymnasium lander.
    """

    def __init__(self, env: Any) -> None:
        from gymnasium.envs.box2d.lunar_lander import heuristic

        self._heuristic = heuristic
        self.env = env

    def act(self, state: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        raw = info.get("raw_obs")
        if raw is None:
            raise InvalidArgumentError("info must hold 'raw_obs' (Gymnasium's observation)")
        return np.asarray(self._heuristic(self.env.unwrapped, raw), dtype=float)


__all__ = [
    "AdversarialOperator",
    "AutonomyOperator",
    "BangBangOperator",
    "GymHeuristicPilot",
    "LaggyOperator",
    "NoisyOperator",
    "Pilot",
    "PilotOperator",
    "PolicyOperator",
    "RandomOperator",
]
