"""pi_il behind the operator interface, so a learnt policy flies every loop an operator
flies (the study's core loop, any Gymnasium env)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


def _no_learning(*transition: Any) -> None:
    """Ignores a flown step."""


class ILOperator:
    """A learnt policy behind the operator interface (a
    ``sasc.operators.base.CoreOperator``: it flies the study's core loop and any env).

    It reads only the observation (the 6-D state) and does not learn online.

    Args:
        policy: anything with ``act(state) -> (2,)``: a Rust
            ``sasc._sasc.MlpPolicy`` (fast) or an :class:`~sasc.imitation.policy.ILPolicy`.
    """

    def __init__(self, policy: Any) -> None:
        self.policy = policy

    def reset(self, episode_info: dict[str, Any]) -> None:
        """Nothing to reset: pi_il is a function of the state."""

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """pi_il(state) as the stick command."""
        return np.asarray(self.policy.act(np.asarray(obs, dtype=np.float64)[:6]), dtype=float)

    def command(self, state: Sequence[float], obstacles: Any, t: float) -> tuple[float, float]:
        """pi_il(state) on plain floats (the core loop's form of :meth:`act`)."""
        a = self.policy.act(state)
        return float(a[0]), float(a[1])

    def next_decides(self) -> bool:
        """pi_il acts on every step."""
        return True

    def observe(self, transition: Any) -> None:
        """pi_il does not learn while flying."""

    def step_learner(self) -> Callable[..., None]:
        """pi_il does not learn while flying: a no-op."""
        return _no_learning

    def end_trial(self, outcome: str | None) -> None:
        """Nothing to record."""

    def get_state(self) -> dict[str, Any]:
        return {}

    def set_state(self, state: dict[str, Any]) -> None:
        """pi_il has no learning state."""


__all__ = ["ILOperator"]
