"""A person at the controls: keyboard or gamepad, through pygame.

Keyboard (the key map lives in :data:`sasc.human.devices.KEY_BINDINGS`): Up/W fires
the main engine; Left/A and Right/D fire the side engines (Right spins the lander
clockwise, i.e. leans it to the right); Escape aborts. Gamepad, as in the paper's PS3
setup: the stick under the dominant hand fires the main engine (push it forward), the
other stick's horizontal axis fires the side engines; which axis is which comes from an
:class:`~sasc.human.devices.AxisMap` (``sasc fly --calibrate`` writes one).

The mappings are pure functions of the input state, so they are tested with synthetic
pygame events. A whole trial with screens, real time and storage is
:mod:`sasc.human.flight`; a study session :mod:`sasc.human.session`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.human.devices import (
    AXIS_RAW_MAX,
    DEVICES,
    HANDS,
    AxisMap,
    Gamepad,
    axis_value,
    key_codes,
    open_gamepad,
)
from sasc.operators.base import Transition

#: Why a trial was aborted, by input (the event log stores the reason).
ABORT_KEY = "escape key"
ABORT_WINDOW = "window closed"
ABORT_BUTTON = "gamepad abort button"
ABORT_UNPLUGGED = "gamepad unplugged"


def keys_to_action(pressed: Mapping[str, bool]) -> tuple[float, float]:
    """Stick command from the held keys.

    Args:
        pressed: Which logical keys are held: ``"up"``, ``"left"``, ``"right"``.

    Returns:
        ``(main, side)``: main +1 while up is held (else -1, engine off); side +1 for
        right, -1 for left, 0 for neither or both.
    """
    main = 1.0 if pressed.get("up") else -1.0
    side = (1.0 if pressed.get("right") else 0.0) - (1.0 if pressed.get("left") else 0.0)
    return main, side


def axes_to_action(
    axes: Mapping[int, float],
    dominant: str = "right",
    deadzone: float = 0.08,
    axis_map: AxisMap | None = None,
) -> tuple[float, float]:
    """Stick command from gamepad axes.

    Args:
        axes: Axis index -> value in ``[-1, 1]``.
        dominant: Which hand is dominant, ``"right"`` or ``"left"`` (used when no
            ``axis_map`` is given): that stick's forward push is the main engine, the
            other stick's sideways push the side engines, in SDL's standard numbering.
        deadzone: Axis magnitude treated as centred (used with ``dominant``).
        axis_map: Explicit axis map (overrides ``dominant`` and ``deadzone``).

    Returns:
        ``(main, side)`` in ``[-1, 1]``; a centred main stick is -1 (engine off).
    """
    if axis_map is None:
        m = AxisMap.for_hand(dominant)
        axis_map = AxisMap(m.main_axis, m.main_sign, m.side_axis, m.side_sign, deadzone=deadzone)
    fwd = axis_value(axis_map, dict(axes), "main")
    lat = axis_value(axis_map, dict(axes), "side")
    # Forward push 0..1 sweeps the throttle over its whole range; pulling back is off.
    main = 2.0 * fwd - 1.0 if fwd > 0.0 else -1.0
    return main, lat


class HumanOperator:
    """A person flying through pygame input (implements the Operator interface).

    Args:
        device: ``"keyboard"`` or ``"gamepad"``.
        dominant: Dominant hand for the default gamepad mapping.
        axis_map: Gamepad axis map (default: :meth:`AxisMap.for_hand` of ``dominant``).

    Attributes:
        abort_reason: ``None`` while flying; the reason (e.g. ``"escape key"``) once
            the person or the device ended the trial.
    """

    def __init__(
        self, device: str = "keyboard", dominant: str = "right", axis_map: AxisMap | None = None
    ) -> None:
        if device not in DEVICES:
            raise InvalidArgumentError(f"device must be 'keyboard' or 'gamepad', got {device!r}")
        if dominant not in HANDS:
            raise InvalidArgumentError(f"dominant must be 'right' or 'left', got {dominant!r}")
        self.device = device
        self.dominant = dominant
        self.axis_map = axis_map if axis_map is not None else AxisMap.for_hand(dominant)
        self.keys: dict[str, bool] = {"up": False, "left": False, "right": False}
        self.axes: dict[int, float] = {}
        self.abort_reason: str | None = None
        self.gamepad: Gamepad | None = None
        self._codes: dict[int, str] | None = None

    @property
    def quit(self) -> bool:
        """Whether the trial was aborted (see :attr:`abort_reason`)."""
        return self.abort_reason is not None

    def _abort(self, reason: str) -> None:
        if self.abort_reason is None:
            self.abort_reason = reason

    def handle_event(self, event: Any) -> None:
        """Update the input state from one pygame event."""
        import pygame

        if self._codes is None:
            self._codes = key_codes()
        t = event.type
        if t == pygame.QUIT:
            self._abort(ABORT_WINDOW)
        elif t in (pygame.KEYDOWN, pygame.KEYUP):
            name = self._codes.get(event.key)
            if name == "abort":
                if t == pygame.KEYDOWN:
                    self._abort(ABORT_KEY)
            elif name is not None:
                self.keys[name] = t == pygame.KEYDOWN
        elif self.device == "gamepad":
            self._handle_pad_event(event)

    def _handle_pad_event(self, event: Any) -> None:
        import pygame

        t, pad = event.type, self.gamepad
        mine = pad is None or getattr(event, "instance_id", pad.instance_id) == pad.instance_id
        if not mine:
            return
        # SDL reports an opened game controller twice (controller and joystick events,
        # numbered differently): read only the events of the backend in use.
        controller = self.axis_map.backend == "controller"
        if controller and t == pygame.CONTROLLERAXISMOTION:
            self.axes[int(event.axis)] = max(-1.0, float(event.value) / AXIS_RAW_MAX)
        elif not controller and t == pygame.JOYAXISMOTION:
            self.axes[int(event.axis)] = float(event.value)
        elif (controller and t == pygame.CONTROLLERBUTTONDOWN) or (
            not controller and t == pygame.JOYBUTTONDOWN
        ):
            if int(event.button) == self.axis_map.abort_button:
                self._abort(ABORT_BUTTON)
        elif t in (pygame.CONTROLLERDEVICEREMOVED, pygame.JOYDEVICEREMOVED) and pad is not None:
            self._abort(ABORT_UNPLUGGED)

    def command(self) -> np.ndarray:
        """The current stick command."""
        if self.device == "keyboard":
            return np.array(keys_to_action(self.keys))
        return np.array(axes_to_action(self.axes, axis_map=self.axis_map))

    def open_device(self) -> None:
        """Open the gamepad (if used); the axis map's backend follows what SDL offers."""
        if self.device == "gamepad" and self.gamepad is None:
            self.gamepad = open_gamepad(0, self.axis_map.backend)
            if self.gamepad.backend != self.axis_map.backend:
                m = self.axis_map
                self.axis_map = AxisMap(**{**m.to_dict(), "backend": self.gamepad.backend})

    def describe_device(self) -> dict[str, Any]:
        """What the event log stores about the input device."""
        if self.gamepad is not None:
            return {**self.gamepad.describe(), "axis_map": self.axis_map.to_dict()}
        return {"kind": self.device}

    # Operator interface
    def reset(self, episode_info: dict[str, Any]) -> None:
        """Open the gamepad (if used), read its sticks, clear keys and the abort flag."""
        self.open_device()
        self.keys = dict.fromkeys(self.keys, False)
        self.axes = self.gamepad.read_axes() if self.gamepad is not None else {}
        self.abort_reason = None

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """Read pending pygame events and return the command."""
        import pygame

        for event in pygame.event.get():
            self.handle_event(event)
        return self.command()

    def observe(self, transition: Transition) -> None:
        """A person learns by themselves; nothing to record."""

    def end_trial(self, outcome: str | None) -> None:
        """Nothing to do."""

    def get_state(self) -> dict[str, Any]:
        """A person's learning state is not observable: empty."""
        return {}

    def set_state(self, state: dict[str, Any]) -> None:
        """Nothing to restore."""


__all__ = [
    "ABORT_BUTTON",
    "ABORT_KEY",
    "ABORT_UNPLUGGED",
    "ABORT_WINDOW",
    "HumanOperator",
    "axes_to_action",
    "keys_to_action",
]
