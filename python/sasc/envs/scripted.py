"""A scripted pilot: a PD controller flying to the finish line at a height.

It stands in for a human operator until the study provides real ones: it
holds a cruise height and a cruise speed towards the finish line, and dodges
moving obstacles by changing height when one approaches.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sasc.envs.lander import GRAVITY

#: Main-engine vertical acceleration per unit power (m/s^2): 13 * (4 / 30) * 50 / 4.96 kg.
MAIN_ACCEL = 17.47


class ScriptedPilot:
    """PD pilot for :class:`sasc.envs.LanderEnv`.

    Args:
        height: Cruise height of the hull's centre of mass (m). The default 8.0
            is the centre of the passage gap in the presets.
        speed: Cruise speed towards the finish line (m/s).
        dodge: Whether to change height to let moving obstacles pass.
    """

    def __init__(self, height: float = 8.0, speed: float = 1.6, dodge: bool = True) -> None:
        if not (np.isfinite(height) and np.isfinite(speed)) or speed <= 0:
            raise ValueError(
                f"height, speed: expected finite values with speed > 0, got {height}, {speed}"
            )
        self.height = float(height)
        self.speed = float(speed)
        self.dodge = dodge

    def target_height(self, obs: np.ndarray, info: dict[str, Any]) -> float:
        """Cruise height, moved away from an approaching moving obstacle."""
        y_target = self.height
        if not self.dodge:
            return y_target
        x, y = float(obs[0]), float(obs[1])
        for cx, cy, r, vx, _vy in np.asarray(info.get("obstacles", np.zeros((0, 5)))).reshape(
            -1, 5
        ):
            approaching = vx != 0.0 and (cx - x) * vx < 0
            if approaching and abs(cx - x) < r + 12.0:
                margin = r + 2.0
                up, down = cy + margin, cy - margin
                ground = info["safety_context"]["ground_y"]
                ceiling = info["safety_context"]["bounds"][3]
                fits_down = down > ground + 1.5
                fits_up = up < ceiling - 1.5
                if fits_up and (y >= cy or not fits_down):
                    y_target = max(y_target, up)
                elif fits_down:
                    y_target = min(y_target, down)
        return y_target

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The action for one step.

        Args:
            obs: Observation ``[x, y, theta, vx, vy, omega]``.
            info: The env's info dict (uses ``obstacles``, ``safety_context``).

        Returns:
            ``float32`` action ``[main, side]`` in [-1, 1].
        """
        x, y, th, vx, vy, om = (float(v) for v in obs)
        y_t = self.target_height(obs, info)
        # Horizontal: tilt towards the velocity error (theta < 0 pushes +x).
        th_t = float(np.clip(-0.12 * (self.speed - vx), -0.3, 0.3))
        # Attitude: side > 0 turns clockwise (omega < 0).
        side = 6.0 * (th - th_t) + 2.5 * om
        side = float(np.clip(side, -1.0, 1.0)) if abs(side) > 0.2 else 0.0
        if 0.2 < abs(side) <= 0.5:
            side = 0.51 * np.sign(side)
        # Vertical: PD on height, thrust scaled by the tilt.
        acc = GRAVITY + 2.0 * np.clip(y_t - y, -3.0, 3.0) - 2.2 * vy
        power = acc / (MAIN_ACCEL * max(np.cos(th), 0.5))
        if power < 0.25:
            main = -1.0
        else:
            main = float(np.clip(2.0 * max(power, 0.5) - 1.0, 0.0, 1.0))
        return np.array([main, side], dtype=np.float32)
