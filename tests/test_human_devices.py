"""Devices: the gamepad through SDL's controller mapping or a calibrated joystick map,
abort by button or unplugging, calibration, and the key map in --help."""

from __future__ import annotations

import json

import pygame
import pytest
from sasc.errors import InvalidArgumentError
from sasc.human.calibrate import Calibration
from sasc.human.clock import SimulatedClock
from sasc.human.devices import (
    AXIS_RAW_MAX,
    AxisMap,
    Gamepad,
    GamepadError,
    load_axis_map,
    open_gamepad,
    save_axis_map,
)
from sasc.human.events import InterruptFlag, ScriptedEvents
from sasc.human.flight import TrialIO, TrialView, fly_trial
from sasc.human.screens import Screen
from sasc.human.session import parse_participant
from sasc.operators.human import ABORT_BUTTON, ABORT_UNPLUGGED, HumanOperator
from sasc.operators.trial import make_env

Ev = pygame.event.Event


class FakePad:
    """Stands in for pygame's Controller: every stick centred but the left one, pushed
    right before the trial starts."""

    def get_axis(self, i):
        return 32767 if i == 0 else 0


def pad_operator(backend="controller"):
    op = HumanOperator("gamepad", axis_map=AxisMap.for_hand("right", backend))
    op.gamepad = Gamepad(FakePad(), backend, 7, "test pad", "0300")  # as open_device would
    return op


def test_a_stick_pushed_before_the_trial_counts_from_its_start():
    op = pad_operator()
    op.reset({})
    assert op.command().tolist() == [-1.0, 1.0]


def test_controller_events_use_sdl_numbering_and_ignore_the_joystick_twin():
    op = pad_operator()
    op.handle_event(Ev(pygame.CONTROLLERAXISMOTION, instance_id=7, axis=3, value=-32768))
    op.handle_event(Ev(pygame.CONTROLLERAXISMOTION, instance_id=7, axis=0, value=16384))
    op.handle_event(Ev(pygame.JOYAXISMOTION, instance_id=7, joy=0, axis=0, value=-1.0))
    assert op.command().tolist() == pytest.approx([1.0, 16384 / AXIS_RAW_MAX])
    op.handle_event(Ev(pygame.CONTROLLERAXISMOTION, instance_id=9, axis=3, value=0))
    assert op.command()[0] == 1.0  # another pad's events are not ours
    op.handle_event(Ev(pygame.CONTROLLERBUTTONDOWN, instance_id=7, button=0))
    assert op.abort_reason is None
    op.handle_event(Ev(pygame.CONTROLLERBUTTONDOWN, instance_id=7, button=4))
    assert op.abort_reason == ABORT_BUTTON


def test_a_calibrated_joystick_map_reads_its_own_axes():
    m = AxisMap(
        main_axis=4, main_sign=-1, side_axis=0, side_sign=1, abort_button=8, backend="joystick"
    )
    op = HumanOperator("gamepad", axis_map=m)
    op.handle_event(Ev(pygame.JOYAXISMOTION, joy=0, axis=4, value=-0.5))
    op.handle_event(Ev(pygame.JOYAXISMOTION, joy=0, axis=3, value=-1.0))  # not mapped
    assert op.command().tolist() == [0.0, 0.0]
    op.handle_event(Ev(pygame.JOYBUTTONDOWN, joy=0, button=8))
    assert op.quit


def test_unplugging_the_pad_mid_flight_aborts_the_trial():
    pygame.display.init()

    def script(phase, n):
        if phase == "ready":
            return [Ev(pygame.CONTROLLERBUTTONDOWN, instance_id=7, button=0)]
        if phase == "flight" and n == 20:
            return [Ev(pygame.CONTROLLERDEVICEREMOVED, instance_id=7)]
        return []

    io = TrialIO(
        Screen("t", surface=pygame.Surface((8, 8))),
        ScriptedEvents(script),
        SimulatedClock(),
        InterruptFlag(),
        pad_operator(),
    )
    env = make_env("open", "user", {"env_kwargs": {"render_mode": "rgb_array"}})
    r = fly_trial(env, io, 0, 5.0, TrialView("Environment 1", "user", "t", []))
    env.close()
    assert (r.outcome, r.abort_reason, len(r.trajectory["mode"])) == (
        "aborted",
        ABORT_UNPLUGGED,
        20,
    )


def test_no_pad_connected_is_a_clear_error():
    pygame.display.init()
    with pytest.raises(GamepadError, match="0 gamepad.*--device keyboard"):
        open_gamepad(0)


def test_calibration_finds_axes_signs_and_abort_button(tmp_path):
    pygame.display.init()
    cal = Calibration("joystick")
    cal.handle_event(Ev(pygame.JOYAXISMOTION, joy=0, axis=4, value=-0.3))
    cal.handle_event(Ev(pygame.JOYBUTTONDOWN, joy=0, button=1))
    assert cal.step == 0 and "far enough" in cal.message  # a half-hearted push is refused
    cal.handle_event(Ev(pygame.JOYAXISMOTION, joy=0, axis=4, value=-0.97))
    cal.handle_event(Ev(pygame.JOYAXISMOTION, joy=0, axis=1, value=0.1))
    cal.handle_event(Ev(pygame.JOYBUTTONDOWN, joy=0, button=1))
    cal.handle_event(Ev(pygame.JOYAXISMOTION, joy=0, axis=0, value=0.99))
    cal.handle_event(Ev(pygame.JOYBUTTONDOWN, joy=0, button=1))  # axis 4 still held: skipped
    cal.handle_event(Ev(pygame.JOYBUTTONDOWN, joy=0, button=9))
    assert cal.done
    m = cal.axis_map()
    assert (m.main_axis, m.main_sign, m.side_axis, m.side_sign, m.abort_button) == (4, -1, 0, 1, 9)
    path = save_axis_map(tmp_path / "pad.json", m)
    assert load_axis_map(path) == m
    op = HumanOperator("gamepad", axis_map=load_axis_map(path))
    op.handle_event(Ev(pygame.JOYAXISMOTION, joy=0, axis=4, value=-1.0))
    assert op.command()[0] == 1.0


def test_bad_axis_maps_and_participants_are_clear_errors(tmp_path):
    with pytest.raises(InvalidArgumentError, match="main_sign"):
        AxisMap(main_sign=0)
    with pytest.raises(InvalidArgumentError, match="must differ"):
        AxisMap(main_axis=0, side_axis=0)
    (tmp_path / "bad.json").write_text(json.dumps({"main_axis": 1, "colour": "red"}))
    with pytest.raises(InvalidArgumentError, match="unknown keys"):
        load_axis_map(tmp_path / "bad.json")
    with pytest.raises(InvalidArgumentError, match="--calibrate"):
        load_axis_map(tmp_path / "missing.json")
    assert [parse_participant(p) for p in ("P03", "p3", "12", 5)] == [3, 3, 12, 5]
    with pytest.raises(InvalidArgumentError, match="participant"):
        parse_participant("Alice")


def test_dominant_is_never_dropped_unnoticed_by_a_gamepad_config(tmp_path, monkeypatch):
    # --dominant used to be ignored whenever an axis-map file existed (the default path
    # too): a left-handed participant on a right-calibrated machine flew its map.
    import warnings

    for hand in ("right", "left"):
        assert AxisMap.for_hand(hand).hand == hand
    assert AxisMap.for_hand("left", "joystick").hand is None  # joystick numbering varies
    assert AxisMap(main_axis=3, side_axis=2).hand is None  # one stick: no hand's layout
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert load_axis_map(None, "left") == AxisMap.for_hand("left")  # no file: --dominant
    default = save_axis_map(tmp_path / "sasc" / "gamepad.json", AxisMap.for_hand("right"))
    for path in (None, default):
        with pytest.raises(InvalidArgumentError, match=r"--dominant left: .*is the right hand"):
            load_axis_map(path, "left")
    left = save_axis_map(tmp_path / "left.json", AxisMap.for_hand("left"))
    joystick = AxisMap(main_axis=4, side_axis=0, backend="joystick")
    save_axis_map(tmp_path / "pad.json", joystick)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the default hand, or a match: silent, as before
        assert load_axis_map(None) == AxisMap.for_hand("right")
        assert load_axis_map(left) == AxisMap.for_hand("left")  # "right" may be unasked
        assert load_axis_map(left, "left") == AxisMap.for_hand("left")
        assert load_axis_map(tmp_path / "pad.json") == joystick
    with pytest.warns(UserWarning, match=r"--dominant left is not applied: .*pad\.json"):
        assert load_axis_map(tmp_path / "pad.json", "left") == joystick
    with pytest.raises(InvalidArgumentError, match="dominant must be"):
        load_axis_map(left, "both")


def test_help_shows_the_key_map_in_plain_text(capsys):
    from sasc.cli import build_parser

    for argv in (["fly", "--help"], ["study", "run", "--help"]):
        with pytest.raises(SystemExit):
            build_parser().parse_args(argv)
        out = capsys.readouterr().out
        assert "  Up / W: main engine (hold)\n" in out and "Escape: abort" in out
        assert "``" not in out


def test_study_run_human_needs_a_participant(tmp_path, capsys):
    from sasc.cli import main

    assert main(["study", "run", "--operator", "human", "--out", str(tmp_path)]) == 2
    assert "--participant" in capsys.readouterr().err
