"""``sasc il train`` and ``sasc il eval``: the imitation subcommands of ``sasc``.

``sasc il train RUN_DIR [--env ENV ...] [--pooled] [--epochs N] [--seed S] ...``
trains pi_il on the run's successful shared-control demonstrations, one policy per
environment (the paper's setting, see :mod:`sasc.imitation.pipeline`), and writes
``RUN_DIR/il/policy-<env>.pt`` (state_dict), ``.json`` (configuration) and
``.mlp.json`` (the Rust export); ``--pooled`` trains one ``policy-all`` instead.
``sasc il train --dataset MINARI_ID --out DIR`` trains on the successful episodes of
a Minari dataset (``sasc data to-minari``) and writes ``DIR/il/policy-<env>.*``.
``sasc il eval RUN_DIR [--episodes N]`` rolls out pi_il and pi_il-sc in every
environment that has a trained policy and writes ``RUN_DIR/il/summary.json`` and
figures.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sasc.imitation.pipeline import ENVS, policy_stem

#: Hyper-parameter options of ``il train`` (and ``study run --with-il``, prefixed
#: ``--il-``): option dest -> TrainConfig field. Unset options keep TrainConfig's
#: defaults (argparse defaults are None so that building the parser needs no torch).
TRAIN_OPTIONS = {
    "epochs": "epochs",
    "batch_size": "batch_size",
    "patience": "patience",
    "lr": "lr",
    "val_fraction": "val_fraction",
}


def train_config(args: argparse.Namespace, prefix: str = ""):
    """The :class:`~sasc.imitation.train.TrainConfig` of parsed options."""
    from sasc.imitation.policy import PolicyConfig
    from sasc.imitation.train import TrainConfig

    given = {
        field: getattr(args, prefix + dest)
        for dest, field in TRAIN_OPTIONS.items()
        if getattr(args, prefix + dest, None) is not None
    }
    head = getattr(args, prefix + "head", None) or "factored"
    seed = getattr(args, prefix + "seed", None)
    return TrainConfig(**given, seed=0 if seed is None else seed, policy=PolicyConfig(head=head))


def _train(args: argparse.Namespace) -> int:
    from sasc.errors import InvalidArgumentError
    from sasc.imitation.pipeline import train_dataset, train_run

    if (args.run_dir is None) == (args.dataset is None):
        raise InvalidArgumentError(
            "il train: give a study run directory or --dataset MINARI_ID (one of them)"
        )
    if args.dataset is not None:
        if args.out is None:
            raise InvalidArgumentError("--out: required with --dataset (where il/ is written)")
        if args.env or args.pooled or args.paradigm is not None:
            raise InvalidArgumentError(
                "--env, --pooled, --paradigm: not with --dataset (a dataset holds one env "
                "and the paradigm it was exported with)"
            )
        train_dataset(
            args.dataset,
            args.out,
            config=train_config(args),
            label=args.label,
            progress=not args.quiet,
        )
        return 0
    if args.out is not None:
        raise InvalidArgumentError("--out: only with --dataset (a run's policies go to RUN_DIR/il)")
    if args.pooled and (args.per_env or args.env):  # either would be silently ignored
        raise InvalidArgumentError(
            "--pooled: not with --per-env or --env (one policy-all is trained on every env)"
        )
    train_run(
        args.run_dir,
        envs=args.env,
        pooled=args.pooled,
        config=train_config(args),
        paradigm=args.paradigm or "shared",
        label=args.label,
        progress=not args.quiet,
    )
    return 0


def _eval(args: argparse.Namespace) -> int:

    from sasc.errors import InvalidArgumentError
    from sasc.imitation.evaluate import evaluate_run

    # --seed defaults to None only so that an explicit one can be told apart here.
    if args.starts == "demonstrations" and args.seed is not None:
        raise InvalidArgumentError(
            "--seed: not with --starts demonstrations (it seeds fresh starts only; the "
            "demonstrations' own reset seeds are used)"
        )
    if args.max_time is not None:
        from sasc.operators.episode import check_time_limit  # noqa: PLC0415 - fast --help

        check_time_limit(args.max_time, "--max-time")
    out = evaluate_run(
        args.run_dir,
        episodes=args.episodes,
        seed=0 if args.seed is None else args.seed,
        envs=args.env,
        progress=not args.quiet,
        max_time_s=args.max_time,
        starts=args.starts,
        backend=args.backend,
        pooled=args.pooled,
    )
    print(f"il eval: wrote {out}")
    return 0


def add_train_options(
    p: argparse.ArgumentParser | argparse._ArgumentGroup, prefix: str = ""
) -> None:
    """The training hyper-parameter options (``prefix`` "il-" for ``study run``)."""
    o = f"--{prefix}"
    p.add_argument(f"{o}epochs", type=int, help="maximum epochs (200)")
    p.add_argument(f"{o}batch-size", type=int, help="minibatch size (1024)")
    p.add_argument(f"{o}patience", type=int, help="early-stopping patience in epochs (15)")
    p.add_argument(f"{o}lr", type=float, help="RMSprop learning rate (1e-3)")
    p.add_argument(f"{o}val-fraction", type=float, help="share of demonstrations held out (0.2)")
    p.add_argument(f"{o}head", choices=("factored", "joint"), help="output head (factored)")


def add_study_il_options(
    run: argparse.ArgumentParser, episodes: int = 10, sweep: bool = False
) -> None:
    """``sasc study run|sweep --with-il [--il-epochs N] [--il-episodes N] ...``."""
    g = run.add_argument_group(
        "imitation learning (--with-il)",
        "after the study: train pi_il per environment on its successful shared-control "
        "demonstrations, evaluate pi_il and pi_il-sc, and include them in the report",
    )
    g.add_argument("--with-il", action="store_true", help="train + evaluate pi_il after the study")
    g.add_argument(
        "--il-episodes",
        type=int,
        default=episodes,
        help=f"evaluation episodes per env ({episodes})",
    )
    seed_help = (
        "training seed (0); each seed's evaluation starts come from its population seed"
        if sweep
        else "training and evaluation seed (0)"
    )
    g.add_argument("--il-seed", type=int, default=0, help=seed_help)
    add_train_options(g, prefix="il-")
    # What each --il-* flag is when not given: check_il_args refuses one given without
    # --with-il rather than dropping it.
    dests = ("il_episodes", "il_seed", *(f"il_{d}" for d in (*TRAIN_OPTIONS, "head")))
    run.set_defaults(il_flag_defaults={d: run.get_default(d) for d in dests})


def check_il_args(args: argparse.Namespace) -> None:
    """Refuse ``--il-*`` flags without ``--with-il``, and bad ones with it, before the
    study flies (not after it, when training would start).

    Raises:
        InvalidArgumentError: naming the flags.
    """
    from sasc.cli import flags_given
    from sasc.errors import InvalidArgumentError

    defaults = getattr(args, "il_flag_defaults", None) or {}
    if not getattr(args, "with_il", False):
        given = flags_given(args, defaults)
        if given:
            raise InvalidArgumentError(f"{', '.join(given)}: only with --with-il")
        return
    if args.il_episodes < 1:
        raise InvalidArgumentError(f"--il-episodes: expected >= 1, got {args.il_episodes}")
    try:
        train_config(args, prefix="il_")
    except InvalidArgumentError as e:
        raise InvalidArgumentError(f"--il-* options: {e}") from e


def run_il_step(
    run_dir: Path, args: argparse.Namespace, eval_seed: int | None = None
) -> Path | None:
    """The ``--with-il`` step of ``sasc study run``: :func:`~sasc.imitation.pipeline.run_il`.

    ``eval_seed`` (default ``--il-seed``) seeds the evaluation's fresh starts; the sweep
    passes each population seed, so a reporting seed's starts are held out too.

    Returns:
        ``il/summary.json``, or None when the run has no successful shared-control
        demonstration to learn from (the report then has no imitation section).
    """
    from sasc.errors import InvalidArgumentError
    from sasc.imitation.pipeline import run_il

    try:
        return run_il(
            run_dir,
            config=train_config(args, prefix="il_"),
            episodes=args.il_episodes,
            seed=args.il_seed if eval_seed is None else eval_seed,
            progress=not getattr(args, "no_progress", False),
        )
    except InvalidArgumentError as e:
        print(f"il: skipped: {e}")
        return None


def _add_choice(parser, flag: str, choices: tuple[str, ...], help: str) -> None:
    """``flag`` takes one of ``choices``, the first being the default."""
    parser.add_argument(flag, choices=choices, default=choices[0], help=help)


def register(subparsers) -> None:
    """Adds ``il train`` and ``il eval`` to the ``sasc`` command's subparsers."""
    from sasc.cli import add_command_group

    help = "imitation learning from shared-control demonstrations"
    sub = add_command_group(subparsers, "il", help, "ACTION")

    tr = sub.add_parser(
        "train",
        help="behaviour-clone pi_il from a run's demonstrations or a Minari dataset",
        description="Trains on the successful demonstrations of a study run directory "
        "(policies in RUN_DIR/il/) or of a Minari dataset written by `sasc data to-minari` "
        "(--dataset ID --out DIR: policies in DIR/il/; datasets are looked up under "
        "$MINARI_DATASETS_PATH, default ~/.minari/datasets).",
    )
    tr.add_argument("run_dir", type=Path, nargs="?", help="study run directory")
    tr.add_argument(
        "--dataset", metavar="MINARI_ID", help="a Minari dataset id instead of a run directory"
    )
    tr.add_argument("--out", type=Path, help="with --dataset: output directory (DIR/il/)")
    tr.add_argument("--env", nargs="+", choices=ENVS, help="environments (default: the run's)")
    tr.add_argument(
        "--pooled",
        action="store_true",
        help="one policy for all environments (il/policy-all) instead of one each",
    )
    tr.add_argument(
        "--per-env",
        action="store_true",
        help="one policy per environment (the default; kept for old scripts)",
    )
    tr.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    add_train_options(tr)
    _add_choice(
        tr, "--label", ("u_h", "u"), "learn the operator's command u_h (default) or the applied u"
    )
    tr.add_argument(
        "--paradigm", choices=("shared", "user"), help="trials to learn from (default shared)"
    )
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=_train)

    ev = sub.add_parser("eval", help="roll out pi_il and pi_il-sc; write il/summary.json")
    ev.add_argument("run_dir", type=Path, help="study run directory with trained policies")
    ev.add_argument("--episodes", type=int, default=10, help="episodes per env and policy")
    ev.add_argument("--env", nargs="+", choices=ENVS, help="evaluate these environments only")
    ev.add_argument(
        "--seed", type=int, default=None, help="seed of the fresh start states (default 0)"
    )
    _add_choice(
        ev,
        "--starts",
        ("fresh", "demonstrations"),
        "fresh held-out starts (default) or the demonstrations' own",
    )
    _add_choice(
        ev,
        "--backend",
        ("core", "gym"),
        "fly the Rust core as the study does (default) or the gym env",
    )
    ev.add_argument("--pooled", action="store_true", help="evaluate il/policy-all in every env")
    ev.add_argument("--max-time", type=float, help="episode time limit in s (default: the run's)")
    ev.add_argument("--quiet", action="store_true")
    ev.set_defaults(func=_eval)


__all__ = [
    "TRAIN_OPTIONS",
    "add_study_il_options",
    "add_train_options",
    "check_il_args",
    "policy_stem",
    "register",
    "run_il_step",
    "train_config",
]
