"""A person at the controls: keyboard or gamepad, through pygame.

Keyboard: Up/W fires the main engine; Left/A and Right/D fire the side engines
(Right spins the lander clockwise, i.e. leans it to the right). Gamepad, as in the
paper's PS3 setup: the stick under the dominant hand fires the main engine (push it
forward), the other stick's horizontal axis fires the side engines.

The mappings are pure functions of the input state, so they are tested with synthetic
pygame events; :func:`fly` opens a window and lets a person fly one env.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.operators.base import Transition

# SDL's usual axis numbering: left stick (0 x, 1 y), right stick (2 x, 3 y). Pushing a
# stick forward gives a negative y.
_AXES = {"left": (0, 1), "right": (2, 3)}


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
    axes: Mapping[int, float], dominant: str = "right", deadzone: float = 0.08
) -> tuple[float, float]:
    """Stick command from gamepad axes.

    Args:
        axes: Axis index -> value in ``[-1, 1]``.
        dominant: Which hand is dominant, ``"right"`` or ``"left"``: that stick's
            forward push is the main engine, the other stick's sideways push the side
            engines.
        deadzone: Axis magnitude treated as centred.

    Returns:
        ``(main, side)`` in ``[-1, 1]``; a centred main stick is -1 (engine off).
    """
    if dominant not in _AXES:
        raise InvalidArgumentError(f"dominant must be 'right' or 'left', got {dominant!r}")
    other = "left" if dominant == "right" else "right"
    fwd = -float(axes.get(_AXES[dominant][1], 0.0))
    lat = float(axes.get(_AXES[other][0], 0.0))
    fwd = 0.0 if abs(fwd) < deadzone else max(-1.0, min(1.0, fwd))
    lat = 0.0 if abs(lat) < deadzone else max(-1.0, min(1.0, lat))
    # Forward push 0..1 sweeps the throttle over its whole range; pulling back is off.
    main = 2.0 * fwd - 1.0 if fwd > 0.0 else -1.0
    return main, lat


class HumanOperator:
    """A person flying through pygame input (implements the Operator interface).

    Args:
        device: ``"keyboard"`` or ``"gamepad"``.
        dominant: Dominant hand for the gamepad mapping.
    """

    def __init__(self, device: str = "keyboard", dominant: str = "right") -> None:
        if device not in ("keyboard", "gamepad"):
            raise InvalidArgumentError(f"device must be 'keyboard' or 'gamepad', got {device!r}")
        if dominant not in _AXES:
            raise InvalidArgumentError(f"dominant must be 'right' or 'left', got {dominant!r}")
        self.device = device
        self.dominant = dominant
        self.keys: dict[str, bool] = {"up": False, "left": False, "right": False}
        self.axes: dict[int, float] = {}
        self.quit = False
        self._joystick: Any = None

    def handle_event(self, event: Any) -> None:
        """Update the input state from one pygame event."""
        import pygame

        if event.type == pygame.QUIT:
            self.quit = True
        elif event.type in (pygame.KEYDOWN, pygame.KEYUP):
            down = event.type == pygame.KEYDOWN
            name = {
                pygame.K_UP: "up",
                pygame.K_w: "up",
                pygame.K_LEFT: "left",
                pygame.K_a: "left",
                pygame.K_RIGHT: "right",
                pygame.K_d: "right",
            }.get(event.key)
            if name is not None:
                self.keys[name] = down
            elif down and event.key == pygame.K_ESCAPE:
                self.quit = True
        elif event.type == pygame.JOYAXISMOTION:
            self.axes[int(event.axis)] = float(event.value)

    def command(self) -> np.ndarray:
        """The current stick command."""
        if self.device == "keyboard":
            return np.array(keys_to_action(self.keys))
        return np.array(axes_to_action(self.axes, self.dominant))

    # Operator interface
    def reset(self, episode_info: dict[str, Any]) -> None:
        """Open the gamepad (if used) and clear held inputs."""
        import pygame

        if self.device == "gamepad" and self._joystick is None:
            pygame.joystick.init()
            if pygame.joystick.get_count() == 0:
                raise InvalidArgumentError("device='gamepad' but no gamepad is connected")
            self._joystick = pygame.joystick.Joystick(0)
        self.keys = dict.fromkeys(self.keys, False)
        self.axes = {}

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


def fly(
    env_id: str,
    shared: bool,
    device: str = "keyboard",
    dominant: str = "right",
    seed: int = 0,
    max_time_s: float = 60.0,
) -> str | None:
    """Let a person fly one episode in a window.

    Args:
        env_id: Gymnasium id, e.g. ``"sasc/LanderPassage-v0"``.
        shared: Fly under safety-aware shared control.
        device: ``"keyboard"`` or ``"gamepad"``.
        dominant: Dominant hand (gamepad).
        seed: Episode seed.
        max_time_s: Time limit (s).

    Returns:
        The outcome (None when the time ran out or the window was closed).
    """
    import gymnasium as gym

    import sasc.envs  # noqa: F401  (registers the ids)
    from sasc.operators.trial import fly as fly_episode

    env = gym.make(env_id, render_mode="human")
    if shared:
        from sasc.control import SharedControl

        env = SharedControl(env)
    op = HumanOperator(device, dominant)
    try:
        outcome, _ = fly_episode(env, op, seed, max_time_s)
    finally:
        env.close()
    return outcome


__all__ = ["HumanOperator", "axes_to_action", "fly", "keys_to_action"]
