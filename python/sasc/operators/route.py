"""An operator's intent: the route it means to fly to the finish line.

A route is a piecewise-linear height profile ``y(x)`` from the start to past the
finish line. Static obstacles shape it: where they stand, the route passes through
the free vertical interval (between the ground, the obstacles and the ceiling) that is
nearest the operator's preferred cruise height — in the passage layout that is the gap.
Moving obstacles are not planned for here; the operator dodges them as they come
(see :mod:`sasc.operators.simulated`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Route:
    """Waypoints ``(x, y)`` sorted by ``x``; ``y`` is linear between them, flat outside."""

    xs: tuple[float, ...]
    ys: tuple[float, ...]

    def height(self, x: float) -> tuple[float, float]:
        """Target height and slope ``dy/dx`` of the route at ``x``."""
        xs, ys = self.xs, self.ys
        if x <= xs[0]:
            return ys[0], 0.0
        for i in range(1, len(xs)):
            if x < xs[i]:
                slope = (ys[i] - ys[i - 1]) / (xs[i] - xs[i - 1])
                return ys[i - 1] + slope * (x - xs[i - 1]), slope
        return ys[-1], 0.0


def _free_intervals(
    x: float, circles: list[tuple[float, float, float]], lo: float, hi: float, margin: float
) -> list[tuple[float, float]]:
    """Vertical intervals at ``x`` in ``[lo, hi]`` clear of every circle by ``margin``."""
    blocked = []
    for cx, cy, r in circles:
        re = r + margin
        dx = x - cx
        if abs(dx) < re:
            h = math.sqrt(re * re - dx * dx)
            blocked.append((cy - h, cy + h))
    blocked.sort()
    free, cur = [], lo
    for b0, b1 in blocked:
        if b0 > cur:
            free.append((cur, min(b0, hi)))
        cur = max(cur, b1)
        if cur >= hi:
            break
    if cur < hi:
        free.append((cur, hi))
    return [(a, b) for a, b in free if b > a]


def plan_route(
    x0: float,
    finish_x: float,
    ground_y: float,
    ceiling_y: float,
    cruise_height: float,
    static_circles: list[tuple[float, float, float]],
    margin: float,
    lead: float = 2.0,
    aim_offset: float = 0.0,
) -> Route:
    """Plan a height profile from ``x0`` across ``finish_x``.

    Args:
        x0: Start x (m).
        finish_x: Finish line x (m).
        ground_y: Ground height (m).
        ceiling_y: Highest height the operator will fly at (m).
        cruise_height: Preferred height above the ground (m).
        static_circles: Static obstacles ``(cx, cy, r)``.
        margin: Clearance the operator wants from obstacle surfaces (m).
        lead: How far before/after an obstacle the route is already at its height (m).
        aim_offset: The operator's aiming error through a gap (m, signed).

    Returns:
        The route.
    """
    h = min(max(ground_y + cruise_height, ground_y + 1.5), ceiling_y - 1.0)
    pts: list[tuple[float, float]] = [(x0, h)]
    # Group obstacles whose x-spans overlap: they form one passage.
    groups: list[list[tuple[float, float, float]]] = []
    for c in sorted(static_circles):
        if groups and c[0] - c[2] - margin < max(g[0] + g[2] for g in groups[-1]) + margin:
            groups[-1].append(c)
        else:
            groups.append([c])
    lo, hi = ground_y + 1.0, ceiling_y - 0.5
    for g in groups:
        x_a = min(cx - r for cx, _, r in g)
        x_b = max(cx + r for cx, _, r in g)
        if x_b < x0 or x_a > finish_x + lead:
            continue
        # The tightest x of the group decides the height: sample its span.
        best = None
        for k in range(9):
            x_k = x_a + (x_b - x_a) * k / 8.0
            ivs = _free_intervals(x_k, g, lo, hi, 0.0)
            if not ivs:
                continue
            iv = min(
                ivs,
                key=lambda ab: 0.0 if ab[0] <= h <= ab[1] else min(abs(h - ab[0]), abs(h - ab[1])),
            )
            width = iv[1] - iv[0]
            if best is None or width < best[1] - best[0]:
                best = iv
        if best is None:
            continue
        half = 0.5 * (best[1] - best[0])
        m = min(margin, half)
        y = min(max(h, best[0] + m), best[1] - m) + aim_offset * min(1.0, half)
        pts.append((x_a - lead, y))
        pts.append((x_b + lead, y))
    pts.append((max(finish_x + 5.0, pts[-1][0] + 1.0), h))
    pts.sort()
    xs: list[float] = []
    ys: list[float] = []
    for x, y in pts:
        if xs and x <= xs[-1] + 1e-6:
            continue
        xs.append(x)
        ys.append(y)
    return Route(tuple(xs), tuple(ys))


__all__ = ["Route", "plan_route"]
