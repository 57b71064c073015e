"""The ``sasc`` command line.

``sasc study run --out DIR`` runs (or resumes) the study and writes its report
(``--with-il``: then trains and evaluates pi_il on its demonstrations first, so the
report has the imitation section);
``sasc study report DIR [DIR ...]`` rebuilds the report from stored results (several
run directories, e.g. people's sessions and a simulated run, are pooled).

Other parts of sasc add subcommands through a ``register(subparsers)`` function in
their own module, listed in :data:`PLUGINS` (e.g. ``sasc.imitation.cli`` adds
``sasc il train`` / ``sasc il eval``). ``register`` receives the top-level
``argparse`` subparsers object, adds its parser(s), and sets ``func`` (a callable
taking the parsed ``args`` and returning an exit code) with ``set_defaults``. A module
that cannot be imported is skipped, so a partial install still has a working CLI.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys

from sasc.errors import SascError

#: Modules whose ``register(subparsers)`` adds subcommands when importable.
PLUGINS: tuple[str, ...] = (
    "sasc.imitation.cli",
    "sasc.operators.cli",
    "sasc.bench.cli",
    "sasc.data.cli",
)


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return v


def _option(text: str):
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value  # a bare string


def run_options(args) -> dict:
    """The executor options every running command takes (``--executor``,
    ``--workers``, ``--address``, ``--no-progress``) as keyword arguments."""
    return {
        "executor": args.executor,
        "workers": args.workers,
        "address": args.address,
        "progress": not args.no_progress,
    }


# Flags of ``sasc study run`` that only one kind of study uses, with the value they
# have when not given: the other kind refuses them rather than drop them unread.
_HUMAN_ONLY_FLAGS = {
    "participant": None,
    "training": None,
    "no_mode_indicator": False,
    "device": "keyboard",
    "dominant": "right",
    "gamepad_config": None,
}
_SIMULATED_ONLY_FLAGS = {
    "trial_fn": None,
    "workers": None,
    "executor": "local",
    "address": None,
    "with_il": False,
}


def flags_given(args, flags: dict) -> list[str]:
    """The ``--flag`` names of ``flags`` (dest -> value when not given) that ``args`` sets
    to something else: what a command refuses rather than drop unread."""
    return [
        "--" + k.replace("_", "-") for k, unset in flags.items() if getattr(args, k, unset) != unset
    ]


def _check_trial_options(args, options: dict) -> None:
    """The default trial function's options, checked (and its world built) up front."""
    from sasc.study.runner import DEFAULT_TRIAL_FN  # noqa: PLC0415

    if args.trial_fn in (None, DEFAULT_TRIAL_FN):
        from sasc.operators.trial import check_trial_options  # noqa: PLC0415

        check_trial_options(options, build=True)  # named now, not mid-study


def _check_il(args) -> None:
    """``--il-*`` checks, where the imitation options exist (torch installed)."""
    if getattr(args, "il_flag_defaults", None) is not None:
        from sasc.imitation.cli import check_il_args  # noqa: PLC0415

        check_il_args(args)


def _cmd_study_run(args) -> int:
    from sasc.study.runner import OPERATOR_HUMAN  # noqa: PLC0415 - lazy: fast --help

    human = getattr(args, "operator", None) == OPERATOR_HUMAN
    wrong = flags_given(args, _SIMULATED_ONLY_FLAGS if human else _HUMAN_ONLY_FLAGS)
    if wrong:
        other = "simulated participants" if human else "a person's session (--operator human)"
        verb = "is an option" if len(wrong) == 1 else "are options"
        print(f"sasc study run: {', '.join(wrong)} {verb} for {other} only", file=sys.stderr)
        return 2
    _check_il(args)
    if human:  # one person's session
        from sasc.human.cli import run_human_study  # noqa: PLC0415

        return run_human_study(args)
    options = dict(args.option or [])
    if args.time_limit is not None:  # the simulated study's trial limit is max_time_s
        from sasc.operators.episode import check_time_limit  # noqa: PLC0415 - fast --help

        try:
            check_time_limit(args.time_limit, "--time-limit")
        except SascError as e:
            print(f"sasc study run: {e}", file=sys.stderr)
            return 2
        if options.get("max_time_s", args.time_limit) != args.time_limit:
            print("sasc study run: --time-limit and --option max_time_s differ", file=sys.stderr)
            return 2
        options["max_time_s"] = args.time_limit
    from pathlib import Path  # noqa: PLC0415

    from sasc.analysis.report import write_report  # noqa: PLC0415 - lazy: fast --help
    from sasc.study.protocol import ENVS  # noqa: PLC0415
    from sasc.study.runner import (  # noqa: PLC0415
        DEFAULT_TRIAL_FN,
        TrialFunctionError,
        run_study,
        study_config,
    )

    given = [args.participants, args.trials, args.seed, args.envs, args.trial_fn, args.option]
    given.append(args.time_limit)
    if all(v is None for v in given) and (Path(args.out) / "config.json").exists():
        config = None  # resume the stored study as it was configured
    else:
        _check_trial_options(args, options)
        config = study_config(
            n_participants=20 if args.participants is None else args.participants,
            trials_per_cell=10 if args.trials is None else args.trials,
            envs=tuple(ENVS if args.envs is None else args.envs),
            seed=0 if args.seed is None else args.seed,
            trial_fn=DEFAULT_TRIAL_FN if args.trial_fn is None else args.trial_fn,
            options=options,
        )
    try:
        result = run_study(args.out, config, **run_options(args))
    except TrialFunctionError as e:
        print(f"sasc study run: {e}", file=sys.stderr)
        return 2
    print(
        f"{result.n_run} trials run, {result.n_skipped} already stored, "
        f"{result.n_total} in the protocol."
    )
    if getattr(args, "with_il", False):
        from sasc.imitation.cli import run_il_step  # noqa: PLC0415

        run_il_step(result.run_dir, args)
    print(f"report: {write_report(result.run_dir)}")
    return 0


def _cmd_study_sweep(args) -> int:
    from sasc.study.runner import DEFAULT_TRIAL_FN  # noqa: PLC0415
    from sasc.study.sweep import run_sweep  # noqa: PLC0415

    after_seed = None
    if getattr(args, "with_il", False):
        from sasc.imitation.cli import run_il_step  # noqa: PLC0415

        def after_seed(run_dir, seed):
            # Resumable: a seed whose imitation summary is stored is not trained again.
            if (run_dir / "il" / "summary.json").exists():
                print(
                    f"seed {seed}: {run_dir / 'il'} is stored, not trained again (remove it "
                    "to train with other --il-* options)"
                )
            else:
                run_il_step(run_dir, args, eval_seed=seed)

    _check_il(args)
    options = dict(args.option or [])
    _check_trial_options(args, options)
    summary = run_sweep(
        args.out,
        args.seeds,
        n_participants=args.participants,
        trials_per_cell=args.trials,
        envs=args.envs,
        trial_fn=args.trial_fn or DEFAULT_TRIAL_FN,
        options=options,
        after_seed=after_seed,
        **run_options(args),
    )
    print(f"sweep over {len(summary['seeds'])} seeds: {args.out}/sweep.md, {args.out}/sweep.json")
    return 0


def _cmd_study_report(args) -> int:
    from sasc.analysis.report import write_report  # noqa: PLC0415

    try:
        print(f"report: {write_report(args.run_dirs, out=args.out, operator=args.operator)}")
    except FileNotFoundError as e:
        print(f"sasc study report: {e}", file=sys.stderr)
        return 2
    return 0


def add_command_group(subparsers, name: str, help: str, actions: str):
    """``sasc NAME ACTION ...``: add NAME and return the parser of its actions (one is
    required; the chosen one is ``args.<NAME>_command``)."""
    group = subparsers.add_parser(name, help=help)
    sub = group.add_subparsers(dest=f"{name}_command", metavar=actions)
    sub.required = True
    return sub


def _add_study(subparsers) -> None:
    from sasc.study.protocol import ENVS  # noqa: PLC0415
    from sasc.study.runner import (  # noqa: PLC0415
        ALL_OPERATORS,
        DEFAULT_TRIAL_FN,
        OPERATOR_CHOICES,
    )

    sub = add_command_group(
        subparsers, "study", "run and analyse the paper's user study", "{run,sweep,report}"
    )
    run = sub.add_parser(
        "run",
        help="run (or resume) the study protocol into a run directory",
        description="Run the protocol (default: the paper's 20 participants x 3 envs x "
        "2 paradigms x 10 trials). Re-running with the same --out resumes; without "
        "protocol options it resumes the stored configuration.",
    )
    run.add_argument("--out", required=True, help="run directory (created or resumed)")
    run.add_argument("--participants", type=_positive_int, help="even number (default 20)")
    run.add_argument("--trials", type=_positive_int, help="trials per env per paradigm (10)")
    run.add_argument("--seed", type=int, help="study seed (0)")
    run.add_argument("--envs", nargs="+", choices=ENVS, help="environments (all three)")
    run.add_argument("--workers", type=_positive_int, default=None, help="local processes (cores)")
    run.add_argument("--executor", choices=("local", "ray"), default="local")
    run.add_argument("--address", default=None, help="Ray cluster address (--executor ray)")
    run.add_argument("--trial-fn", help=f"module:attr of the trial function ({DEFAULT_TRIAL_FN})")
    run.add_argument(
        "--option",
        type=_option,
        action="append",
        metavar="KEY=VALUE",
        help="option for the trial function (VALUE parsed as JSON if it can be), e.g. "
        "population=..., preset=paper, shared_kwargs='{...}', env_kwargs='{\"config\": "
        "{...}}' (the world; a human study takes only preset, shared_kwargs and "
        "env_kwargs); repeatable",
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    from sasc.human.cli import add_study_options  # noqa: PLC0415

    add_study_options(run)
    try:  # the imitation options exist only where sasc.imitation (torch) is installed
        from sasc.imitation.cli import add_study_il_options  # noqa: PLC0415
    except ImportError:
        pass
    else:
        add_study_il_options(run)
    run.set_defaults(func=_cmd_study_run)
    sweep = sub.add_parser(
        "sweep",
        help="run the protocol per population seed; figures as mean +- sd over seeds",
        description="One resumable study per seed in OUT/seed_S, then OUT/sweep.md and "
        "OUT/sweep.json (docs/study.md). Headline seeds: 101 202 303 404 505.",
    )
    sweep.add_argument("--seeds", type=int, nargs="+", required=True, help="population seeds")
    sweep.add_argument("--out", required=True, help="sweep directory (created or resumed)")
    sweep.add_argument("--participants", type=_positive_int, default=20, help="even (20)")
    sweep.add_argument("--trials", type=_positive_int, default=10, help="per env per paradigm")
    sweep.add_argument("--envs", nargs="+", choices=ENVS, help="environments (all three)")
    sweep.add_argument("--workers", type=_positive_int, default=None, help="local processes")
    sweep.add_argument("--executor", choices=("local", "ray"), default="local")
    sweep.add_argument("--address", default=None, help="Ray cluster address (--executor ray)")
    sweep.add_argument("--trial-fn", help=f"module:attr of the trial function ({DEFAULT_TRIAL_FN})")
    sweep.add_argument("--option", type=_option, action="append", metavar="KEY=VALUE")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bars")
    try:
        from sasc.imitation.cli import add_study_il_options  # noqa: PLC0415
    except ImportError:
        pass
    else:  # per seed: evaluation starts drawn from the population seed
        add_study_il_options(sweep, episodes=30, sweep=True)
    sweep.set_defaults(func=_cmd_study_sweep)
    report = sub.add_parser(
        "report",
        help="the report of a run directory, or of several pooled",
        description="Fig. 4 and Tables 1-2 beside the paper's. Several DIRs (e.g. each "
        "person's session directory and a simulated run) are pooled: each kind of "
        "participant is analysed with the same tests, side by side (docs/human-study.md).",
    )
    report.add_argument("run_dirs", nargs="+", metavar="DIR", help="run directories")
    report.add_argument(
        "--operator",
        choices=OPERATOR_CHOICES,
        default=ALL_OPERATORS,
        help="whom to analyse: people, simulated participants or all (default)",
    )
    report.add_argument(
        "--out", default=None, help="report directory (default DIR/report; needed for several)"
    )
    report.set_defaults(func=_cmd_study_report)


def build_parser() -> argparse.ArgumentParser:
    """The ``sasc`` argument parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="sasc", description="Safety-aware shared control: study, analysis, imitation."
    )
    from sasc import __version__  # noqa: PLC0415

    parser.add_argument("--version", action="version", version=f"sasc {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    _add_study(subparsers)
    for name in PLUGINS:
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``sasc`` command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, SascError) as e:  # bad input, damaged or locked run directory
        print(f"sasc: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
