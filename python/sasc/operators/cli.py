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


def _fly(args: argparse.Namespace) -> int:
    from sasc.human.cli import calibrate, fly_once

    return calibrate(args) if args.calibrate else fly_once(args)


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
    p.add_argument("--env", choices=ENVS, default="open")
    p.add_argument("--shared", action="store_true", help="fly under safety-aware shared control")
    add_device_options(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-time", type=float, default=60.0, help="time limit (s)")
    p.add_argument("--no-mode-indicator", action="store_true", help="hide the partner's mode")
    p.add_argument(
        "--calibrate",
        action="store_true",
        help="calibrate the gamepad: show live axes, write the axis map",
    )
    p.set_defaults(func=_fly)
