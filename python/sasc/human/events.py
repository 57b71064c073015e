"""Where input events come from, and the per-trial log of them.

The session reads events through an :class:`EventSource`: :class:`PygameEvents` (the
real queue) or :class:`ScriptedEvents` (a test's script, told which screen is up), so
one code path handles a person and a test. :class:`InputLog` keeps every input event
with its time since the trial's flight began and the step it arrived in.
:class:`InterruptFlag` turns Ctrl-C (SIGINT) into an abort request the loops read.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from typing import Any, Protocol

#: Screens of a trial, in order (the phase an event source is asked for).
PHASES = ("ready", "countdown", "flight", "result", "break", "calibrate")
#: Reason stored for a trial aborted by Ctrl-C.
ABORT_INTERRUPT = "interrupt (Ctrl-C)"


class EventSource(Protocol):
    """Gives the pending input events of one frame."""

    def get(self, phase: str) -> list[Any]:
        """The events since the last call; ``phase`` names the screen that is up."""


class PygameEvents:
    """The pygame event queue."""

    def get(self, phase: str) -> list[Any]:
        """``pygame.event.get()``."""
        import pygame

        return pygame.event.get()


class ScriptedEvents:
    """Events from a script: ``script(phase, n)`` gives the events of the ``n``-th
    frame (0-based, counted per phase since it was last entered).

    Args:
        script: The script; returns a list of ``pygame.event.Event``.
    """

    def __init__(self, script: Callable[[str, int], list[Any]]) -> None:
        self._script = script
        self._phase: str | None = None
        self._n = 0
        #: Phases in the order they were entered (tests check the screens shown).
        self.phases: list[str] = []

    def get(self, phase: str) -> list[Any]:
        """The script's events for this frame of ``phase``."""
        if phase != self._phase:
            self._phase, self._n = phase, 0
            self.phases.append(phase)
        events = list(self._script(phase, self._n))
        self._n += 1
        return events


_LOGGED_ATTRS = ("key", "button", "axis", "value", "instance_id", "joy")


class InputLog:
    """Input events of one trial with timestamps (the ``events`` of the event file)."""

    def __init__(self) -> None:
        self.events: list[dict[str, Any]] = []

    def add(self, event: Any, t: float, step: int, phase: str) -> None:
        """Log one pygame event that arrived ``t`` s after the flight began (negative
        before it) during ``step`` of ``phase``; window and mouse noise is skipped."""
        import pygame

        if event.type in _SKIPPED_TYPES():
            return
        entry: dict[str, Any] = {
            "t": round(float(t), 6),
            "step": int(step),
            "phase": phase,
            "type": pygame.event.event_name(event.type),
        }
        for a in _LOGGED_ATTRS:
            if hasattr(event, a):
                v = getattr(event, a)
                entry[a] = v if isinstance(v, (int, float, str)) else str(v)
        if "key" in entry:
            entry["key_name"] = pygame.key.name(int(entry["key"]))
        self.events.append(entry)


def _SKIPPED_TYPES() -> frozenset[int]:  # noqa: N802 - a constant needing pygame
    import pygame

    # Window bookkeeping and pointer noise; focus changes and input stay in the log.
    names = (
        "MOUSEMOTION",
        "ACTIVEEVENT",
        "VIDEOEXPOSE",
        "VIDEORESIZE",
        "TEXTINPUT",
        "TEXTEDITING",
        "AUDIODEVICEADDED",
        "AUDIODEVICEREMOVED",
        "WINDOWSHOWN",
        "WINDOWHIDDEN",
        "WINDOWEXPOSED",
        "WINDOWMOVED",
        "WINDOWENTER",
        "WINDOWLEAVE",
        "WINDOWSIZECHANGED",
        "WINDOWRESIZED",
        "WINDOWTAKEFOCUS",
        "WINDOWDISPLAYCHANGED",
    )
    return frozenset(getattr(pygame, n) for n in names if hasattr(pygame, n))


class InterruptFlag:
    """While active, Ctrl-C (SIGINT) sets :attr:`reason` instead of raising.

    Only the main thread may install signal handlers; elsewhere this does nothing and
    Ctrl-C keeps its default behaviour.
    """

    def __init__(self) -> None:
        self.reason: str | None = None
        self._previous: Any = None

    def _handler(self, signum: int, frame: Any) -> None:
        self.reason = ABORT_INTERRUPT

    def __enter__(self) -> InterruptFlag:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    def take(self) -> str | None:
        """The pending reason (cleared)."""
        r, self.reason = self.reason, None
        return r


__all__ = [
    "ABORT_INTERRUPT",
    "PHASES",
    "EventSource",
    "InputLog",
    "InterruptFlag",
    "PygameEvents",
    "ScriptedEvents",
]
