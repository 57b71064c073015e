"""``sasc fly --calibrate``: find which gamepad axis fires which engine, and save it.

Three prompts, each answered by pressing any button on the pad while holding the stick:
push the main-engine stick fully forward; push the side-engine stick fully right; press
the button that should abort a trial. The axis that moved furthest from centre (at
least :data:`MIN_DEFLECTION`) and its sign are taken. The live value of every axis is
shown throughout, so a researcher sees a dead or drifting axis at once.
:class:`Calibration` is the pure state machine (fed pygame events);
:func:`run_calibration` shows it in a window.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sasc.human.devices import AXIS_RAW_MAX, AxisMap, Gamepad, save_axis_map

#: Smallest axis deflection accepted as "pushed" (fraction of full range).
MIN_DEFLECTION = 0.5
#: The prompts, in order.
STEPS = ("main", "side", "abort")
PROMPTS = {
    "main": "Push the MAIN-ENGINE stick fully forward, hold it, and press any button.",
    "side": "Push the SIDE-ENGINE stick fully to the right, hold it, and press any button.",
    "abort": "Press the button that should ABORT a trial.",
}


@dataclass
class Calibration:
    """Calibration state: live axes, the step, what was measured so far."""

    backend: str = "controller"
    axes: dict[int, float] = field(default_factory=dict)
    step: int = 0
    found: dict[str, int] = field(default_factory=dict)
    message: str = ""
    cancelled: bool = False

    @property
    def done(self) -> bool:
        """Whether every step is answered."""
        return self.step >= len(STEPS)

    @property
    def prompt(self) -> str:
        """What the person is asked to do now."""
        return "Done." if self.done else PROMPTS[STEPS[self.step]]

    def handle_event(self, event: Any) -> None:
        """Feed one pygame event."""
        import pygame

        t = event.type
        controller = self.backend == "controller"
        if t == pygame.QUIT or (t == pygame.KEYDOWN and event.key == pygame.K_ESCAPE):
            self.cancelled = True
        elif controller and t == pygame.CONTROLLERAXISMOTION:
            self.axes[int(event.axis)] = float(event.value) / AXIS_RAW_MAX
        elif not controller and t == pygame.JOYAXISMOTION:
            self.axes[int(event.axis)] = float(event.value)
        elif (controller and t == pygame.CONTROLLERBUTTONDOWN) or (
            not controller and t == pygame.JOYBUTTONDOWN
        ):
            self._answer(int(event.button))

    def _answer(self, button: int) -> None:
        if self.done:
            return
        name = STEPS[self.step]
        if name == "abort":
            self.found["abort_button"] = button
            self.step += 1
            return
        taken = {self.found.get("main_axis")}
        candidates = {a: v for a, v in self.axes.items() if a not in taken}
        if not candidates or max(abs(v) for v in candidates.values()) < MIN_DEFLECTION:
            self.message = "No stick is pushed far enough; push it fully and press again."
            return
        axis = max(candidates, key=lambda a: abs(candidates[a]))
        self.found[f"{name}_axis"] = axis
        self.found[f"{name}_sign"] = 1 if candidates[axis] > 0 else -1
        self.message = f"{name} engine: axis {axis}, sign {self.found[f'{name}_sign']:+d}"
        self.step += 1

    def axis_map(self) -> AxisMap:
        """The measured map (only once :attr:`done`)."""
        if not self.done:
            raise RuntimeError("calibration is not finished")
        return AxisMap(**self.found, backend=self.backend)


def run_calibration(path: str | Path, pad: Gamepad, screen, events, clock) -> AxisMap | None:
    """Show the calibration window until done or cancelled; save and return the map.

    Args:
        path: Where to write the axis map (JSON).
        pad: The opened gamepad.
        screen: A :class:`~sasc.human.screens.Screen`.
        events: An event source.
        clock: A clock.

    Returns:
        The saved map, or ``None`` when cancelled (Escape, window close).
    """
    cal = Calibration(pad.backend)
    screen.set_title(f"sasc gamepad calibration | {pad.name} ({pad.backend})")
    while not (cal.done or cal.cancelled):
        for e in events.get("calibrate"):
            cal.handle_event(e)
        live = [
            f"axis {a}: {v:+.2f}  " + "#" * int(abs(v) * 20) for a, v in sorted(cal.axes.items())
        ]
        screen.draw_panel(
            f"Step {min(cal.step + 1, len(STEPS))} of {len(STEPS)}",
            [cal.prompt, cal.message, "", *(live or ["(move a stick to see its axes)"])],
            footer="Escape cancels",
        )
        clock.tick(30)
    if cal.cancelled:
        return None
    m = cal.axis_map()
    save_axis_map(path, m)
    return m


__all__ = ["MIN_DEFLECTION", "PROMPTS", "STEPS", "Calibration", "run_calibration"]
