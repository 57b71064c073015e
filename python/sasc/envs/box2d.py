"""Gymnasium's Box2D lunar lander with obstacles: the "bring your own world" example.

:class:`ObstacleLunarLander` subclasses Gymnasium's ``LunarLander`` the way a user
would: it keeps Gymnasium's lander, engines and observation, and changes the world
(flat ground, circular obstacles, a finish line, crash on any contact). Its
:func:`obstacle_world_adapter` turns what the env knows into the sasc state and safety
context, so ``sasc.control.SharedControl`` flies it with nothing else (docs/worlds.md).

Importing this module registers ``sasc/Box2DObstacleOpen-v0``,
``sasc/Box2DObstacleMoving-v0`` and ``sasc/Box2DObstacleGap-v0`` (needs Box2D:
``pip install "sasc[box2d]"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from gymnasium.envs.box2d import lunar_lander as ll

from sasc.control.adapters import box2d_engine, box2d_lander_adapter
from sasc.envs import register_ids

#: Screen width and height (m): Gymnasium's viewport.
WORLD_W = ll.VIEWPORT_W / ll.SCALE
WORLD_H = ll.VIEWPORT_H / ll.SCALE
#: Flat ground height (m): Gymnasium's helipad height.
GROUND_Y = WORLD_H / 4
#: Start of the hull (m) before Gymnasium's random initial push.
START = (4.0, 9.0)
#: The finish line x = FINISH_X (m).
FINISH_X = 16.0
#: Registered episode length (steps at 50 Hz): 30 s for the 12 m to the line.
MAX_EPISODE_STEPS = 1500
#: Gymnasium's control period (s).
DT = 1.0 / ll.FPS


@dataclass(frozen=True)
class ObstacleWorld:
    """One world's obstacles.

    Args:
        name: Reported in ``info["layout"]``.
        circles: Static circles ``((cx, cy), r)`` in metres.
        moving_radius: Radius (m) of the moving circle; ``None``: no moving obstacle.
        moving_speed: ``(lo, hi)`` speed range (m/s); one circle at a time enters at
            the right edge at the lander's height and crosses to the left.
    """

    name: str
    circles: tuple[tuple[tuple[float, float], float], ...] = ()
    moving_radius: float | None = None
    moving_speed: tuple[float, float] = (2.0, 3.5)


#: Gap world: two r = 2 m circles at x = 10 leaving a 3.2 m vertical gap around y = 8.5
#: (the lower one sits in the ground, the upper one reaches above the screen).
GAP_Y, _GAP_R, _GAP = 8.5, 2.0, 3.2
#: The three worlds by key.
WORLDS = {
    "open": ObstacleWorld("box2d-open"),
    "moving": ObstacleWorld("box2d-moving", moving_radius=1.0),
    "gap": ObstacleWorld(
        "box2d-gap",
        circles=(
            ((10.0, GAP_Y - _GAP / 2 - _GAP_R), _GAP_R),
            ((10.0, GAP_Y + _GAP / 2 + _GAP_R), _GAP_R),
        ),
    ),
}
#: Registered id per world key.
ENV_IDS = {
    "open": "sasc/Box2DObstacleOpen-v0",
    "moving": "sasc/Box2DObstacleMoving-v0",
    "gap": "sasc/Box2DObstacleGap-v0",
}


class _CrashDetector(ll.contactListener):
    """Records the first contact of the hull or a leg with anything (a crash)."""

    def __init__(self, env: ObstacleLunarLander) -> None:
        ll.contactListener.__init__(self)
        self.env = env

    def BeginContact(self, contact: Any) -> None:  # noqa: N802 - Box2D's name
        env = self.env
        bodies = (contact.fixtureA.body, contact.fixtureB.body)
        if env.lander not in bodies and not any(leg in bodies for leg in env.legs):
            return
        for leg in env.legs:
            if leg in bodies:
                leg.ground_contact = True
        other = bodies[1] if bodies[0] in (env.lander, *env.legs) else bodies[0]
        if env.crash is None:
            env.crash = "crash_ground" if other == env.moon else "crash_obstacle"


class ObstacleLunarLander(ll.LunarLander):
    r"""
    ## Description

    Gymnasium's continuous `LunarLander` in a world of obstacles: flat ground at
    y = 3.33 m over the whole 20 x 13.3 m screen, the lander starting at x = 4,
    y = 9 (then Gymnasium's random push), and a finish line at x = 16. Worlds:

    - `"open"`: ground only;
    - `"moving"`: one r = 1 m circle at a time entering at the right edge at the
      lander's height and crossing left at 2-3.5 m/s;
    - `"gap"`: two r = 2 m circles at x = 10 leaving a 3.2 m vertical gap.

    ## Action Space

    Gymnasium's continuous one: `Box(-1, 1, (2,), float32)` `[main, side]`.

    ## Observation Space

    Gymnasium's `Box(8,)` (normalised position and velocity, angle, angular
    velocity, leg contacts), relative to the ground height. The physical state
    for shared control comes from the bodies (:func:`obstacle_world_adapter`).

    ## Episode End

    Terminated when the hull crosses the finish line (`"success"`), the hull **or
    a leg** touches the ground (`"crash_ground"`) or an obstacle
    (`"crash_obstacle"`), or the hull leaves the screen (`"out_of_bounds"`).
    The registered ids truncate at 1500 steps (30 s).

    ## Rewards

    +100 / -100 on success / crash or leaving, otherwise progress towards the line
    (100 per 12 m) minus Gymnasium's fuel costs.

    ## Info

    The sasc env keys: `outcome`, `time`, `obstacles` ((k, 5) cx, cy, r, vx, vy),
    `nearest_obstacle`, `clearance` (hull vertices to the nearest circle),
    `leg_contacts`, `safety_context`, `finish_x`, `layout`.

    ## Arguments

    * `world`: `"open"`, `"moving"`, `"gap"` or an :class:`ObstacleWorld`.
    * `render_mode`: as Gymnasium's.
    """

    # Gymnasium's LunarLander declares its bodies None until reset; this env reads
    # them only after. (Box2D bodies are untyped.)
    lander: Any
    moon: Any
    #: Set below the class: :func:`obstacle_world_adapter`.
    state_adapter: ClassVar[Callable[[Any, dict, Any], tuple[np.ndarray, dict]]]

    def __init__(self, world: str | ObstacleWorld = "open", render_mode: str | None = None):
        if isinstance(world, str):
            if world not in WORLDS:
                raise ValueError(f"world: expected one of {sorted(WORLDS)}, got {world!r}")
            world = WORLDS[world]
        if not isinstance(world, ObstacleWorld):
            raise TypeError(f"world: expected a name or ObstacleWorld, got {type(world).__name__}")
        super().__init__(render_mode=render_mode, continuous=True)
        self.world_spec = world
        self.finish_x = FINISH_X
        #: The default model ``sasc.control.SharedControl`` picks: Gymnasium's
        #: dynamics, fitted on free flight in the open world (``sasc.control.models``).
        self.layout_name = "box2d-obstacle"
        self.obstacle_bodies: list[Any] = []
        self.moving_body: Any = None
        self.crash: str | None = None
        self._ready = False
        self._t = 0.0
        self._x_prev = START[0]

    # ------------------------------------------------------------------ world
    def _destroy(self) -> None:
        if getattr(self, "obstacle_bodies", None):
            for body in self.obstacle_bodies:
                self.world.DestroyBody(body)
        self.obstacle_bodies = []
        self.moving_body = None
        super()._destroy()

    def _circle(self, center: tuple[float, float], radius: float, kinematic: bool) -> Any:
        make = self.world.CreateKinematicBody if kinematic else self.world.CreateStaticBody
        body = make(
            position=center,
            fixtures=ll.fixtureDef(shape=ll.circleShape(radius=radius), friction=0.1),
        )
        body.color1 = body.color2 = (200, 80, 80)
        body.radius = radius
        self.obstacle_bodies.append(body)
        self.drawlist.append(body)
        return body

    def _spawn_moving(self, y: float) -> None:
        radius = self.world_spec.moving_radius
        assert radius is not None  # only worlds with a moving obstacle spawn one
        r = float(radius)
        speed = float(self.np_random.uniform(*self.world_spec.moving_speed))
        if self.moving_body is None:
            self.moving_body = self._circle((WORLD_W + r, y), r, kinematic=True)
        self.moving_body.position = (WORLD_W + r, y)
        self.moving_body.linearVelocity = (-speed, 0.0)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Gymnasium's reset, then the flat ground, the start and the obstacles."""
        self._ready = False
        super().reset(seed=seed, options=options)  # its one settling step runs as Gymnasium's
        self.world.DestroyBody(self.moon)
        self.moon = self.world.CreateStaticBody(
            shapes=ll.edgeShape(vertices=[(-WORLD_W, GROUND_Y), (2 * WORLD_W, GROUND_Y)])
        )
        self.moon.fixtures[0].friction = 0.1
        self.moon.color1 = self.moon.color2 = (0.0, 0.0, 0.0)
        self.sky_polys = [[(0, GROUND_Y), (WORLD_W, GROUND_Y), (WORLD_W, WORLD_H), (0, WORLD_H)]]
        self.helipad_y = GROUND_Y
        self.helipad_x1 = self.helipad_x2 = FINISH_X  # the flags mark the finish line
        # Move the lander rigidly from Gymnasium's start to ours (velocities kept).
        dx, dy = START[0] - self.lander.position[0], START[1] - self.lander.position[1]
        for body in (self.lander, *self.legs):
            body.position = (body.position[0] + dx, body.position[1] + dy)
        self.world.contactListener_keepref = _CrashDetector(self)
        self.world.contactListener = self.world.contactListener_keepref
        self.obstacle_bodies = []
        for center, radius in self.world_spec.circles:
            self._circle(center, radius, kinematic=False)
        if self.world_spec.moving_radius is not None:
            self._spawn_moving(START[1])
        self.crash, self._t, self._x_prev, self._ready = None, 0.0, START[0], True
        return self._observe(), self._info(None)

    def _observe(self) -> np.ndarray:
        pos, vel = self.lander.position, self.lander.linearVelocity
        s = [
            (pos.x - WORLD_W / 2) / (WORLD_W / 2),
            (pos.y - (GROUND_Y + ll.LEG_DOWN / ll.SCALE)) / (WORLD_H / 2),
            vel.x * (WORLD_W / 2) / ll.FPS,
            vel.y * (WORLD_H / 2) / ll.FPS,
            self.lander.angle,
            20.0 * self.lander.angularVelocity / ll.FPS,
            1.0 if self.legs[0].ground_contact else 0.0,
            1.0 if self.legs[1].ground_contact else 0.0,
        ]
        return np.array(s, dtype=np.float32)

    # ------------------------------------------------------------------ scene
    def obstacles(self) -> np.ndarray:
        """Obstacles now, ``(k, 5)``: cx, cy, r, vx, vy."""
        rows = [
            (b.position[0], b.position[1], b.radius, b.linearVelocity[0], b.linearVelocity[1])
            for b in self.obstacle_bodies
        ]
        return np.array(rows, dtype=float).reshape(-1, 5)

    def hull_vertices(self) -> np.ndarray:
        """Hull polygon in world coordinates, (6, 2)."""
        shape = self.lander.fixtures[0].shape
        return np.array([self.lander.transform * v for v in shape.vertices], dtype=float)

    def clearance(self, obstacles: np.ndarray) -> float:
        """Smallest distance from a hull vertex to an obstacle surface (inf if none)."""
        if obstacles.shape[0] == 0:
            return math.inf
        hull = self.hull_vertices()
        d = np.linalg.norm(hull[:, None, :] - obstacles[None, :, :2], axis=2) - obstacles[:, 2]
        return float(d.min())

    def safety_context(self, obstacles: np.ndarray | None = None) -> dict[str, Any]:
        """What the safety autonomy sees: ground, screen edges, obstacles, and that a
        leg touching anything is a crash here."""
        return {
            "ground_y": GROUND_Y,
            "bounds": np.array([0.0, WORLD_W, 0.0, WORLD_H]),
            "obstacles": self.obstacles() if obstacles is None else obstacles,
            "legs_crash": True,
        }

    def _info(self, outcome: str | None) -> dict[str, Any]:
        obstacles = self.obstacles()
        nearest = None
        if obstacles.shape[0]:
            p = np.array(self.lander.position)
            gaps = np.linalg.norm(obstacles[:, :2] - p, axis=1) - obstacles[:, 2]
            nearest = obstacles[int(np.argmin(gaps))].copy()
        return {
            "outcome": outcome,
            "time": self._t,
            "obstacles": obstacles,
            "nearest_obstacle": nearest,
            "clearance": self.clearance(obstacles),
            "leg_contacts": (bool(self.legs[0].ground_contact), bool(self.legs[1].ground_contact)),
            "safety_context": self.safety_context(obstacles.copy()),
            "finish_x": FINISH_X,
            "layout": self.world_spec.name,
        }

    # ------------------------------------------------------------------ step
    def step(self, action: np.ndarray):
        """Gymnasium's step (engines, Box2D), then this world's outcome."""
        if not self._ready:  # the settling step inside Gymnasium's reset
            return super().step(action)
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action: expected 2 finite numbers, got {action!r}")
        mb = self.moving_body
        if mb is not None and mb.position[0] < -mb.radius:
            self._spawn_moving(float(self.lander.position[1]))
        _, _, _, truncated, _ = super().step(np.clip(a, -1.0, 1.0).astype(np.float32))
        self._t += DT
        x, y = float(self.lander.position[0]), float(self.lander.position[1])
        outcome = self.crash
        if outcome is None and x >= FINISH_X:
            outcome = "success"
        elif outcome is None and not (0.0 <= x <= WORLD_W and y <= WORLD_H):
            outcome = "out_of_bounds"
        main, side = box2d_engine(a)
        fuel = 0.30 * main + 0.03 * abs(side)  # Gymnasium's fuel costs
        reward = 100.0 * (x - self._x_prev) / (FINISH_X - START[0]) - fuel
        self._x_prev = x
        if outcome is not None:
            reward = 100.0 if outcome == "success" else -100.0
        if self.render_mode == "human":
            self.render()
        return self._observe(), float(reward), outcome is not None, truncated, self._info(outcome)


def obstacle_world_adapter(obs: Any, info: dict, env: Any) -> tuple[np.ndarray, dict]:
    """State adapter of :class:`ObstacleLunarLander` for ``SharedControl``.

    The state is read from the hull body as for Gymnasium's own lander
    (``sasc.control.adapters.box2d_lander_adapter``); the context is the env's:
    flat ground, the screen as bounds, the obstacles with their velocities.

    Args:
        obs: the observation (unused; the bodies are read instead).
        info: the step's info dict (unused).
        env: the (wrapped) env.

    Returns:
        (state (6,), context dict).
    """
    u = env.unwrapped
    if not isinstance(u, ObstacleLunarLander):
        raise ValueError(f"env: expected an ObstacleLunarLander, got {type(u).__name__}")
    state, _ = box2d_lander_adapter(obs, info, env)
    return state, u.safety_context()


#: ``sasc.control.adapters.adapter_for`` reads this attribute (bring your own world).
ObstacleLunarLander.state_adapter = staticmethod(obstacle_world_adapter)

register_ids(ENV_IDS, "sasc.envs.box2d:ObstacleLunarLander", "world", MAX_EPISODE_STEPS)

__all__ = [
    "ENV_IDS",
    "FINISH_X",
    "GAP_Y",
    "GROUND_Y",
    "START",
    "WORLDS",
    "ObstacleLunarLander",
    "ObstacleWorld",
    "obstacle_world_adapter",
]
