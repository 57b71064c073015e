"""Human input: keyboard and gamepad map to the lander's sticks as documented."""

from __future__ import annotations

import pygame
import pytest
from sasc.errors import InvalidArgumentError
from sasc.human.devices import AxisMap
from sasc.operators.human import HumanOperator, axes_to_action, keys_to_action


def test_keys_to_action():
    assert keys_to_action({}) == (-1.0, 0.0)
    assert keys_to_action({"up": True, "right": True}) == (1.0, 1.0)
    assert keys_to_action({"left": True}) == (-1.0, -1.0)
    assert keys_to_action({"left": True, "right": True}) == (-1.0, 0.0)


def test_axes_dominant_stick_is_main_other_is_side():
    # Right-handed: right stick forward (axis 3 negative) = full main; left stick x = side.
    assert axes_to_action({3: -1.0, 0: 0.6}) == (1.0, 0.6)
    assert axes_to_action({3: 0.0}) == (-1.0, 0.0)
    assert axes_to_action({3: 1.0}) == (-1.0, 0.0)  # pulling back is engine off
    assert axes_to_action({3: -0.5}) == (0.0, 0.0)
    assert axes_to_action({1: -1.0, 2: -0.7}, dominant="left") == (1.0, -0.7)
    assert axes_to_action({0: 0.03}) == (-1.0, 0.0)  # deadzone
    with pytest.raises(InvalidArgumentError, match="dominant"):
        axes_to_action({}, dominant="middle")


def test_synthetic_pygame_events_drive_the_command():
    pygame.init()
    op = HumanOperator("keyboard")
    op.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_w))
    op.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_LEFT))
    assert op.command().tolist() == [1.0, -1.0]
    op.handle_event(pygame.event.Event(pygame.KEYUP, key=pygame.K_w))
    assert op.command().tolist() == [-1.0, -1.0]
    op.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE))
    assert op.quit
    # A pad SDL cannot map is read as a raw joystick, with the axes of its axis map.
    pad = HumanOperator("gamepad", axis_map=AxisMap.for_hand("right", backend="joystick"))
    pad.handle_event(pygame.event.Event(pygame.JOYAXISMOTION, axis=3, value=-0.75, joy=0))
    pad.handle_event(pygame.event.Event(pygame.JOYAXISMOTION, axis=0, value=-1.0, joy=0))
    assert pad.command().tolist() == [0.5, -1.0]


def test_act_reads_posted_events():
    pygame.init()
    pygame.display.init()
    op = HumanOperator("keyboard")
    pygame.event.clear()
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_UP))
    assert op.act(None, {}).tolist() == [1.0, 0.0]


def test_bad_device():
    with pytest.raises(InvalidArgumentError, match="device"):
        HumanOperator("wheel")


def test_sasc_fly_is_a_cli_subcommand():
    from sasc.cli import build_parser

    args = build_parser().parse_args(["fly", "--env", "passage", "--shared", "--device", "gamepad"])
    assert (args.env, args.shared, args.device) == ("passage", True, "gamepad")
    assert callable(args.func)
