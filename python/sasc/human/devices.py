"""Input devices of a person at the controls: the key map and the gamepad axis map.

Keyboard: :data:`KEY_BINDINGS` is the one home of the key map; ``sasc fly --help``,
``sasc study run --help`` and the ready screen all print :func:`key_map_lines`.

Gamepad: opened through SDL's game-controller mapping (``pygame._sdl2.controller``),
which numbers the axes the same on every known pad (left x 0, left y 1, right x 2,
right y 3); a pad SDL has no mapping for is opened as a raw joystick, whose axis numbers
vary (many pads put the right stick on 3/4). An :class:`AxisMap` says which axis fires
which engine; ``sasc fly --calibrate`` measures it on the pad at hand and writes it to
:func:`default_axis_map_path` (or ``--gamepad-config PATH``).
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from sasc.errors import InvalidArgumentError

#: Logical input -> the keys bound to it (pygame key names: ``pygame.K_<name>``).
KEY_BINDINGS: dict[str, tuple[str, ...]] = {
    "up": ("up", "w"),
    "left": ("left", "a"),
    "right": ("right", "d"),
    "abort": ("escape",),
}
#: What each logical input does, for the help text and the ready screen.
KEY_ACTIONS: dict[str, str] = {
    "up": "main engine (hold)",
    "left": "side engine: lean left",
    "right": "side engine: lean right",
    "abort": "abort the trial (stored as aborted)",
}
#: SDL game-controller axes (``SDL_GameControllerAxis``): the same on every mapped pad.
CONTROLLER_AXES = {"left_x": 0, "left_y": 1, "right_x": 2, "right_y": 3}
#: SDL game-controller buttons used by default (``SDL_GameControllerButton``).
CONTROLLER_BUTTONS = {"a": 0, "b": 1, "back": 4, "start": 6}
#: Largest magnitude of a raw SDL axis reading (controller events report int16).
AXIS_RAW_MAX = 32767.0
DEVICES = ("keyboard", "gamepad")
HANDS = ("right", "left")


def key_map_lines() -> list[str]:
    """One line per logical input: its keys and what it does (e.g. ``Up / W: main ...``)."""
    return [
        f"{' / '.join(k.capitalize() if len(k) > 1 else k.upper() for k in keys)}: "
        f"{KEY_ACTIONS[name]}"
        for name, keys in KEY_BINDINGS.items()
    ]


def key_codes() -> dict[int, str]:
    """pygame key code -> logical input name (needs pygame)."""
    import pygame

    # pygame's constants (K_UP, K_w, ...) need no initialised display, unlike key_code().
    def code(k: str) -> int:
        return getattr(pygame, f"K_{k if len(k) == 1 else k.upper()}")

    return {code(k): name for name, keys in KEY_BINDINGS.items() for k in keys}


@dataclass(frozen=True)
class AxisMap:
    """Which gamepad axis fires which engine, and which button aborts.

    Attributes:
        main_axis: Axis whose push fires the main engine.
        main_sign: +1 or -1: the sign of that axis when pushed the firing way (sticks
            read negative when pushed forward, so -1 for a forward push).
        side_axis: Axis of the side engines.
        side_sign: +1 or -1: the sign of that axis when leaning right.
        abort_button: Button that aborts the trial.
        deadzone: Axis magnitude treated as centred.
        backend: ``"controller"`` (SDL mapping, standard numbering) or ``"joystick"``.
    """

    main_axis: int = CONTROLLER_AXES["right_y"]
    main_sign: int = -1
    side_axis: int = CONTROLLER_AXES["left_x"]
    side_sign: int = 1
    abort_button: int = CONTROLLER_BUTTONS["back"]
    deadzone: float = 0.08
    backend: str = "controller"

    def __post_init__(self) -> None:
        for name in ("main_axis", "side_axis", "abort_button"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise InvalidArgumentError(f"axis map: {name} must be an int >= 0, got {v!r}")
        for name in ("main_sign", "side_sign"):
            if getattr(self, name) not in (1, -1):
                raise InvalidArgumentError(
                    f"axis map: {name} must be 1 or -1, got {getattr(self, name)!r}"
                )
        if self.main_axis == self.side_axis:
            raise InvalidArgumentError(
                f"axis map: main_axis and side_axis must differ, both are {self.main_axis}"
            )
        if not (isinstance(self.deadzone, (int, float)) and 0.0 <= self.deadzone < 1.0):
            raise InvalidArgumentError(
                f"axis map: deadzone must be a number in [0, 1), got {self.deadzone!r}"
            )
        if self.backend not in ("controller", "joystick"):
            raise InvalidArgumentError(
                f"axis map: backend must be 'controller' or 'joystick', got {self.backend!r}"
            )

    @classmethod
    def for_hand(cls, dominant: str = "right", backend: str = "controller") -> AxisMap:
        """The paper's PS3 layout: the dominant hand's stick forward is the main engine,
        the other stick sideways the side engines (standard SDL numbering)."""
        if dominant not in HANDS:
            raise InvalidArgumentError(f"dominant must be 'right' or 'left', got {dominant!r}")
        other = "left" if dominant == "right" else "right"
        return cls(
            main_axis=CONTROLLER_AXES[f"{dominant}_y"],
            side_axis=CONTROLLER_AXES[f"{other}_x"],
            backend=backend,
        )

    @property
    def hand(self) -> str | None:
        """The hand this is :meth:`for_hand`'s layout of (its main engine on that hand's
        stick forward, the side engines on the other's sideways), else None: a
        joystick-backend map (axis numbers vary by pad) or any other layout."""
        if self.backend != "controller":
            return None
        for hand, other in (("right", "left"), ("left", "right")):
            if (self.main_axis, self.side_axis) == (
                CONTROLLER_AXES[f"{hand}_y"],
                CONTROLLER_AXES[f"{other}_x"],
            ):
                return hand
        return None

    def to_dict(self) -> dict[str, Any]:
        """The map as a JSON-able dict (the config file's content)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AxisMap:
        """Rebuild a map from :meth:`to_dict`; unknown keys are an error."""
        if not isinstance(data, dict):
            raise InvalidArgumentError(f"axis map must be a JSON object, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InvalidArgumentError(
                f"axis map: unknown keys {unknown}; expected {sorted(known)}"
            )
        return cls(**data)


def default_axis_map_path() -> Path:
    """``$XDG_CONFIG_HOME/sasc/gamepad.json`` (``~/.config/sasc/gamepad.json``)."""
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "sasc" / "gamepad.json"


def load_axis_map(path: str | os.PathLike | None, dominant: str = "right") -> AxisMap:
    """The axis map in ``path`` (default :func:`default_axis_map_path`), if it exists;
    otherwise :meth:`AxisMap.for_hand` of ``dominant``.

    A file's map is the pad's calibration and wins over ``dominant``. ``"right"`` is the
    ``--dominant`` default, so only ``"left"`` is surely asked for: it is refused with a
    map that is plainly the right hand's (:attr:`AxisMap.hand`), and warned about
    (``UserWarning`` naming the file) with a map of unknown hand, rather than dropped
    unnoticed.

    Raises:
        InvalidArgumentError: if the file exists but is not a valid axis map, or is the
            right hand's layout while ``dominant`` is ``"left"``.
    """
    if dominant not in HANDS:
        raise InvalidArgumentError(f"dominant must be 'right' or 'left', got {dominant!r}")
    p = default_axis_map_path() if path is None else Path(path)
    if not p.exists():
        if path is not None:
            raise InvalidArgumentError(
                f"gamepad config {p} does not exist; write it with `sasc fly --calibrate`"
            )
        return AxisMap.for_hand(dominant)
    try:
        data = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise InvalidArgumentError(f"gamepad config {p} is not readable JSON: {e}") from e
    m = AxisMap.from_dict(data)
    if dominant != "right" and m.hand != dominant:
        if m.hand is not None:
            raise InvalidArgumentError(
                f"--dominant {dominant}: the gamepad config {p} is the {m.hand} hand's "
                f"layout (main engine on axis {m.main_axis}); recalibrate with "
                "`sasc fly --calibrate`, or give another map with --gamepad-config"
            )
        warnings.warn(
            f"--dominant {dominant} is not applied: the gamepad config {p} is used as "
            f"calibrated (main engine on axis {m.main_axis}, side engines on axis "
            f"{m.side_axis}); recalibrate with `sasc fly --calibrate` if that is not "
            f"the {dominant} hand's layout",
            stacklevel=2,
        )
    return m


def save_axis_map(path: str | os.PathLike, axis_map: AxisMap) -> Path:
    """Write ``axis_map`` to ``path`` atomically (creating its directory)."""
    from sasc.study.storage import atomic_write_json

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(p, axis_map.to_dict())
    return p


def axis_value(axis_map: AxisMap, axes: dict[int, float], which: str) -> float:
    """The signed, dead-zoned push of the ``"main"`` or ``"side"`` axis in ``[-1, 1]``."""
    idx = axis_map.main_axis if which == "main" else axis_map.side_axis
    sign = axis_map.main_sign if which == "main" else axis_map.side_sign
    v = sign * float(axes.get(idx, 0.0))
    if abs(v) < axis_map.deadzone:
        return 0.0
    return max(-1.0, min(1.0, v))


class GamepadError(InvalidArgumentError):
    """No usable gamepad (none connected, or it could not be opened)."""


@dataclass
class Gamepad:
    """An opened pad: ``backend`` ``"controller"`` or ``"joystick"``, its SDL instance id."""

    device: Any
    backend: str
    instance_id: int
    name: str
    guid: str

    def read_axes(self) -> dict[int, float]:
        """Every axis now, in ``[-1, 1]`` (SDL sends motion only on change, so a stick
        already pushed when a trial starts is read here)."""
        if self.backend == "controller":
            n = len(CONTROLLER_AXES) + 2  # the sticks and the two triggers
            return {i: self.device.get_axis(i) / AXIS_RAW_MAX for i in range(n)}
        return {i: float(self.device.get_axis(i)) for i in range(self.device.get_numaxes())}

    def describe(self) -> dict[str, Any]:
        """What the event log stores about the device."""
        return {
            "kind": "gamepad",
            "backend": self.backend,
            "name": self.name,
            "guid": self.guid,
            "instance_id": self.instance_id,
        }


def open_gamepad(index: int = 0, backend: str = "controller") -> Gamepad:
    """Open pad ``index``: as an SDL game controller if SDL maps it and ``backend`` is
    ``"controller"``, else as a raw joystick (a map calibrated on the joystick backend
    keeps it, as its axis numbers are the joystick's).

    Raises:
        GamepadError: if no pad is connected (with what to do about it).
    """
    import pygame

    pygame.joystick.init()
    count = pygame.joystick.get_count()
    if count <= index:
        raise GamepadError(
            f"device='gamepad' but {count} gamepad(s) are connected (need pad {index}); "
            "plug one in, or use --device keyboard"
        )
    joy = pygame.joystick.Joystick(index)
    guid = joy.get_guid()
    controller: Any
    try:
        from pygame._sdl2 import controller
    except ImportError:  # pygame without the SDL2 controller module: joystick only
        controller = None
    if controller is not None and backend == "controller":
        controller.init()
        if controller.is_controller(index):
            pad = controller.Controller(index)
            return Gamepad(pad, "controller", joy.get_instance_id(), pad.name, guid)
    return Gamepad(joy, "joystick", joy.get_instance_id(), joy.get_name(), guid)


__all__ = [
    "AXIS_RAW_MAX",
    "CONTROLLER_AXES",
    "CONTROLLER_BUTTONS",
    "DEVICES",
    "HANDS",
    "KEY_ACTIONS",
    "KEY_BINDINGS",
    "AxisMap",
    "Gamepad",
    "GamepadError",
    "axis_value",
    "default_axis_map_path",
    "key_codes",
    "key_map_lines",
    "load_axis_map",
    "open_gamepad",
    "save_axis_map",
]
