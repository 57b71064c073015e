"""World layouts as Python dataclasses mirroring the Rust JSON.

A :class:`Layout` describes one world: its bounds, flat ground, static
circular obstacles, an optional spawner of moving obstacles, the finish line
and the start region. The three presets reproduce the paper's environments;
users can build their own and pass them to :class:`sasc.envs.LanderEnv`.
Validation happens in Rust (:func:`Layout.validate`), so Python and Rust
accept exactly the same layouts.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any

from sasc import _sasc

PRESETS = ("open", "moving", "passage")


@dataclass(frozen=True)
class Obstacle:
    """A static circular obstacle.

    Args:
        center: ``(x, y)`` centre in metres.
        radius: Radius in metres (> 0).
    """

    center: tuple[float, float]
    radius: float

    def to_dict(self) -> dict[str, Any]:
        return {"center": list(self.center), "radius": self.radius, "velocity": [0.0, 0.0]}


@dataclass(frozen=True)
class Spawner:
    """Spawner of moving circular obstacles, one at a time.

    Each obstacle crosses the world horizontally at the lander's height when it
    spawns; the next spawns ``delay`` seconds after the previous left.

    Args:
        radius: ``(lo, hi)`` radius range in metres.
        speed: ``(lo, hi)`` speed range in m/s.
        side: ``"right"`` (enter at x_max, move left) or ``"left"``.
        delay: ``(lo, hi)`` pause before each spawn in seconds.
    """

    radius: tuple[float, float]
    speed: tuple[float, float]
    side: str = "right"
    delay: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class StartRegion:
    """Axis-aligned region of the hull's start position (centre of mass).

    Args:
        x: ``(lo, hi)`` range of x in metres.
        y: ``(lo, hi)`` range of y in metres.
    """

    x: tuple[float, float]
    y: tuple[float, float]


@dataclass(frozen=True)
class Layout:
    """One world for the lander.

    Args:
        bounds: ``(x_min, x_max, y_min, y_max)`` in metres; leaving them fails.
        ground_y: Height of the flat ground; the hull touching it fails.
        finish_x: The finish line is ``x = finish_x``; crossing it succeeds.
        start: Start region.
        obstacles: Static circular obstacles.
        spawner: Optional moving-obstacle spawner.
        name: Name reported in ``info["layout"]``.
    """

    bounds: tuple[float, float, float, float]
    ground_y: float
    finish_x: float
    start: StartRegion
    obstacles: tuple[Obstacle, ...] = field(default_factory=tuple)
    spawner: Spawner | None = None
    name: str = "custom"

    @staticmethod
    def preset(name: str) -> Layout:
        """A preset layout: ``"open"``, ``"moving"`` or ``"passage"``.

        Args:
            name: Preset name.

        Returns:
            The layout.
        """
        return Layout.from_json(_sasc.preset_layout(name))

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready dict the Rust core reads."""
        return {
            "name": self.name,
            "bounds": list(self.bounds),
            "ground_y": self.ground_y,
            "finish_x": self.finish_x,
            "start": {"x": list(self.start.x), "y": list(self.start.y)},
            "obstacles": [o.to_dict() for o in self.obstacles],
            "spawner": None if self.spawner is None else _spawner_dict(self.spawner),
        }

    def to_json(self) -> str:
        """Serialises the layout to the Rust JSON format."""
        return json.dumps(self.to_dict())

    @staticmethod
    def from_json(text: str) -> Layout:
        """Parses and validates a layout JSON.

        Args:
            text: JSON as produced by :meth:`to_json` or :func:`sasc._sasc.preset_layout`.

        Returns:
            The layout.

        Raises:
            sasc.errors.LayoutError: if the JSON is malformed or inconsistent.
        """
        _sasc.validate_layout(text)
        d = json.loads(text)
        sp = d.get("spawner")
        x0, x1, y0, y1 = (float(v) for v in d["bounds"])  # validated: four numbers
        return Layout(
            bounds=(x0, x1, y0, y1),
            ground_y=float(d["ground_y"]),
            finish_x=float(d["finish_x"]),
            start=StartRegion(x=tuple(d["start"]["x"]), y=tuple(d["start"]["y"])),
            obstacles=tuple(
                Obstacle(center=tuple(o["center"]), radius=float(o["radius"]))
                for o in d.get("obstacles", [])
            ),
            spawner=None
            if sp is None
            else Spawner(
                radius=tuple(sp["radius"]),
                speed=tuple(sp["speed"]),
                side=sp["side"],
                delay=tuple(sp.get("delay", (0.0, 0.0))),
            ),
            name=d.get("name", "custom"),
        )

    def validate(self) -> None:
        """Raises :class:`sasc.errors.LayoutError` if the layout is inconsistent."""
        _sasc.validate_layout(self.to_json())


def _spawner_dict(s: Spawner) -> dict[str, Any]:
    d = asdict(s)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def resolve_layout(layout: str | Layout) -> Layout:
    """A :class:`Layout` from a preset name or a layout (validated).

    Args:
        layout: Preset name or layout.

    Returns:
        The validated layout.
    """
    if isinstance(layout, Layout):
        layout.validate()
        return layout
    if isinstance(layout, str):
        if layout not in PRESETS:
            raise ValueError(f"layout: expected one of {PRESETS} or a Layout, got {layout!r}")
        return Layout.preset(layout)
    raise TypeError(f"layout: expected a preset name or a Layout, got {type(layout).__name__}")
