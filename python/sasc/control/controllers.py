"""Controller objects: the safety autonomy alone (pi_sa-a) and shared control
(pi_sa-sc), each with ``act``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from sasc._sasc import KoopmanModel, SafetyController

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from sasc.control.options import ControllerOptions


def _context(info: dict) -> dict:
    ctx = info.get("safety_context") if isinstance(info, dict) else None
    if ctx is None:
        raise ValueError(
            "info: expected a dict with 'safety_context' (ground_y, bounds, obstacles), "
            "or pass the context itself"
        )
    return ctx


class SafetyAutonomy:
    """pi_sa-a: SAC on a Koopman model with the safety-only cost. Run alone it
    hovers (the cost holds no task information).

    Args:
        model: a fitted KoopmanModel.
        **config: SafetyController options (:class:`sasc.control.options.ControllerOptions`).

    Example:
        >>> from sasc.control import SafetyAutonomy, default_model
        >>> pi = SafetyAutonomy(default_model("box2d"))
        >>> ctx = {"ground_y": 3.3, "bounds": [0, 20, 0, 21.3], "obstacles": []}
        >>> u = pi.act([10, 10, 0, 0, 0, 0], {"safety_context": ctx})
        >>> u.shape
        (2,)
    """

    def __init__(self, model: KoopmanModel, **config: Unpack[ControllerOptions]) -> None:
        if not isinstance(model, KoopmanModel):
            raise TypeError(f"model: expected a KoopmanModel, got {type(model).__name__}")
        self.controller = SafetyController(model, **config)

    def act(self, state: Any, info: dict) -> np.ndarray:
        """The autonomy's action.

        Args:
            state: physical state (6,).
            info: env info with ``"safety_context"``.

        Returns:
            u_a (2,).
        """
        return self.controller.autonomy(np.asarray(state, dtype=float), _context(info))


class SharedPolicy:
    """pi_sa-sc: the operator's input filtered by Sa-MDA against the autonomy.

    Args:
        model: a fitted KoopmanModel.
        **config: SafetyController options (:class:`sasc.control.options.ControllerOptions`).
    """

    def __init__(self, model: KoopmanModel, **config: Unpack[ControllerOptions]) -> None:
        if not isinstance(model, KoopmanModel):
            raise TypeError(f"model: expected a KoopmanModel, got {type(model).__name__}")
        self.controller = SafetyController(model, **config)
        self.last: dict | None = None

    def act(self, state: Any, info: dict, u_h: Any) -> np.ndarray:
        """The applied action; the full decision is kept in ``self.last``.

        Args:
            state: physical state (6,).
            info: env info with ``"safety_context"``.
            u_h: operator action (2,).

        Returns:
            u (2,).
        """
        self.last = self.controller.decide(
            np.asarray(state, dtype=float), _context(info), np.asarray(u_h, dtype=float)
        )
        return self.last["u"]
