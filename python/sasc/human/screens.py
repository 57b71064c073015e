"""What a person sees: the flight with its HUD, and the text screens around it.

The window is the env's rendered world (``render_mode="rgb_array"``) under a HUD strip
of :data:`HUD_HEIGHT` pixels: elapsed and limit time, env, paradigm and the mode
indicator. The indicator shows the most severe intervention of the partner in the last
:data:`MODE_HOLD_S` seconds (replaced over blocked), so a mode that flips every frame
stays readable. Blinded studies turn it off (``show_mode=False``), which also hides the
paradigm name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: Height of the HUD strip above the world (px).
HUD_HEIGHT = 48
#: How long the mode indicator keeps showing an intervention after it ended (s).
MODE_HOLD_S = 0.6
#: Indicator colours (the pixel tests read these).
MODE_COLOURS = {
    "accepted": (60, 70, 90),
    "blocked": (235, 165, 30),
    "replaced": (215, 45, 45),
}
#: Indicator text per mode.
MODE_TEXT = {"accepted": "you fly", "blocked": "PARTNER BLOCKED", "replaced": "PARTNER REPLACED"}
HUD_BG = (20, 22, 40)
TEXT = (235, 235, 240)
DIM = (160, 165, 185)
PANEL = (10, 12, 28)
#: Indicator box inside the HUD strip: (right margin, top, width, height).
_INDICATOR = (8, 6, 230, HUD_HEIGHT - 12)
PARADIGM_NAMES = {"user": "user-only control", "shared": "shared control"}
OUTCOME_TEXT = {
    "success": "Success: you crossed the finish line",
    "crash_ground": "Crash: the lander hit the ground",
    "crash_obstacle": "Crash: the lander hit an obstacle",
    "out_of_bounds": "Out of bounds: the lander left the world",
    "timeout": "Time is up",
    "aborted": "Trial aborted",
}
TASK_LINES = (
    "Fly the lander from the blue start box across the green finish line",
    "on the right. Do not touch the ground, the obstacles or the world's edges.",
    "How you get there is up to you.",
)


class ModeIndicator:
    """The mode shown: the most severe intervention within the hold time."""

    _SEVERITY = ("replaced", "blocked")

    def __init__(self, hold_s: float = MODE_HOLD_S) -> None:
        self.hold_s = float(hold_s)
        self._last: dict[str, float] = {}

    def update(self, mode: str, t: float) -> str:
        """Record the mode of the step at time ``t`` (s); return the mode to show."""
        if mode in self._SEVERITY:
            self._last[mode] = t
        for m in self._SEVERITY:
            if m in self._last and t - self._last[m] < self.hold_s:
                return m
        return "accepted"


def indicator_rect(width: int) -> tuple[int, int, int, int]:
    """The indicator box ``(x, y, w, h)`` in a window ``width`` px wide."""
    margin, top, w, h = _INDICATOR
    return (width - margin - w, top, w, h)


@dataclass(frozen=True)
class Hud:
    """What the HUD shows in one frame."""

    elapsed_s: float
    limit_s: float
    env_name: str
    paradigm: str
    mode: str | None  # None: no indicator (user-only, or blinded)
    label: str = ""


class Screen:
    """The pygame window (or any surface, for tests).

    Args:
        title: Window title.
        surface: Draw on this surface instead of opening a window.
    """

    def __init__(self, title: str = "sasc", surface: Any = None) -> None:
        import pygame

        pygame.display.init()
        pygame.font.init()
        self._own_window = surface is None
        self.surface = surface
        self.title = ""
        self.set_title(title)
        self._fonts: dict[int, Any] = {}
        self._panel: Any = None

    def font(self, size: int) -> Any:
        import pygame

        if size not in self._fonts:
            self._fonts[size] = pygame.font.Font(None, size)
        return self._fonts[size]

    def set_title(self, title: str) -> None:
        """Name the window (study, participant, trial)."""
        import pygame

        self.title = title
        if self._own_window:
            pygame.display.set_caption(title)

    def ensure_size(self, width: int, height: int) -> None:
        """Make the window ``width`` x ``height`` (world + HUD)."""
        import pygame

        if self.surface is not None and self.surface.get_size() == (width, height):
            return
        if self._own_window:
            self.surface = pygame.display.set_mode((width, height))
            pygame.display.set_caption(self.title)
        else:
            self.surface = pygame.Surface((width, height))

    def flip(self) -> None:
        """Show what was drawn."""
        import pygame

        if self._own_window:
            pygame.display.flip()

    def _text(self, text: str, size: int, pos: tuple[int, int], colour=TEXT, centre=False) -> None:
        img = self.font(size).render(text, True, colour)
        x, y = pos
        if centre:
            x -= img.get_width() // 2
        self.surface.blit(img, (x, y))

    def draw_world(self, frame: np.ndarray) -> None:
        """Blit an env frame (H, W, 3) below the HUD strip."""
        import pygame

        h, w = frame.shape[:2]
        self.ensure_size(w, h + HUD_HEIGHT)
        img = pygame.image.frombuffer(np.ascontiguousarray(frame).tobytes(), (w, h), "RGB")
        self.surface.blit(img, (0, HUD_HEIGHT))

    def draw_hud(self, hud: Hud) -> None:
        """Draw the HUD strip."""
        import pygame

        w = self.surface.get_width()
        self.surface.fill(HUD_BG, (0, 0, w, HUD_HEIGHT))
        self._text(f"{hud.elapsed_s:5.1f} / {hud.limit_s:.0f} s", 30, (10, 13))
        par = PARADIGM_NAMES.get(hud.paradigm, hud.paradigm)
        info = f"{hud.env_name}  |  {par}" if par else hud.env_name
        self._text(info, 24, (150, 9))
        if hud.label:
            self._text(hud.label, 20, (150, 29), DIM)
        if hud.mode is not None:
            rect = indicator_rect(w)
            pygame.draw.rect(self.surface, MODE_COLOURS[hud.mode], rect, border_radius=6)
            self._text(MODE_TEXT[hud.mode], 26, (rect[0] + rect[2] // 2, rect[1] + 9), centre=True)

    def draw_flight(self, frame: np.ndarray, hud: Hud) -> None:
        """One flight frame: world and HUD, shown."""
        self.draw_world(frame)
        self.draw_hud(hud)
        self.flip()

    def draw_panel(self, heading: str, lines: list[str], footer: str = "", big: str = "") -> None:
        """A text panel over the current picture (the world stays visible around it)."""
        import pygame

        if self.surface is None:
            self.ensure_size(800, 400 + HUD_HEIGHT)
        w, h = self.surface.get_size()
        size = (w - 80, h - HUD_HEIGHT - 16)  # below the HUD, which stays readable
        if self._panel is None or self._panel.get_size() != size:
            self._panel = pygame.Surface(size, pygame.SRCALPHA)
            self._panel.fill((*PANEL, 225))
        self.surface.blit(self._panel, (40, HUD_HEIGHT + 8))
        cx, y = w // 2, HUD_HEIGHT + 16
        self._text(heading, 36, (cx, y), centre=True)
        y += 44
        if big:
            self._text(big, 120, (cx, y + 20), centre=True)
            y += 140
        for line in lines:
            self._text(line, 24, (70, y))
            y += 24
        if footer:
            self._text(footer, 28, (cx, h - 50), (250, 220, 120), centre=True)
        self.flip()


__all__ = [
    "HUD_HEIGHT",
    "MODE_COLOURS",
    "MODE_HOLD_S",
    "OUTCOME_TEXT",
    "PARADIGM_NAMES",
    "TASK_LINES",
    "Hud",
    "ModeIndicator",
    "Screen",
    "indicator_rect",
]
