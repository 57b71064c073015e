"""``sasc il train`` and ``sasc il eval``: the imitation subcommands of ``sasc``.

``sasc il train RUN_DIR [--env ENV ...] [--pooled] [--epochs N] [--seed S] ...``
trains pi_il on the run's successful shared-control demonstrations, one policy per
environment (the paper's setting, see :mod:`sasc.imitation.pipeline`), and writes
``RUN_DIR/il/policy-<env>.pt`` (state_dict), ``.json`` (configuration) and
``.mlp.json`` (the Rust export); ``--pooled`` trains one ``policy-all`` instead.
``sasc il eval RUN_DIR [--episodes N]`` rolls out pi_il and pi_il-sc in every
environment that has a trained policy and writes ``RUN_DIR/il/summary.json`` and
figures.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sasc.imitation.pipeline import ENVS, policy_stem


def train_config(args: argparse.Namespace):
    """The :class:`TrainConfig` of parsed ``il train`` options."""
    from sasc.imitation.policy import PolicyConfig
    from sasc.imitation.train import TrainConfig

    return TrainConfig(
        epochs=args.epochs,
        seed=args.seed,
        lr=args.lr,
        batch_size=args.batch_size,
        patience=args.patience,
        val_fraction=args.val_fraction,
        policy=PolicyConfig(head=args.head),
    )


def _train(args: argparse.Namespace) -> int:
    from sasc.imitation.pipeline import train_run

    train_run(
        args.run_dir,
        envs=args.env,
        pooled=args.pooled,
        config=train_config(args),
        paradigm=args.paradigm,
        label=args.label,
        progress=not args.quiet,
    )
    return 0


def _eval(args: argparse.Namespace) -> int:
    from sasc.imitation.evaluate import evaluate_run

    out = evaluate_run(
        args.run_dir,
        episodes=args.episodes,
        seed=args.seed,
        envs=args.env,
        progress=not args.quiet,
        max_time_s=args.max_time,
        starts=args.starts,
        backend=args.backend,
        pooled=args.pooled,
    )
    print(f"il eval: wrote {out}")
    return 0


def add_train_options(p: argparse.ArgumentParser) -> None:
    """The training hyper-parameter options (shared with ``sasc study run --with-il``)."""
    from sasc.imitation.train import TrainConfig

    d = TrainConfig()
    p.add_argument("--epochs", type=int, default=d.epochs, help=f"maximum epochs ({d.epochs})")
    p.add_argument("--batch-size", type=int, default=d.batch_size, help=f"({d.batch_size})")
    p.add_argument(
        "--patience",
        type=int,
        default=d.patience,
        help=f"early-stopping patience in epochs ({d.patience})",
    )
    p.add_argument("--lr", type=float, default=d.lr, help=f"RMSprop learning rate ({d.lr})")
    p.add_argument(
        "--val-fraction",
        type=float,
        default=d.val_fraction,
        help=f"share of demonstrations held out for early stopping ({d.val_fraction})",
    )
    p.add_argument("--head", choices=("factored", "joint"), default="factored")


def register(subparsers) -> None:
    """Adds ``il train`` and ``il eval`` to the ``sasc`` command's subparsers."""
    il = subparsers.add_parser("il", help="imitation learning from shared-control demonstrations")
    sub = il.add_subparsers(dest="il_command", metavar="ACTION")
    sub.required = True

    tr = sub.add_parser("train", help="behaviour-clone pi_il from a run's demonstrations")
    tr.add_argument("run_dir", type=Path, help="study run directory")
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
    tr.add_argument(
        "--label",
        choices=("u_h", "u"),
        default="u_h",
        help="learn the operator's command u_h (default) or the applied u",
    )
    tr.add_argument("--paradigm", choices=("shared", "user"), default="shared")
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=_train)

    ev = sub.add_parser("eval", help="roll out pi_il and pi_il-sc; write il/summary.json")
    ev.add_argument("run_dir", type=Path, help="study run directory with trained policies")
    ev.add_argument("--episodes", type=int, default=10, help="episodes per env and policy")
    ev.add_argument("--env", nargs="+", choices=ENVS, help="evaluate these environments only")
    ev.add_argument("--seed", type=int, default=0, help="seed of the fresh start states")
    ev.add_argument(
        "--starts",
        choices=("fresh", "demonstrations"),
        default="fresh",
        help="fresh held-out starts (default) or the demonstrations' own",
    )
    ev.add_argument(
        "--backend",
        choices=("core", "gym"),
        default="core",
        help="fly the Rust core as the study does (default) or the gym env",
    )
    ev.add_argument("--pooled", action="store_true", help="evaluate il/policy-all in every env")
    ev.add_argument("--max-time", type=float, help="episode time limit in s (default: the run's)")
    ev.add_argument("--quiet", action="store_true")
    ev.set_defaults(func=_eval)


__all__ = ["add_train_options", "policy_stem", "register", "train_config"]
