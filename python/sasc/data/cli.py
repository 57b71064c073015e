"""``sasc data to-minari RUN_DIR --dataset-id ID``: a study run as a Minari dataset."""

from __future__ import annotations

import argparse

from sasc.study.protocol import ENVS, PARADIGMS


def _to_minari(args: argparse.Namespace) -> int:
    from sasc.data.minari_export import to_minari

    paradigm = None if args.paradigm == "all" else args.paradigm
    ds = to_minari(
        args.run_dir,
        args.dataset_id,
        env=args.env,
        paradigm=paradigm,
        author=args.author,
        author_email=args.author_email,
        description=args.description,
        code_permalink=args.code_permalink,
    )
    print(
        f"wrote Minari dataset {args.dataset_id}: {ds.total_episodes} episodes, "
        f"{ds.total_steps} steps"
    )
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Adds ``sasc data to-minari``."""
    from sasc.cli import add_command_group

    sub = add_command_group(subparsers, "data", "export study runs (Minari datasets)", "ACTION")
    p = sub.add_parser(
        "to-minari",
        help="write a run's trials of one env as a Minari dataset",
        description="One episode per stored trial; actions = the applied u; rewards and "
        "terminations as the trajectory files store them (files written before they were "
        "stored: replayed from the trial's seed, checked against the recorded states). "
        "Datasets go under $MINARI_DATASETS_PATH (default ~/.minari/datasets).",
    )
    p.add_argument("run_dir", help="the study's run directory")
    p.add_argument("--dataset-id", required=True, help="e.g. sasc/passage-shared-v0")
    p.add_argument("--env", choices=ENVS, default=None, help="env key (default: the run's only)")
    p.add_argument(
        "--paradigm", choices=(*PARADIGMS, "all"), default="shared", help="default: shared"
    )
    # Minari's metadata (it warns when a field is missing): who made the dataset, what
    # it is, and the code that made it.
    p.add_argument("--author", help="the dataset's author (Minari metadata)")
    p.add_argument("--author-email", help="the author's contact (Minari metadata)")
    p.add_argument(
        "--description", help="what the dataset is (default: the run, env, paradigm, fields)"
    )
    p.add_argument(
        "--code-permalink", help="a link to the code that made the run (Minari metadata)"
    )
    p.set_defaults(func=_to_minari)
