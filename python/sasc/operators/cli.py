"""``sasc fly``: a person at the controls (keyboard or gamepad), the ``sasc`` subcommand.

``sasc fly [--env open|moving|passage] [--shared] [--device keyboard|gamepad]`` opens a
window and lets a person fly one episode, with or without safety-aware shared control,
through the same operator interface the simulated participants use.
"""

from __future__ import annotations

import argparse

ENV_IDS = {
    "open": "sasc/LanderOpen-v0",
    "moving": "sasc/LanderMovingObstacles-v0",
    "passage": "sasc/LanderPassage-v0",
}


def _fly(args: argparse.Namespace) -> int:
    from sasc.operators.human import fly

    outcome = fly(
        ENV_IDS[args.env],
        shared=args.shared,
        device=args.device,
        dominant=args.dominant,
        seed=args.seed,
        max_time_s=args.max_time,
    )
    print(f"outcome: {outcome or 'none (time ran out or window closed)'}")
    return 0


def register(subparsers) -> None:
    """Adds ``sasc fly`` to the top-level ``sasc`` parser."""
    p = subparsers.add_parser(
        "fly",
        help="fly the lander yourself (keyboard or gamepad), optionally under shared control",
        description=__doc__,
    )
    p.add_argument("--env", choices=sorted(ENV_IDS), default="open")
    p.add_argument("--shared", action="store_true", help="fly under safety-aware shared control")
    p.add_argument("--device", choices=("keyboard", "gamepad"), default="keyboard")
    p.add_argument("--dominant", choices=("left", "right"), default="right",
                   help="gamepad: the hand whose stick fires the main engine")  # fmt: skip
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-time", type=float, default=60.0, help="time limit (s)")
    p.set_defaults(func=_fly)
