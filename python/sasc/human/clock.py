"""Clocks of a session: real time for people, simulated time for tests.

A session asks its clock for two things only: :meth:`tick` once per frame (which waits
until the frame's time is up) and :meth:`now` (monotonic seconds). Tests pass a
:class:`SimulatedClock`, so a whole trial takes as long as its computation, never as
long as the flight.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """What the session needs from a clock."""

    def tick(self, fps: float) -> float:
        """Wait until ``1 / fps`` s after the previous tick; return the frame time (ms)."""

    def now(self) -> float:
        """Monotonic time in seconds."""


class RealClock:
    """Wall-clock frame pacing through ``pygame.time.Clock`` (SDL's delay)."""

    def __init__(self) -> None:
        import pygame

        self._clock = pygame.time.Clock()

    def tick(self, fps: float) -> float:
        """Sleep out the rest of the frame; return the frame time (ms)."""
        return float(self._clock.tick(fps))

    def now(self) -> float:
        """``time.perf_counter()``."""
        return time.perf_counter()


class SimulatedClock:
    """A clock whose every tick takes exactly one frame, without sleeping."""

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)

    def tick(self, fps: float) -> float:
        """Advance by ``1 / fps`` s; return that in ms."""
        self._t += 1.0 / fps
        return 1000.0 / fps

    def now(self) -> float:
        """The simulated time."""
        return self._t


__all__ = ["Clock", "RealClock", "SimulatedClock"]
