"""Rendered frames (pixels of the surface, no display): the HUD is drawn, and the mode
indicator changes colour when the allocator blocks or replaces the person's input."""

from __future__ import annotations

import numpy as np
import pygame
from sasc.human.clock import SimulatedClock
from sasc.human.events import InterruptFlag, ScriptedEvents
from sasc.human.flight import TrialIO, TrialView, fly_trial
from sasc.human.screens import (
    HUD_BG,
    HUD_HEIGHT,
    MODE_COLOURS,
    MODE_HOLD_S,
    Hud,
    ModeIndicator,
    Screen,
    indicator_rect,
)
from sasc.operators.human import HumanOperator
from sasc.operators.trial import make_env


class RecordingScreen(Screen):
    """Samples the indicator's pixel (left edge, clear of its text) at every flip."""

    def __init__(self) -> None:
        super().__init__("test", surface=pygame.Surface((8, 8)))
        self.samples: list[tuple[int, int, int]] = []

    def flip(self) -> None:
        x, y, _, h = indicator_rect(self.surface.get_width())
        self.samples.append(tuple(self.surface.get_at((x + 3, y + h // 2)))[:3])


def test_indicator_holds_the_most_severe_recent_intervention():
    ind = ModeIndicator()
    assert ind.update("accepted", 0.0) == "accepted"
    assert ind.update("blocked", 1.0) == "blocked"
    assert ind.update("replaced", 1.02) == "replaced"
    assert ind.update("blocked", 1.04) == "replaced"  # flicker stays readable
    assert ind.update("accepted", 1.02 + MODE_HOLD_S - 0.01) == "replaced"
    assert ind.update("accepted", 1.04 + MODE_HOLD_S) == "accepted"


def test_hud_draws_time_and_indicator():
    pygame.display.init()
    screen = Screen("t", surface=pygame.Surface((8, 8)))
    frame = np.zeros((400, 800, 3), dtype=np.uint8)
    frame[:] = (12, 14, 32)
    for mode in ("accepted", "blocked", "replaced", None):
        screen.draw_flight(frame, Hud(3.2, 60.0, "Environment 3", "shared", mode))
        x, y, _, h = indicator_rect(800)
        want = HUD_BG if mode is None else MODE_COLOURS[mode]
        assert tuple(screen.surface.get_at((x + 3, y + h // 2)))[:3] == want
    assert screen.surface.get_size() == (800, 400 + HUD_HEIGHT)
    hud = pygame.surfarray.array3d(screen.surface)[:, :HUD_HEIGHT]
    assert (hud > 200).all(axis=2).sum() > 100  # white text: the elapsed time and names
    assert tuple(screen.surface.get_at((400, HUD_HEIGHT + 10)))[:3] == (12, 14, 32)


def script(phase, n):
    """Start at once; hold the main engine from the first flight frame (the lander
    climbs freely, then the partner stops it at the top of the world)."""
    if (phase, n) in (("ready", 0), ("flight", 0)):
        key = pygame.K_SPACE if phase == "ready" else pygame.K_UP
        return [pygame.event.Event(pygame.KEYDOWN, key=key)]
    return []


def fly_passage(show_mode: bool):
    """A shared-control flight in Environment 3 with the main engine held."""
    pygame.display.init()
    screen = RecordingScreen()
    io = TrialIO(
        screen,
        ScriptedEvents(script),
        SimulatedClock(),
        InterruptFlag(),
        HumanOperator(),
    )
    env = make_env("passage", "shared", {"env_kwargs": {"render_mode": "rgb_array"}})
    view = TrialView("Environment 3", "shared", "Trial 1 of 1", [], show_mode)
    n_before = len(screen.samples)
    result = fly_trial(env, io, seed=3, max_time_s=2.0, view=view)
    env.close()
    return result, screen.samples[n_before:][-len(result.trajectory["mode"]) :]


def test_mode_indicator_follows_the_allocator_in_a_real_flight():
    result, samples = fly_passage(show_mode=True)
    mode = result.trajectory["mode"]
    first = int(np.flatnonzero(mode)[0])  # the first step the partner intervened
    assert first > 0
    assert set(samples[:first]) == {MODE_COLOURS["accepted"]}
    name = {1: "blocked", 2: "replaced"}[int(mode[first])]
    assert samples[first] == MODE_COLOURS[name]
    # Every frame shows what the indicator holds for the steps flown so far.
    ind, names = ModeIndicator(), ("accepted", "blocked", "replaced")
    t = result.trajectory["t"][1:]
    want = [MODE_COLOURS[ind.update(names[m], ti)] for m, ti in zip(mode, t, strict=True)]
    assert samples == want
    flips = np.flatnonzero(np.diff(mode.astype(int)))
    assert len(flips) > 10  # the mode flickers step by step ...
    assert len(set(samples[first:])) == 1  # ... the indicator holds it readable


def test_blinded_flight_shows_no_indicator():
    result, samples = fly_passage(show_mode=False)
    assert np.any(result.trajectory["mode"] != 0)  # the partner still acts
    assert set(samples) == {HUD_BG}


def test_result_screen_ignores_keys_hammered_as_the_flight_ends():
    from sasc.human.flight import SCREEN_GUARD_S, wait_for_input

    pygame.display.init()
    clock = SimulatedClock()
    space = pygame.event.Event(pygame.KEYDOWN, key=pygame.K_SPACE)
    io = TrialIO(
        Screen("t", surface=pygame.Surface((8, 8))),
        ScriptedEvents(lambda p, n: [space]),
        clock,
        InterruptFlag(),
        HumanOperator(),
    )
    assert wait_for_input(io, "result", lambda: None, ignore_s=SCREEN_GUARD_S) is None
    assert SCREEN_GUARD_S <= clock.now() < SCREEN_GUARD_S + 0.1
    escape = pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE)
    io.events = ScriptedEvents(lambda p, n: [escape])
    assert wait_for_input(io, "result", lambda: None, ignore_s=SCREEN_GUARD_S) == "escape key"
