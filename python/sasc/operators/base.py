"""The operator interface: anything that flies the lander from what a person sees.

A simulated participant, a person at a keyboard or gamepad, and a learnt policy all
implement :class:`Operator`. An operator sees the lander's physical state and the
task scene (obstacles, finish line, ground and world edges) — never the autonomy's
internals (``u_a``, ``mode``): :func:`visible_info` strips an env ``info`` dict down to
what is on the screen.

:class:`CoreOperator` is the one declared extension: the same operator offering the
per-step calls of the fused Rust-core loop (``sasc.operators.episode.fly_layout``)
in plain floats. The core loop flies any :class:`Operator`; it uses the extension
when the operator has it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from sasc import _sasc
from sasc.envs.lander import FPS
from sasc.errors import InvalidArgumentError

#: Simulation step of the lander envs (s).
DT = 1.0 / FPS

#: The info keys an operator may read: what a person sees on the screen.
VISIBLE_KEYS = (
    "time",
    "obstacles",
    "finish_x",
    "safety_context",
    "leg_contacts",
    "outcome",
    "layout",
)


@dataclass(frozen=True, slots=True)
class Transition:
    """One step an operator has flown, as it can perceive it.

    Attributes:
        state: Physical state before the step, ``(x, y, theta, vx, vy, omega)``.
        action: The command the lander actually received (``u``; under shared control
            this may differ from what the operator asked for).
        next_state: Physical state after the step.
        dt: Step length in seconds.
        airborne: Whether the lander was free of ground contact during the step.
    """

    state: tuple[float, ...]
    action: tuple[float, float]
    next_state: tuple[float, ...]
    dt: float = DT
    airborne: bool = True


@runtime_checkable
class Operator(Protocol):
    """What the trial loop needs from whoever holds the sticks."""

    def reset(self, episode_info: dict[str, Any]) -> None:
        """Start a trial; ``episode_info`` is the env's reset ``info`` (visible keys)."""

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """Return the stick command ``[main, side]`` in ``[-1, 1]`` for this step."""

    def observe(self, transition: Transition) -> None:
        """Learn from one flown step (called after every env step)."""

    def end_trial(self, outcome: str | None) -> None:
        """Finish a trial with its outcome (``None`` when the time ran out)."""

    def get_state(self) -> dict[str, Any]:
        """Return the JSON-able learning state (what carries over between trials)."""

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a learning state made by :meth:`get_state`."""


#: ``learn(s0, main, side, s1, dt, airborne)``: one flown step (the fields of a
#: :class:`Transition`, unpacked).
StepLearner = Callable[[Sequence[float], float, float, Sequence[float], float, bool], None]


@runtime_checkable
class CoreOperator(Operator, Protocol):
    """An :class:`Operator` with the fast forms of :meth:`~Operator.act` and
    :meth:`~Operator.observe` that the fused core loop calls every step.

    Each must be the same decision as the method it stands for (the study's
    trajectories do not depend on which form flew them):
    ``command(s, obstacles, t)`` is ``act(s, info)`` for an info holding those
    ``obstacles`` at time ``t``; ``step_learner()(*fields)`` is
    ``observe(Transition(*fields))``.
    """

    def command(self, state: Sequence[float], obstacles: Any, t: float) -> tuple[float, float]:
        """``act`` on plain floats: ``(main, side)`` for the state ``(x, y, theta, vx,
        vy, omega)``; ``obstacles`` (rows ``cx, cy, r, vx, vy``) is None on a step for
        which :meth:`next_decides` said False."""

    def next_decides(self) -> bool:
        """Whether the next :meth:`command` reads the scene (else the loop passes
        ``obstacles=None`` and skips fetching them)."""

    def step_learner(self) -> StepLearner:
        """The callable the loop feeds every flown step (``observe`` without building
        a :class:`Transition`); fetched once per episode, after ``reset``."""


def visible_info(info: dict[str, Any]) -> dict[str, Any]:
    """Keep only what a person at the screen can see from an env ``info`` dict.

    Args:
        info: The env (or shared-control wrapper) info dict.

    Returns:
        A new dict with the keys in :data:`VISIBLE_KEYS` that ``info`` has.
    """
    return {k: info[k] for k in VISIBLE_KEYS if k in info}


def engine_power(main: float, side: float) -> tuple[float, float]:
    """The engine powers Gymnasium's continuous lander applies for a stick command.

    Main fires only for ``main > 0``, at power ``(main + 1) / 2`` in ``[0.5, 1]``;
    the side engines fire only for ``|side| > 0.5``, at power ``|side|`` in ``[0.5, 1]``.

    Args:
        main: Main stick in ``[-1, 1]``.
        side: Side stick in ``[-1, 1]``.

    Returns:
        ``(main_power, signed_side_power)``: the core's rule
        (``sasc._sasc.action_to_engine``, the one the env applies).
    """
    return _sasc.action_to_engine(main, side)


def check_action(action: Any, name: str = "action") -> np.ndarray:
    """Validate a stick command and return it as a float64 array of shape (2,).

    Args:
        action: Anything array-like of two finite numbers in ``[-1, 1]``.
        name: Argument name for the error message.

    Returns:
        The command as ``np.ndarray`` of shape ``(2,)``.

    Raises:
        InvalidArgumentError: On a wrong shape, non-finite or out-of-range value.
    """
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (2,):
        raise InvalidArgumentError(f"{name} must have shape (2,), got {a.shape}")
    if not (math.isfinite(a[0]) and math.isfinite(a[1])):
        raise InvalidArgumentError(f"{name} must be finite, got {a.tolist()}")
    if abs(a[0]) > 1.0 or abs(a[1]) > 1.0:
        raise InvalidArgumentError(f"{name} must lie in [-1, 1], got {a.tolist()}")
    return a


__all__ = [
    "DT",
    "VISIBLE_KEYS",
    "CoreOperator",
    "Operator",
    "StepLearner",
    "Transition",
    "check_action",
    "engine_power",
    "visible_info",
]
