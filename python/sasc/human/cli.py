"""Command-line glue of human sessions: ``sasc study run --operator human`` and
``sasc fly`` (one trial, or ``--calibrate``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sasc.errors import InvalidArgumentError
from sasc.human.devices import DEVICES, HANDS, default_axis_map_path, key_map_lines
from sasc.study.runner import OPERATOR_KINDS, OPERATOR_SIMULATED

#: Exit code of a session that stopped before the participant's last trial.
EXIT_STOPPED = 3


class KeepLinesFormatter(argparse.HelpFormatter):
    """Fills one-line texts as usual; keeps texts with line breaks (the key map) as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def controls_epilog() -> str:
    """The key map and gamepad notes for ``--help`` (plain text)."""
    keys = "\n".join(f"  {line}" for line in key_map_lines())
    return (
        f"keyboard:\n{keys}\n"
        "gamepad: the dominant hand's stick forward fires the main engine, the other\n"
        "  stick sideways the side engines; the Back/Select button aborts. Remap with\n"
        f"  `sasc fly --calibrate` (writes {default_axis_map_path()}).\n"
        "Escape, closing the window or Ctrl-C also abort a trial."
    )


def add_device_options(p: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--device``, ``--dominant``, ``--gamepad-config``."""
    p.add_argument("--device", choices=DEVICES, default="keyboard", help="input device")
    p.add_argument(
        "--dominant",
        choices=HANDS,
        default="right",
        help="gamepad: the hand whose stick fires the main engine",
    )
    p.add_argument(
        "--gamepad-config",
        metavar="PATH",
        default=None,
        help=f"gamepad axis map (default {default_axis_map_path()} if it exists)",
    )


def add_study_options(run: argparse.ArgumentParser) -> None:
    """The human-session options of ``sasc study run``."""
    g = run.add_argument_group("human participants (--operator human)")
    g.add_argument(
        "--operator",
        choices=OPERATOR_KINDS,
        default=OPERATOR_SIMULATED,
        help="who flies: simulated participants (all of them) or one person",
    )
    g.add_argument("--participant", metavar="PNN", help="the person's id in the protocol, e.g. P03")
    g.add_argument(
        "--training",
        type=int,
        default=None,
        metavar="N",
        help="training trials before the first trial (0)",
    )
    g.add_argument(
        "--no-mode-indicator",
        action="store_true",
        help="blinded study: hide the partner's interventions and the paradigm",
    )
    g.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="trial time limit in seconds (60); a simulated study takes it too",
    )
    add_device_options(g)
    run.epilog = controls_epilog()
    run.formatter_class = KeepLinesFormatter


def make_io(args: argparse.Namespace, title: str):
    """The real window, event queue, clock and operator for ``args``' device."""
    import pygame

    from sasc.human.clock import RealClock
    from sasc.human.devices import load_axis_map
    from sasc.human.events import InterruptFlag, PygameEvents
    from sasc.human.flight import TrialIO
    from sasc.human.screens import Screen
    from sasc.operators.human import HumanOperator

    if args.device != "gamepad" and args.gamepad_config is not None:
        raise InvalidArgumentError("--gamepad-config: only with --device gamepad")
    # A keyboard has no axes: a pad's calibration file must not refuse its --dominant.
    axis_map = (
        load_axis_map(args.gamepad_config, args.dominant) if args.device == "gamepad" else None
    )
    pygame.init()
    operator = HumanOperator(args.device, args.dominant, axis_map)
    operator.open_device()  # a missing pad is reported before a window opens
    return TrialIO(Screen(title), PygameEvents(), RealClock(), InterruptFlag(), operator)


def run_human_study(args: argparse.Namespace) -> int:
    """``sasc study run --operator human --participant PNN --out DIR``."""
    from sasc.human.session import (
        human_study_config,
        load_human_config,
        parse_participant,
        run_session,
    )
    from sasc.study.storage import init_run

    if args.participant is None:
        print("sasc study run: --operator human needs --participant (e.g. P03)", file=sys.stderr)
        return 2
    participant = parse_participant(args.participant)
    asked = {
        "n_participants": args.participants,
        "trials_per_cell": args.trials,
        "envs": None if args.envs is None else tuple(args.envs),
        "seed": args.seed,
        "max_time_s": args.time_limit,
        "mode_indicator": False if args.no_mode_indicator else None,
        "training_trials": args.training,
        "options": dict(args.option) if args.option else None,
    }
    asked = {k: v for k, v in asked.items() if v is not None}
    if not asked and (Path(args.out) / "config.json").exists():
        config = load_human_config(args.out)  # resume the study as it was configured
    else:
        config = human_study_config(**asked)  # the rest: the paper's protocol
    # Bad input is reported before a window opens.
    if participant >= config["n_participants"]:
        last = config["n_participants"] - 1
        print(
            f"sasc study run: --participant {args.participant} is not in this study "
            f"(P00 .. P{last:02d})",
            file=sys.stderr,
        )
        return 2
    init_run(args.out, config)
    io = make_io(args, f"sasc study {Path(args.out).name} | {args.participant}")
    import pygame

    try:
        r = run_session(args.out, config, participant, io)
    finally:
        pygame.quit()
    print(
        f"{r.participant_id} (group {r.group}): {r.n_run} trial(s) stored this session, "
        f"{r.n_before} before, {r.n_total} in the protocol."
    )
    if r.stopped is None:
        print(f"session complete. Analyse with: sasc study report {args.out}")
        return 0
    if r.next_trial is None:
        print(f"stopped ({r.stopped}) after the last trial; the session is complete.")
        return 0
    print(f"stopped ({r.stopped}); the same command resumes at {r.next_trial}.")
    return EXIT_STOPPED


def fly_once(args: argparse.Namespace) -> int:
    """``sasc fly``: one trial with the session's screens, nothing stored."""
    import pygame

    from sasc.human.flight import TrialView, fly_trial, wait_for_input
    from sasc.human.screens import OUTCOME_TEXT
    from sasc.human.session import CLOSE_NOW, controls_lines, env_display_name
    from sasc.operators.trial_env import make_env

    paradigm = "shared" if args.shared else "user"
    io = make_io(args, f"sasc fly | {args.env} | {paradigm} | seed {args.seed}")
    env = make_env(args.env, paradigm, {"env_kwargs": {"render_mode": "rgb_array"}})
    view = TrialView(
        env_display_name(args.env),
        paradigm,
        "Practice flight",
        controls_lines(io.operator),
        show_mode=not args.no_mode_indicator,
    )
    try:
        with io.interrupt:
            r = fly_trial(env, io, args.seed, args.max_time, view)
            if r.outcome is not None and r.abort_reason not in CLOSE_NOW:
                text = OUTCOME_TEXT.get(r.outcome, r.outcome)
                reason = [f"Reason: {r.abort_reason}"] if r.abort_reason else []
                wait_for_input(
                    io,
                    "result",
                    lambda: io.screen.draw_panel(
                        "Practice flight",
                        [text, *reason],
                        footer="Press any key / button to close",
                    ),
                )
    finally:
        env.close()
        pygame.quit()
    print(f"outcome: {r.outcome or 'none (quit at the ready screen)'}")
    if r.abort_reason:
        print(f"aborted: {r.abort_reason}")
    return 0


def calibrate(args: argparse.Namespace) -> int:
    """``sasc fly --calibrate``: measure the pad's axis map and write it."""
    import pygame

    from sasc.human.calibrate import run_calibration
    from sasc.human.clock import RealClock
    from sasc.human.devices import open_gamepad
    from sasc.human.events import PygameEvents
    from sasc.human.screens import Screen

    pygame.init()
    path = Path(args.gamepad_config) if args.gamepad_config else default_axis_map_path()
    try:
        pad = open_gamepad(0)
        m = run_calibration(path, pad, Screen("sasc calibration"), PygameEvents(), RealClock())
    finally:
        pygame.quit()
    if m is None:
        print("calibration cancelled; nothing written")
        return EXIT_STOPPED
    print(f"wrote {path}: {m.to_dict()}")
    return 0


__all__ = [
    "EXIT_STOPPED",
    "KeepLinesFormatter",
    "add_device_options",
    "add_study_options",
    "calibrate",
    "controls_epilog",
    "fly_once",
    "make_io",
    "run_human_study",
]
