"""``sasc fly``: a person at the controls (keyboard or gamepad), the ``sasc`` subcommand.

``sasc fly`` shows one practice trial with the study's screens (ready screen, 3-2-1
countdown, HUD, result) and stores nothing; ``sasc fly --calibrate`` measures a
gamepad's axis map. Study sessions are ``sasc study run --operator human``.
"""

from __future__ import annotations

import argparse

from sasc.study.protocol import ENVS

_DESCRIPTION = (
    "Fly one practice trial yourself, with or without safety-aware shared control: a\n"
    "ready screen with the task and the controls, a 3-2-1 countdown, the flight in real\n"
    "time (50 FPS) with a HUD, then the outcome. Nothing is stored; a study session is\n"
    "`sasc study run --operator human --participant P03 --out DIR`.\n"
    "--calibrate instead shows the gamepad's live axes and writes its axis map."
)


# The flight flags of ``sasc fly`` and their values when not given: --calibrate flies
# nothing, so it refuses them rather than drop them.
_FLIGHT_FLAGS = {
    "env": "open",
    "shared": False,
    "seed": 0,
    "max_time": 60.0,
    "no_mode_indicator": False,
    "device": "keyboard",
    "dominant": "right",
}


def _fly(args: argparse.Namespace) -> int:

    from sasc.cli import flags_given
    from sasc.errors import InvalidArgumentError
    from sasc.human.cli import calibrate, fly_once

    if args.calibrate:
        given = flags_given(args, _FLIGHT_FLAGS)
        if given:
            raise InvalidArgumentError(
                f"--calibrate measures the pad and flies nothing: {', '.join(given)} "
                "not with it (only --gamepad-config)"
            )
        return calibrate(args)
    from sasc.operators.episode import check_time_limit  # noqa: PLC0415 - fast --help

    check_time_limit(args.max_time, "--max-time")  # before the window opens
    return fly_once(args)


def register(subparsers) -> None:
    """Adds ``sasc fly`` to the top-level ``sasc`` parser."""
    from sasc.human.cli import KeepLinesFormatter, add_device_options, controls_epilog

    p = subparsers.add_parser(
        "fly",
        help="fly the lander yourself (keyboard or gamepad), optionally under shared control",
        description=_DESCRIPTION,
        epilog=controls_epilog(),
        formatter_class=KeepLinesFormatter,
    )
    p.add_argument("--env", choices=ENVS, default=_FLIGHT_FLAGS["env"])
    p.add_argument("--shared", action="store_true", help="fly under safety-aware shared control")
    add_device_options(p)
    p.add_argument("--seed", type=int, default=_FLIGHT_FLAGS["seed"])
    p.add_argument(
        "--max-time", type=float, default=_FLIGHT_FLAGS["max_time"], help="time limit (s)"
    )
    p.add_argument("--no-mode-indicator", action="store_true", help="hide the partner's mode")
    p.add_argument(
        "--calibrate",
        action="store_true",
        help="calibrate the gamepad: show live axes, write the axis map",
    )
    p.set_defaults(func=_fly)
