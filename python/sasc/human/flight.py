"""One trial flown by a person: ready screen, countdown, real-time flight, recording.

:func:`fly_trial` shows the ready screen (task and controls) until any key or button,
counts 3-2-1 with the lander frozen at its start state, then flies the env at its own
rate (:data:`~sasc.operators.base.DT`, 50 FPS) with the HUD, and returns the outcome,
the trajectory arrays of CONTRACTS.md and the trial's input log. Escape, closing the
window, Ctrl-C, the gamepad's abort button and unplugging the pad end the flight as
:data:`ABORTED`. The result screen comes after the caller has stored the trial
(:func:`wait_for_input`), so nothing is lost if the window is closed there.
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sasc.envs.lander import FPS
from sasc.human.clock import Clock
from sasc.human.events import EventSource, InputLog, InterruptFlag
from sasc.human.screens import Hud, ModeIndicator, Screen
from sasc.operators.base import DT
from sasc.operators.episode import TrajectoryRecorder, max_steps
from sasc.operators.human import HumanOperator
from sasc.study.outcomes import ABORTED, TIMEOUT

#: Seconds of the 3-2-1 countdown.
COUNTDOWN_S = 3
#: Most env steps one frame may take to catch up with the wall clock (below 10 FPS of
#: drawing the flight itself slows down rather than jump).
MAX_CATCHUP_STEPS = 5
#: Frame rate of the text screens (they only wait for input).
SCREEN_FPS = 30
#: Seconds the result and break screens ignore keys and buttons.
SCREEN_GUARD_S = 0.5


def now_iso() -> str:
    """Wall-clock time now, UTC, ISO 8601 with milliseconds."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")


def is_start_input(event: Any) -> bool:
    """Whether ``event`` is the "any key / button" that starts or continues."""
    import pygame

    return event.type in (pygame.KEYDOWN, pygame.JOYBUTTONDOWN, pygame.CONTROLLERBUTTONDOWN)


@dataclass
class TrialIO:
    """The person's side of a trial: window, input, clock, Ctrl-C flag, operator."""

    screen: Screen
    events: EventSource
    clock: Clock
    interrupt: InterruptFlag
    operator: HumanOperator
    log: InputLog = field(default_factory=InputLog)
    #: Flight time of the step events arrive in (negative before the flight).
    t_flight: float = 0.0
    step: int = 0

    def poll(self, phase: str) -> list[Any]:
        """This frame's events: logged, fed to the operator; Ctrl-C becomes an abort."""
        evs = self.events.get(phase)
        for e in evs:
            self.log.add(e, self.t_flight, self.step, phase)
            self.operator.handle_event(e)
        reason = self.interrupt.take()
        if reason is not None:
            self.operator.abort_reason = self.operator.abort_reason or reason
        return evs


def wait_for_input(
    io: TrialIO, phase: str, draw: Callable[[], None], ignore_s: float = 0.0
) -> str | None:
    """Show ``draw`` until any key or button; return ``None``, or the abort reason
    when the person quit instead (Escape, window close, Ctrl-C, abort button).

    Args:
        io: Window, input, clock, operator.
        phase: Name of the screen (for the event source and the log).
        draw: Draws the screen; it is static, so redrawn only after events (e.g. the
            window was exposed).
        ignore_s: Keys and buttons in the first ``ignore_s`` seconds do not continue
            (a key still being hammered as the flight ends must not skip the result).
    """
    io.operator.abort_reason = None
    evs: list[Any] = [None]
    t0 = io.clock.now()
    while True:
        if evs:
            draw()
        evs = io.poll(phase)
        if io.operator.abort_reason is not None:
            return io.operator.abort_reason
        if any(is_start_input(e) for e in evs) and io.clock.now() - t0 >= ignore_s:
            return None
        io.clock.tick(SCREEN_FPS)


@dataclass
class FlightResult:
    """What :func:`fly_trial` returns.

    Attributes:
        outcome: env outcome, ``"timeout"``, or ``"aborted"``; ``None`` when the person
            quit at the ready screen (nothing was flown: store nothing).
        abort_reason: why it was aborted, else ``None``.
        trajectory: CONTRACTS.md arrays (with the env's rewards) plus ``clearance``
            (T+1,), as :class:`~sasc.operators.episode.TrajectoryRecorder` records them.
        frame_times_ms: wall time of each flight frame.
        steps_per_frame: env steps of each frame (1 unless a slow frame was caught up).
        wall_clock: ISO timestamps of the trial's screens.
    """

    outcome: str | None
    abort_reason: str | None
    trajectory: dict[str, np.ndarray] | None
    frame_times_ms: list[float]
    steps_per_frame: list[int]
    wall_clock: dict[str, str]


@dataclass(frozen=True)
class TrialView:
    """How the trial is presented: names on the screens, indicator on or off."""

    env_name: str
    paradigm: str
    label: str
    controls: list[str]
    show_mode: bool = True


def fly_trial(env: Any, io: TrialIO, seed: int, max_time_s: float, view: TrialView) -> FlightResult:
    """Fly one trial of ``env`` (a sasc env, ``render_mode="rgb_array"``, optionally
    under ``SharedControl``) with the ready screen, countdown and HUD.

    Args:
        env: The env.
        io: Window, input, clock and operator.
        seed: Episode seed (the same start as the simulated study's trial).
        max_time_s: Time limit (s); the trial ends as ``"timeout"`` after it.
        view: Names and options of the screens.

    Returns:
        A :class:`FlightResult`.
    """
    from sasc.human.screens import TASK_LINES

    n_max = max_steps(max_time_s)
    wall = {"ready_shown": now_iso()}
    obs, info = env.reset(seed=int(seed))
    io.operator.reset(info)
    frame0 = env.render()
    shared = view.paradigm == "shared"
    hud_mode = "accepted" if (shared and view.show_mode) else None
    io.t_flight, io.step = -float(COUNTDOWN_S), 0

    def hud(t: float, mode: str | None) -> Hud:
        par = view.paradigm if view.show_mode else ""
        return Hud(t, max_time_s, view.env_name, par, mode, view.label)

    def ready() -> None:
        io.screen.draw_world(frame0)
        io.screen.draw_hud(hud(0.0, hud_mode))
        io.screen.draw_panel(
            view.label,
            [*TASK_LINES, "", "Controls:", *view.controls],
            footer="Press any key / button to start",
        )

    reason = wait_for_input(io, "ready", ready)
    if reason is not None:
        return FlightResult(None, reason, None, [], [], wall)

    # Countdown with the lander frozen at its start; held keys are already tracked.
    wall["countdown_start"] = now_iso()
    io.operator.abort_reason = None
    t0 = io.clock.now()
    shown: str | None = ""  # the countdown digit, then the HUD's mode label (None: none)
    while (left := COUNTDOWN_S - (io.clock.now() - t0)) > 1e-9:
        io.t_flight = -left
        if (digit := str(math.ceil(left - 1e-9))) != shown:  # redraw once per second
            io.screen.draw_world(frame0)
            io.screen.draw_hud(hud(0.0, hud_mode))
            io.screen.draw_panel(view.label, [], big=digit)
            shown = digit
        io.poll("countdown")
        if io.operator.abort_reason is not None:
            break
        io.clock.tick(FPS)

    rec = TrajectoryRecorder(n_max, obs, info)
    indicator = ModeIndicator()
    frame_ms: list[float] = []
    steps_per_frame: list[int] = []
    outcome: str | None = None
    wall["flight_start"] = now_iso()
    t_start = io.clock.now()
    while rec.n < n_max and io.operator.abort_reason is None:
        io.t_flight, io.step = rec.n * DT, rec.n
        io.poll("flight")
        if io.operator.abort_reason is not None:
            break
        # Real time: step as often as the wall clock demands (a slow frame is caught
        # up with the input held, up to MAX_CATCHUP_STEPS), then draw once.
        due = int((io.clock.now() - t_start) / DT + 1e-6) + 1
        n_steps = min(max(due - rec.n, 1), MAX_CATCHUP_STEPS, n_max - rec.n)
        a = io.operator.command()
        for _ in range(n_steps):
            obs, reward, terminated, truncated, info = env.step(a)
            mode = rec.add(a, obs, float(reward), info)
            shown = indicator.update(mode, rec.t[rec.n]) if hud_mode is not None else None
            if terminated or truncated:
                outcome = info.get("outcome")
                break
        io.screen.draw_flight(env.render(), hud(rec.t[rec.n], shown))
        frame_ms.append(io.clock.tick(FPS))
        steps_per_frame.append(n_steps)
        if outcome is not None:
            break
    wall["flight_end"] = now_iso()
    io.operator.end_trial(outcome)
    traj = rec.finish(outcome)  # aborted or timed out: the last step is a truncation
    reason = io.operator.abort_reason
    if reason is not None:
        outcome = ABORTED
    elif outcome is None:
        outcome = TIMEOUT
    return FlightResult(outcome, reason, traj, frame_ms, steps_per_frame, wall)


__all__ = [
    "COUNTDOWN_S",
    "FPS",
    "SCREEN_GUARD_S",
    "FlightResult",
    "TrialIO",
    "TrialView",
    "fly_trial",
    "is_start_input",
    "now_iso",
    "wait_for_input",
]
