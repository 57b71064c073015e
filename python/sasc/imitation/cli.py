"""``sasc il train`` and ``sasc il eval``: the imitation subcommands of ``sasc``.

``sasc il train RUN_DIR [--env ENV] [--epochs N] [--seed S] ...`` trains pi_il on
the run's successful shared-control demonstrations and writes
``RUN_DIR/il/policy-<env or all>.pt`` (state_dict), ``.json`` (configuration) and
``.mlp.json`` (the Rust export). ``sasc il eval RUN_DIR [--episodes N]`` rolls out
pi_il and pi_il-sc in every environment that has a trained policy and writes
``RUN_DIR/il/summary.json`` and figures.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

ENVS = ("open", "moving", "passage")


def policy_stem(run_dir: Path, env: str | None) -> Path:
    """``RUN_DIR/il/policy-<env or all>`` (no suffix)."""
    return Path(run_dir) / "il" / f"policy-{env or 'all'}"


def _train(args: argparse.Namespace) -> int:
    from sasc.imitation.dataset import load_demonstrations
    from sasc.imitation.export import export_mlp
    from sasc.imitation.policy import PolicyConfig
    from sasc.imitation.train import TrainConfig, train_policy

    envs = [args.env] if args.env else [None]
    if args.per_env:
        envs = list(ENVS)
    for env in envs:
        demos = load_demonstrations(args.run_dir, env=env, paradigm=args.paradigm, label=args.label)
        if env is not None and len(demos) == 0 and args.per_env:
            print(f"il train: no successful {args.paradigm} demonstrations in {env}; skipped")
            continue
        config = TrainConfig(
            epochs=args.epochs,
            seed=args.seed,
            lr=args.lr,
            batch_size=args.batch_size,
            patience=args.patience,
            val_fraction=args.val_fraction,
            policy=PolicyConfig(head=args.head),
        )
        print(
            f"il train: {env or 'all envs'}: {len(demos.trajectories)} demonstrations, "
            f"{len(demos)} steps, label {args.label}"
        )
        res = train_policy(demos, config, progress=not args.quiet)
        stem = policy_stem(args.run_dir, env)
        pt, js = res.policy.save(stem)
        mlp = export_mlp(res.policy, stem.with_suffix(".mlp.json"))
        acc = res.policy.metadata.get("val_accuracy")
        print(
            f"il train: wrote {pt}, {js.name}, {mlp.name}; epochs {len(res.history)}, "
            f"best {res.policy.metadata['best_epoch']}, validation accuracy "
            + (json.dumps({k: round(v, 3) for k, v in acc.items()}) if acc else "n/a")
        )
    return 0


def _eval(args: argparse.Namespace) -> int:
    from sasc.imitation.evaluate import evaluate_run

    out = evaluate_run(
        args.run_dir,
        episodes=args.episodes,
        seed=args.seed,
        envs=[args.env] if args.env else None,
        progress=not args.quiet,
        max_time_s=args.max_time,
    )
    print(f"il eval: wrote {out}")
    return 0


def register(subparsers) -> None:
    """Adds ``il train`` and ``il eval`` to the ``sasc`` command's subparsers."""
    il = subparsers.add_parser("il", help="imitation learning from shared-control demonstrations")
    sub = il.add_subparsers(dest="il_command", metavar="ACTION")
    sub.required = True

    tr = sub.add_parser("train", help="behaviour-clone pi_il from a run's demonstrations")
    tr.add_argument("run_dir", type=Path, help="study run directory")
    tr.add_argument("--env", choices=ENVS, help="train on one environment (default: all)")
    tr.add_argument("--per-env", action="store_true", help="one policy per environment")
    tr.add_argument("--epochs", type=int, default=200, help="maximum epochs (default 200)")
    tr.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    tr.add_argument("--lr", type=float, default=1e-3, help="RMSprop learning rate")
    tr.add_argument("--batch-size", type=int, default=256)
    tr.add_argument("--patience", type=int, default=15, help="early-stopping patience")
    tr.add_argument("--val-fraction", type=float, default=0.2)
    tr.add_argument("--head", choices=("factored", "joint"), default="factored")
    tr.add_argument("--label", choices=("u_h", "u"), default="u_h",
                    help="learn the operator's command u_h (default) or the applied u")  # fmt: skip
    tr.add_argument("--paradigm", choices=("shared", "user"), default="shared")
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=_train)

    ev = sub.add_parser("eval", help="roll out pi_il and pi_il-sc; write il/summary.json")
    ev.add_argument("run_dir", type=Path, help="study run directory with trained policies")
    ev.add_argument("--episodes", type=int, default=10, help="episodes per env and policy")
    ev.add_argument("--env", choices=ENVS, help="evaluate one environment only")
    ev.add_argument("--seed", type=int, default=0, help="seed of fresh start states")
    ev.add_argument("--max-time", type=float, help="episode time limit in s (default: the run's)")
    ev.add_argument("--quiet", action="store_true")
    ev.set_defaults(func=_eval)


__all__ = ["policy_stem", "register"]
