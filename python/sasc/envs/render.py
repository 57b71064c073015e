"""Frames of the lander world drawn with PIL (no display needed)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

SKY = (12, 14, 32)
GROUND = (120, 118, 110)
FINISH = (40, 200, 80)
START = (90, 110, 170)
OBSTACLE = (200, 200, 205)
MOVING = (235, 150, 60)
HULL = (128, 102, 230)
HULL_EDGE = (77, 77, 128)
LEG = (128, 102, 230)
FLAME = (255, 190, 60)


class Renderer:
    """Draws frames of one layout at a fixed pixel scale.

    Args:
        bounds: World ``(x_min, x_max, y_min, y_max)`` in metres.
        ground_y: Ground height.
        finish_x: Finish line x.
        start: ``((x_lo, x_hi), (y_lo, y_hi))`` start region.
        px_per_m: Pixels per metre.
    """

    def __init__(
        self,
        bounds: tuple[float, float, float, float],
        ground_y: float,
        finish_x: float,
        start: tuple[tuple[float, float], tuple[float, float]],
        px_per_m: float = 20.0,
    ) -> None:
        self.bounds = bounds
        self.scale = px_per_m
        self.width = int(round((bounds[1] - bounds[0]) * px_per_m))
        self.height = int(round((bounds[3] - bounds[2]) * px_per_m))
        self.ground_y = ground_y
        self.finish_x = finish_x
        self.start = start
        self._background = self._draw_background()

    def to_px(self, x: float, y: float) -> tuple[float, float]:
        """World metres to image pixels (y down)."""
        return (
            (x - self.bounds[0]) * self.scale,
            (self.bounds[3] - y) * self.scale,
        )

    def _draw_background(self) -> Image.Image:
        img = Image.new("RGB", (self.width, self.height), SKY)
        d = ImageDraw.Draw(img)
        gx0, gy = self.to_px(self.bounds[0], self.ground_y)
        d.rectangle([0, gy, self.width, self.height], fill=GROUND)
        (sx0, sx1), (sy0, sy1) = self.start
        a, b = self.to_px(sx0, sy1), self.to_px(sx1, sy0)
        d.rectangle([a[0], a[1], b[0], b[1]], outline=START, width=2)
        fx, _ = self.to_px(self.finish_x, 0.0)
        d.line([fx, 0, fx, gy], fill=FINISH, width=3)
        return img

    def frame(self, scene: dict[str, Any]) -> np.ndarray:
        """Draws one frame.

        Args:
            scene: dict with ``hull`` (6, 2), ``legs`` (2, 4, 2), ``obstacles``
                (k, 5), ``engine`` (2,), ``hull_pose`` (x, y, angle).

        Returns:
            ``uint8`` array (height, width, 3).
        """
        img = self._background.copy()
        d = ImageDraw.Draw(img)
        for cx, cy, r, vx, vy in np.asarray(scene["obstacles"]).reshape(-1, 5):
            (x0, y0), (x1, y1) = self.to_px(cx - r, cy + r), self.to_px(cx + r, cy - r)
            moving = vx != 0.0 or vy != 0.0
            d.ellipse([x0, y0, x1, y1], fill=MOVING if moving else OBSTACLE)
        ox, oy, ang = scene["hull_pose"]
        main, side = scene["engine"]
        s, c = math.sin(ang), math.cos(ang)

        def body(px: float, py: float) -> tuple[float, float]:
            return self.to_px(ox + c * px - s * py, oy + s * px + c * py)

        if main > 0:
            length = 0.5 + 0.6 * main
            flame = [body(-0.15, -0.3), body(0.15, -0.3), body(0.0, -0.3 - length)]
            d.polygon(flame, fill=FLAME)
        if side != 0:
            # Side engines push the hull towards +x for side > 0: the flame
            # points the other way, from the upper-left side.
            sgn = 1.0 if side > 0 else -1.0
            base = -sgn * 0.57
            tipx = base - sgn * (0.3 + 0.3 * abs(side))
            flame = [body(base, 0.38), body(base, 0.55), body(tipx, 0.47)]
            d.polygon(flame, fill=FLAME)
        for leg in np.asarray(scene["legs"]):
            d.polygon([self.to_px(x, y) for x, y in leg], fill=LEG, outline=HULL_EDGE)
        d.polygon(
            [self.to_px(x, y) for x, y in np.asarray(scene["hull"])], fill=HULL, outline=HULL_EDGE
        )
        return np.asarray(img, dtype=np.uint8)
