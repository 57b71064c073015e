"""The pymunk twin: the sasc lander and layouts on a second physics engine.

:class:`PymunkLanderEnv` has :class:`sasc.envs.LanderEnv`'s interface (observation and
action spaces, info keys, outcomes, reward, layouts read through
:class:`sasc.envs.Layout`), with the lander rebuilt on pymunk (Chipmunk) instead of
rapier: Gymnasium's hull polygon and densities, legs on pivot joints with rotary
limits and a torque-capped motor, engine impulses at Gymnasium's points. It exists so
that the autonomy's model, learnt on rapier, is tested on another engine
(``sasc bench safety``). Agreement with rapier in free flight is measured in
``tests/test_pymunk_twin.py`` and stated in docs/worlds.md.

Importing this module registers ``sasc/PymunkLanderOpen-v0``,
``sasc/PymunkLanderMovingObstacles-v0`` and ``sasc/PymunkLanderPassage-v0``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces

from sasc.envs import ENV_IDS as RAPIER_ENV_IDS
from sasc.envs import register_ids
from sasc.envs.lander import FPS, GRAVITY, observation_space
from sasc.envs.layout import Layout, resolve_layout
from sasc.envs.reward import DEFAULT_WEIGHTS, shaping, step_reward
from sasc.operators.base import DT, engine_power

#: Gymnasium's lander (gymnasium/envs/box2d/lunar_lander.py), as sasc-core's lander.rs.
SCALE = 30.0
MAIN_ENGINE_POWER = 13.0
SIDE_ENGINE_POWER = 0.6
INITIAL_RANDOM = 1000.0
LANDER_POLY = ((-14, 17), (-17, 0), (-17, -10), (17, -10), (17, 0), (14, 17))
LEG_AWAY, LEG_DOWN, LEG_W, LEG_H = 20.0, 18.0, 2.0, 8.0
LEG_SPRING_TORQUE = 40.0
SIDE_ENGINE_HEIGHT, SIDE_ENGINE_AWAY, MAIN_ENGINE_Y_LOCATION = 14.0, 12.0, 4.0
HULL_DENSITY, LEG_DENSITY = 5.0, 1.0
#: Relative leg angle the motors hold (Box2D limit 0.4 minus the 0.05 reference angle).
LEG_REST_ANGLE = 0.35
LEG_REFERENCE_ANGLE = 0.05
#: Friction against the ground (friction 1): Box2D's sqrt(f_part * 0.1); pymunk multiplies.
HULL_FRICTION, LEG_FRICTION = 0.1, math.sqrt(0.2 * 0.1)
#: Distance (m) within which a part touches the ground (as sasc-core).
TOUCH_TOLERANCE = 0.01
_HULL = np.array(LANDER_POLY, dtype=float) / SCALE
_HULL_POINTS = [(float(x), float(y)) for x, y in _HULL]
_LEG_POINTS = [
    (sx * LEG_W / SCALE, sy * LEG_H / SCALE) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
]


def _world(body: pymunk.Body, points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Body-local points in world coordinates."""
    (x, y), c, s = body.position, math.cos(body.angle), math.sin(body.angle)
    return [(x + c * px - s * py, y + s * px + c * py) for px, py in points]


def _rot(a: float, p: tuple[float, float]) -> tuple[float, float]:
    c, s = math.cos(a), math.sin(a)
    return (c * p[0] - s * p[1], s * p[0] + c * p[1])


#: A polygon's vertices: (x, y) tuples, or an (n, 2) array.
Polygon = Sequence[tuple[float, float]] | np.ndarray


def point_polygon_distance(p: tuple[float, float], poly: Polygon) -> float:
    """Distance from point ``p`` to a convex polygon (negative inside); plain floats
    because the polygons have 4-6 vertices (numpy's per-call cost dominates)."""
    px, py = p
    best, inside_pos, inside_neg = math.inf, True, True
    n = len(poly)
    for i in range(n):
        ax, ay = poly[i]
        bx, by = poly[(i + 1) % n]
        ex, ey, wx, wy = bx - ax, by - ay, px - ax, py - ay
        t = min(1.0, max(0.0, (wx * ex + wy * ey) / (ex * ex + ey * ey)))
        dx, dy = wx - t * ex, wy - t * ey
        best = min(best, dx * dx + dy * dy)
        cross = ex * wy - ey * wx
        inside_pos &= cross >= 0.0
        inside_neg &= cross <= 0.0
    d = math.sqrt(best)
    return -d if (inside_pos or inside_neg) else d


#: Radius (m) around the hull's centre of mass that holds the hull and both legs.
LANDER_REACH = 1.5


class PymunkLander:
    """Hull and legs in a pymunk space over flat ground.

    Args:
        ground_y: Ground height (m).
        state: Initial hull state ``[x, y, theta, vx, vy, omega]`` of its centre of mass;
            the legs rest against their limits and move rigidly with the hull.
        gravity: Gravity (m/s^2, negative is down).
    """

    def __init__(self, ground_y: float, state: np.ndarray, gravity: float = -GRAVITY) -> None:
        self.space = pymunk.Space()
        # Chipmunk moves bodies with the velocity of the previous step, Box2D (and
        # rapier with one substep) with the new one. Gravity is applied as an impulse
        # before each step, as the engines are, so it moves the body in the same step.
        self.gravity = float(gravity)
        self.space.iterations = 40
        ground = pymunk.Segment(self.space.static_body, (-1e4, ground_y), (1e4, ground_y), 0.0)
        ground.friction = 1.0
        self.space.add(ground)
        self.ground_y = ground_y
        lander = pymunk.ShapeFilter(group=1)
        x, y, th, vx, vy, om = (float(v) for v in state)
        self.hull = pymunk.Body()
        hull_shape = pymunk.Poly(self.hull, [tuple(p) for p in _HULL])
        hull_shape.density, hull_shape.friction, hull_shape.filter = (
            HULL_DENSITY,
            HULL_FRICTION,
            lander,
        )
        self.space.add(self.hull, hull_shape)
        com = self.hull.center_of_gravity
        c = _rot(th, (com.x, com.y))
        origin = (x - c[0], y - c[1])
        # Angle first: Chipmunk sets a position keeping the current rotation of the
        # centre of gravity, and an angle set afterwards turns the body about it.
        self.hull.angle = th
        self.hull.position = origin
        self.hull.velocity, self.hull.angular_velocity = (vx, vy), om
        self.legs = []
        # Gymnasium's leg i = +1 sits at -x (left), i = -1 at +x (right).
        for i in (1.0, -1.0):
            anchor = (i * LEG_AWAY / SCALE, LEG_DOWN / SCALE)
            phi = th - i * LEG_REST_ANGLE
            a = _rot(phi, anchor)
            leg = pymunk.Body()
            shape = pymunk.Poly.create_box(leg, (2 * LEG_W / SCALE, 2 * LEG_H / SCALE))
            shape.density, shape.friction, shape.filter = LEG_DENSITY, LEG_FRICTION, lander
            self.space.add(leg, shape)
            leg.position, leg.angle = (origin[0] - a[0], origin[1] - a[1]), phi
            r = (leg.position.x - x, leg.position.y - y)
            leg.velocity, leg.angular_velocity = (vx - om * r[1], vy + om * r[0]), om
            # Box2D's limits on (leg - hull - reference) angle: right [0.4, 0.9], left
            # [-0.9, -0.4]; its motor drives w_leg - w_hull to 0.3 i (pymunk: to -rate).
            lo, hi = (0.4, 0.9) if i < 0 else (-0.9, -0.4)
            ref = i * LEG_REFERENCE_ANGLE
            motor = pymunk.SimpleMotor(self.hull, leg, -0.3 * i)
            motor.max_force = LEG_SPRING_TORQUE
            self.space.add(
                pymunk.PivotJoint(self.hull, leg, (0.0, 0.0), anchor),
                pymunk.RotaryLimitJoint(self.hull, leg, lo + ref, hi + ref),
                motor,
            )
            self.legs.append((leg, shape))

    def state(self) -> np.ndarray:
        """Hull state of its centre of mass."""
        b = self.hull
        p = b.local_to_world(b.center_of_gravity)
        return np.array([p.x, p.y, b.angle, b.velocity.x, b.velocity.y, b.angular_velocity])

    def hull_world(self) -> list[tuple[float, float]]:
        """Hull polygon in world coordinates (6 points)."""
        return _world(self.hull, _HULL_POINTS)

    def legs_world(self) -> list[np.ndarray]:
        """Leg box corners in world coordinates, [left, right]."""
        return [
            np.array([tuple(leg.local_to_world(v)) for v in s.get_vertices()])
            for leg, s in self.legs
        ]

    def leg_contacts(self) -> tuple[bool, bool]:
        """Whether each leg touches the ground."""
        g = self.ground_y + TOUCH_TOLERANCE
        left, right = (any(y <= g for _, y in c) for c in self.legs_world())
        return left, right

    def fire_engines(self, action: np.ndarray, dispersion: tuple[float, float]) -> np.ndarray:
        """Gymnasium's continuous engine impulses for ``action`` (clipped); the applied
        command ``[main power, signed side power]``."""
        b = self.hull
        pos, angle = b.position, b.angle
        tip = (math.sin(angle), math.cos(angle))
        side = (-tip[1], tip[0])
        d0, d1 = dispersion
        m_power, s_power = engine_power(float(action[0]), float(action[1]))
        if m_power > 0.0:
            ox = tip[0] * (MAIN_ENGINE_Y_LOCATION / SCALE + 2 * d0) + side[0] * d1
            oy = -tip[1] * (MAIN_ENGINE_Y_LOCATION / SCALE + 2 * d0) - side[1] * d1
            p = MAIN_ENGINE_POWER * m_power
            b.apply_impulse_at_world_point((-ox * p, -oy * p), (pos.x + ox, pos.y + oy))
        if s_power != 0.0:
            direction = math.copysign(1.0, s_power)
            lat = 3 * d1 + direction * SIDE_ENGINE_AWAY / SCALE
            ox = tip[0] * d0 + side[0] * lat
            oy = -tip[1] * d0 - side[1] * lat
            point = (
                pos.x + ox - tip[0] * 17 / SCALE,
                pos.y + oy + tip[1] * SIDE_ENGINE_HEIGHT / SCALE,
            )
            p = SIDE_ENGINE_POWER * abs(s_power)
            b.apply_impulse_at_world_point((-ox * p, -oy * p), point)
        return np.array([m_power, s_power])

    def push(self, force: tuple[float, float]) -> None:
        """A force (N) at the hull's centre of mass for the next step."""
        com = self.hull.local_to_world(self.hull.center_of_gravity)
        self.hull.apply_impulse_at_world_point((force[0] * DT, force[1] * DT), com)

    def step(self) -> None:
        """Advances 1/50 s."""
        for body in (self.hull, *(leg for leg, _ in self.legs)):
            com = body.local_to_world(body.center_of_gravity)
            body.apply_impulse_at_world_point((0.0, body.mass * self.gravity * DT), com)
        self.space.step(DT)


class PymunkLanderEnv(gym.Env):
    r"""
    ## Description

    :class:`sasc.envs.LanderEnv` on pymunk: the same lander, layouts, spaces, info
    keys, outcomes and reward. Random draws (start point, push, dispersion, obstacle
    schedule) come from `self.np_random`, so a seed gives the same episode on every
    run of this env, not the same one as on rapier.

    ## Action Space, Observation Space, Rewards, Starting State, Episode End, Info

    As :class:`sasc.envs.LanderEnv` (`reset(options={"initial_state": s})` included).

    ## Arguments

    * `layout`: preset name or :class:`sasc.envs.Layout`.
    * `dispersion`: Gymnasium's random engine dispersion (default True).
    """

    metadata = {"render_modes": [], "render_fps": FPS}

    def __init__(self, layout: str | Layout = "open", dispersion: bool = True) -> None:
        self.layout = resolve_layout(layout)
        self.layout_name = self.layout.name  # SharedControl's default model: rapier's
        self.dispersion = bool(dispersion)
        # The twin's state is not checked against the core's limits: a wider box.
        self.observation_space = observation_space(
            self.layout, max_speed=1e4, max_angular_speed=1e4
        )
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.finish_x = float(self.layout.finish_x)
        self._static = np.array(
            [(*o.center, o.radius, 0.0, 0.0) for o in self.layout.obstacles], dtype=float
        ).reshape(-1, 5)
        self.lander: PymunkLander | None = None
        self._done: str | None = None
        self._moving: np.ndarray | None = None  # (5,): the moving obstacle, if one is out

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        lay = self.layout
        self._t, self._done, self._moving, self._engine = 0.0, None, None, np.zeros(2)
        self._spawn_timer = rng.uniform(*lay.spawner.delay) if lay.spawner else 0.0
        initial = options.get("initial_state") if options else None
        if initial is not None:
            s = np.asarray(initial, dtype=float)
            if s.shape != (6,) or not np.all(np.isfinite(s)):
                raise ValueError(
                    f"options['initial_state']: expected 6 finite floats, got {initial!r}"
                )
            self.lander = PymunkLander(lay.ground_y, s)
            self._state = self.lander.state()
        else:
            x, y = rng.uniform(*lay.start.x), rng.uniform(*lay.start.y)
            self.lander = PymunkLander(lay.ground_y, np.array([x, y, 0.0, 0.0, 0.0, 0.0]))
            self.lander.push(tuple(rng.uniform(-INITIAL_RANDOM, INITIAL_RANDOM, 2)))
            self.lander.step()  # Gymnasium's settling step under the random push
            self._state = self.lander.state()
        self._spawn_if_due()
        self._prev_shaping = self._shaping(self._state)
        return self._state.astype(np.float32), self._info()

    def _shaping(self, s: np.ndarray) -> float:
        return float(shaping(s[0], s[2], self.finish_x, self.layout.bounds[0], DEFAULT_WEIGHTS))

    def _spawn_if_due(self) -> None:
        sp = self.layout.spawner
        if sp is None or self._moving is not None or self._spawn_timer > 0.0:
            return
        rng = self.np_random
        r, speed = rng.uniform(*sp.radius), rng.uniform(*sp.speed)
        x0, x1, _, y1 = self.layout.bounds
        y = float(np.clip(self._state[1], self.layout.ground_y + r, y1 - r))
        x, vx = (x1 + r, -speed) if sp.side == "right" else (x0 - r, speed)
        self._moving = np.array([x, y, r, vx, 0.0])

    def _advance_obstacles(self) -> None:
        m = self._moving
        if m is not None:
            m[0] += m[3] * DT
            x0, x1 = self.layout.bounds[:2]
            if m[0] + m[2] < x0 or m[0] - m[2] > x1:
                self._moving = None
                spawner = self.layout.spawner
                assert spawner is not None  # only a spawner's obstacle moves
                self._spawn_timer = self.np_random.uniform(*spawner.delay)
        else:
            self._spawn_timer -= DT
        self._spawn_if_due()

    def obstacles(self) -> np.ndarray:
        """Obstacles now, ``(k, 5)``: cx, cy, r, vx, vy."""
        if self._moving is None:
            return self._static.copy()
        return np.vstack([self._static, self._moving[None, :]])

    def _flying(self) -> PymunkLander:
        lander = self.lander
        assert lander is not None  # reset built it; callers run after reset
        return lander

    def _detect(self) -> str | None:
        s, (x0, x1, y0, y1) = self._state, self.layout.bounds
        hull = self._flying().hull_world()
        parts: list[Polygon] = [hull, *self._flying().legs_world()]
        for cx, cy, r, _, _ in self.obstacles().tolist():
            if math.hypot(cx - s[0], cy - s[1]) > r + LANDER_REACH:
                continue  # nothing of the lander can reach it
            if any(point_polygon_distance((cx, cy), part) <= r for part in parts):
                return "crash_obstacle"
        if any(y <= self.layout.ground_y + TOUCH_TOLERANCE for _, y in hull):
            return "crash_ground"
        if s[0] >= self.finish_x:
            return "success"
        if s[0] < x0 or s[0] > x1 or s[1] < y0 or s[1] > y1:
            return "out_of_bounds"
        return None

    def step(self, action: np.ndarray):
        """Advances 1/50 s (as :meth:`sasc.envs.LanderEnv.step`)."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action: expected 2 finite numbers, got {action!r}")
        if self.lander is None or self._done is not None:
            from sasc.errors import StateError

            raise StateError("step called before reset or after the episode ended")
        d = self.np_random.uniform(-1.0, 1.0, 2) / SCALE  # always drawn, as sasc-core
        disp = (float(d[0]), float(d[1])) if self.dispersion else (0.0, 0.0)
        self._engine = self.lander.fire_engines(np.clip(a, -1.0, 1.0), disp)
        self.lander.step()
        self._t += DT
        self._state = self.lander.state()
        self._advance_obstacles()
        outcome = self._detect()
        pot = self._shaping(self._state)
        reward = step_reward(pot, self._prev_shaping, self._engine, outcome, DEFAULT_WEIGHTS)
        self._prev_shaping = pot
        self._done = outcome
        return (
            self._state.astype(np.float32),
            float(reward),
            outcome is not None,
            False,
            self._info(),
        )

    def _info(self) -> dict[str, Any]:
        obstacles = self.obstacles()
        nearest, clearance = None, math.inf
        if len(obstacles):
            # The nearest by centre distance less radius, then its exact clearance.
            s = self._state
            k = int(
                np.argmin(
                    np.hypot(obstacles[:, 0] - s[0], obstacles[:, 1] - s[1]) - obstacles[:, 2]
                )
            )
            nearest = obstacles[k].copy()
            hull = self._flying().hull_world()
            clearance = point_polygon_distance((nearest[0], nearest[1]), hull) - nearest[2]
        lay = self.layout
        return {
            "outcome": self._done,
            "time": self._t,
            "obstacles": obstacles,
            "nearest_obstacle": nearest,
            "clearance": float(clearance),
            "leg_contacts": self._flying().leg_contacts(),
            "engine": self._engine.copy(),
            "safety_context": {
                "ground_y": float(lay.ground_y),
                "bounds": np.array(lay.bounds, dtype=float),
                "obstacles": obstacles.copy(),
            },
            "finish_x": self.finish_x,
            "layout": lay.name,
        }


#: Registered id per layout preset: ``sasc.envs.ENV_IDS``'s, ``PymunkLander`` for ``Lander``.
ENV_IDS = {k: v.replace("sasc/Lander", "sasc/PymunkLander") for k, v in RAPIER_ENV_IDS.items()}
#: Episode length of the registered ids (steps at 50 Hz), as the rapier ids.
MAX_EPISODE_STEPS = 3000

register_ids(ENV_IDS, "sasc.envs.pymunk_lander:PymunkLanderEnv", "layout", MAX_EPISODE_STEPS)


__all__ = ["ENV_IDS", "PymunkLander", "PymunkLanderEnv", "point_polygon_distance"]
