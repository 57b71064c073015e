"""``SharedControlVector``: safety-aware shared control of a whole
:class:`sasc.envs.LanderVectorEnv`, one Rust ``decide_batch`` call per step."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper

from sasc._sasc import KoopmanModel, SafetyController
from sasc.control.models import default_model
from sasc.envs.vector import LanderVectorEnv

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from sasc.control.options import ControllerOptions

#: Per-step info keys the wrapper adds (arrays with one row per env).
SHARED_INFO_KEYS = ("u_h", "u_a", "u", "mode")


class SharedControlVector(VectorWrapper):
    """Takes the operators' actions ``(num_envs, 2)`` in ``step`` and applies
    the shared actions (SAC + Sa-MDA) decided for all envs in one Rust call
    (GIL released) on the envs' exact float64 states and safety contexts.

    ``info`` gains ``"u_h"``, ``"u_a"``, ``"u"`` (float64 ``(num_envs, 2)``)
    and ``"mode"`` (int8 ``(num_envs,)``: 0 accepted, 1 blocked, 2 replaced),
    each with its all-true ``_key`` mask. Other vector wrappers may sit
    between it and the :class:`LanderVectorEnv` (the states are read from the
    Rust batch, not from the observations).

    Args:
        env: a :class:`LanderVectorEnv`, possibly wrapped.
        model: the Koopman model; default: :func:`default_model` of the layout.
        **config: SafetyController options (:class:`sasc.control.options.ControllerOptions`).
    """

    def __init__(
        self, env: VectorEnv, model: KoopmanModel | None = None, **config: Unpack[ControllerOptions]
    ) -> None:
        super().__init__(env)
        base = env.unwrapped
        if not isinstance(base, LanderVectorEnv):
            raise TypeError(
                "env: expected a sasc LanderVectorEnv (possibly wrapped), "
                f"got {type(base).__name__}"
            )
        if model is not None and not isinstance(model, KoopmanModel):
            raise TypeError(f"model: expected a KoopmanModel or None, got {type(model).__name__}")
        self.base = base
        self.model = model if model is not None else default_model(base.layout.name)
        self.controller = SafetyController(self.model, **config)

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env with the shared actions decided from ``actions`` (= u_h)."""
        n = self.num_envs
        u_h = np.asarray(actions, dtype=np.float64)
        if u_h.shape != (n, 2) or not np.all(np.isfinite(u_h)):
            raise ValueError(f"actions: expected {n} x 2 finite numbers, got shape {u_h.shape}")
        batch = self.base.batch
        d = self.controller.decide_batch(batch.states(), batch.safety_contexts(), u_h)
        obs, rewards, terminated, truncated, info = self.env.step(d["u"].astype(np.float32))
        info = dict(info)
        every = np.ones(n, dtype=bool)
        for key, value in (("u_h", u_h), ("u_a", d["u_a"]), ("u", d["u"]), ("mode", d["mode"])):
            info[key] = value
            info[f"_{key}"] = every
        return obs, rewards, terminated, truncated, info
