"""Randomised sasc layouts from a seeded generator (worlds the defaults were not tuned on).

Every layout is a valid :class:`sasc.envs.Layout` in the presets' 40 x 20 m world
(ground at y = 1, finish line at x = 34): a passage of two static circles with a
vertical gap of 2.2-4 m somewhere between x = 16 and 26 (its height and the circles'
radii drawn; the radii are large enough that the gap is the only way through), in half
of the layouts a spawner of moving circles crossing at 1-4.5 m/s, and a start region
drawn around x = 4-8, y = 7-12. Layout ``i`` of seed ``s`` depends only on ``(s, i)``.

The sasc layout format spawns one moving obstacle at a time, so "1-3 moving obstacles"
is represented as the spawner's pause: 1-3 circles cross the world during a 30 s
flight (docs/worlds.md).
"""

from __future__ import annotations

import numpy as np

from sasc.envs.layout import Layout, Obstacle, Spawner, StartRegion
from sasc.errors import InvalidArgumentError, SascError

#: Ranges the generator draws from (m, m/s).
GAP_RANGE = (2.2, 4.0)
PASSAGE_X_RANGE = (16.0, 26.0)
GAP_CENTRE_RANGE = (6.0, 14.0)
SPEED_RANGE = (1.0, 4.5)
MOVING_RADIUS_RANGE = (0.8, 1.6)
MOVING_COUNT_RANGE = (1, 3)
START_X_RANGE = (4.0, 8.0)
START_Y_RANGE = (7.0, 12.0)
#: Share of layouts with a moving-obstacle spawner.
SPAWNER_SHARE = 0.5
#: The presets' world.
BOUNDS = (0.0, 40.0, 0.0, 20.0)
GROUND_Y = 1.0
FINISH_X = 34.0
#: The flight time over which the spawner's pause lets 1-3 circles cross (s).
FLIGHT_S = 30.0
_MAX_TRIES = 100


def _draw(rng: np.random.Generator, name: str) -> Layout:
    gap = rng.uniform(*GAP_RANGE)
    yc = rng.uniform(*GAP_CENTRE_RANGE)
    px = rng.uniform(*PASSAGE_X_RANGE)
    # Radii that close the space below and above the gap (the circles reach past the
    # ground and the ceiling), plus a random excess.
    need_low = (yc - gap / 2 - GROUND_Y) / 2
    need_high = (BOUNDS[3] - yc - gap / 2) / 2
    r_low = need_low + rng.uniform(0.2, 2.0)
    r_high = need_high + rng.uniform(0.2, 2.0)
    obstacles = (
        Obstacle(center=(px, yc - gap / 2 - r_low), radius=r_low),
        Obstacle(center=(px, yc + gap / 2 + r_high), radius=r_high),
    )
    spawner = None
    if rng.random() < SPAWNER_SHARE:
        lo = rng.uniform(SPEED_RANGE[0], SPEED_RANGE[1] - 0.5)
        hi = rng.uniform(lo + 0.5, SPEED_RANGE[1])
        r0 = rng.uniform(MOVING_RADIUS_RANGE[0], MOVING_RADIUS_RANGE[1] - 0.2)
        count = int(rng.integers(MOVING_COUNT_RANGE[0], MOVING_COUNT_RANGE[1] + 1))
        # One crossing of the 40 m world takes about 40 / speed s; the pause fills
        # the rest of the flight so that `count` circles cross in FLIGHT_S.
        crossing = (BOUNDS[1] - BOUNDS[0]) / ((lo + hi) / 2)
        pause = max(0.0, FLIGHT_S / count - crossing)
        spawner = Spawner(
            radius=(r0, r0 + 0.2),
            speed=(lo, hi),
            side="right",
            delay=(0.5 * pause, 1.5 * pause),
        )
    sx, sy = rng.uniform(*START_X_RANGE), rng.uniform(*START_Y_RANGE)
    return Layout(
        bounds=BOUNDS,
        ground_y=GROUND_Y,
        finish_x=FINISH_X,
        start=StartRegion(x=(sx - 0.5, sx + 0.5), y=(sy - 0.5, sy + 0.5)),
        obstacles=obstacles,
        spawner=spawner,
        name=name,
    )


def random_layout(seed: int, index: int = 0) -> Layout:
    """Layout ``index`` of generator seed ``seed`` (validated by the Rust core).

    Args:
        seed: Generator seed (>= 0).
        index: Which layout of that seed (>= 0).

    Returns:
        The layout, named ``"random-<seed>-<index>"``.
    """
    for name, v in (("seed", seed), ("index", index)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 0:
            raise InvalidArgumentError(f"{name} must be a non-negative integer, got {v!r}")
    rng = np.random.default_rng([int(seed), int(index)])
    name = f"random-{seed}-{index}"
    for _ in range(_MAX_TRIES):
        layout = _draw(rng, name)
        try:
            layout.validate()
        except SascError:
            continue  # e.g. a circle too close to the start region: draw again
        return layout
    raise RuntimeError(f"no valid layout for seed {seed}, index {index} in {_MAX_TRIES} draws")


def random_layouts(n: int, seed: int) -> list[Layout]:
    """The first ``n`` layouts of generator seed ``seed``."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidArgumentError(f"n must be a positive integer, got {n!r}")
    return [random_layout(seed, i) for i in range(n)]


def _gap(layout: Layout) -> tuple[float, float]:
    if len(layout.obstacles) != 2:
        raise InvalidArgumentError(f"layout must have two circles, got {len(layout.obstacles)}")
    low, high = sorted(layout.obstacles, key=lambda o: o.center[1])
    return low.center[1] + low.radius, high.center[1] - high.radius


def gap_width(layout: Layout) -> float:
    """The vertical gap (m) between a two-circle layout's circles."""
    bottom, top = _gap(layout)
    return top - bottom


def gap_centre(layout: Layout) -> float:
    """The height (m) of the middle of a two-circle layout's gap."""
    bottom, top = _gap(layout)
    return (bottom + top) / 2


__all__ = ["GAP_RANGE", "SPEED_RANGE", "gap_centre", "gap_width", "random_layout", "random_layouts"]
