"""The imitation pipeline of a study run: train pi_il, then evaluate pi_il and pi_il-sc.

**Setting: one policy per environment** (the paper's, and the default). The
network's input is the 6-D lander state only (paper Section 4.2.3); nothing in it
says which environment the lander is in, and the demonstrated behaviours differ
per environment (a free flight, timing the moving obstacles, threading the
passage), so a single policy for all environments would have to average
incompatible behaviours at the same states. The paper shows reproductions per
environment (Figs. 6-7). ``pooled=True`` trains one policy on every environment's
demonstrations (for comparison; ``il/policy-all``).

``sasc il train RUN_DIR`` = :func:`train_run`, ``sasc il train --dataset ID --out DIR``
= :func:`train_dataset` (a Minari dataset written by ``sasc data to-minari``),
``sasc il eval RUN_DIR`` =
:func:`sasc.imitation.evaluate.evaluate_run`, and ``sasc study run --with-il``
calls :func:`run_il` after the study, then rebuilds the report.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from sasc.study.protocol import ENVS

if TYPE_CHECKING:  # torch is imported only when training
    from sasc.imitation.dataset import Demonstrations
    from sasc.imitation.train import TrainConfig

POLICY_SUFFIXES = (".pt", ".json", ".mlp.json")


def policy_stem(run_dir: str | Path, env: str | None) -> Path:
    """``RUN_DIR/il/policy-<env or all>`` (no suffix)."""
    return Path(run_dir) / "il" / f"policy-{env or 'all'}"


@dataclass
class TrainedPolicy:
    """What :func:`train_run` wrote for one environment (or ``env=None``: pooled).

    Attributes:
        env: environment key, None for the pooled policy.
        stem: the policy's file stem (``.pt``, ``.json``, ``.mlp.json``).
        n_demonstrations, n_steps: size of the training set.
        epochs_run, best_epoch: the learning curve's length and the kept epoch.
        val_accuracy: per-axis validation accuracy (None without validation).
    """

    env: str | None
    stem: Path
    n_demonstrations: int
    n_steps: int
    epochs_run: int
    best_epoch: int
    val_accuracy: dict | None


def _run_envs(run_dir: Path) -> tuple[str, ...]:
    from sasc.study.storage import load_config

    try:
        return tuple(load_config(run_dir).get("envs") or ENVS)
    except (FileNotFoundError, ValueError):
        return ENVS


def _remove_policy(stem: Path) -> bool:
    gone = False
    for suffix in POLICY_SUFFIXES:
        f = stem.with_suffix(suffix)
        if f.exists():
            f.unlink()
            gone = True
    return gone


def _train_one(
    demos: Demonstrations,
    env: str | None,
    stem: Path,
    config: TrainConfig,
    progress: bool,
    log: Callable[[str], None],
    what: str,
) -> TrainedPolicy:
    """Trains pi_il on ``demos`` and writes ``stem``'s ``.pt``, ``.json`` and ``.mlp.json``."""
    from sasc.imitation.export import export_mlp
    from sasc.imitation.train import train_policy

    log(
        f"il train: {what}{len(demos.trajectories)} demonstrations, "
        f"{len(demos)} steps, label {demos.label}"
    )
    res = train_policy(demos, config, progress=progress)
    stem.parent.mkdir(parents=True, exist_ok=True)
    res.policy.save(stem)
    export_mlp(res.policy, stem.with_suffix(".mlp.json"))
    meta = res.policy.metadata
    acc = meta.get("val_accuracy")
    log(
        f"il train: wrote {stem}.{{pt,json,mlp.json}}; epochs {len(res.history)}, "
        f"best {meta['best_epoch']}, validation accuracy "
        + (json.dumps({k: round(v, 3) for k, v in acc.items()}) if acc else "n/a")
    )
    return TrainedPolicy(
        env=env,
        stem=stem,
        n_demonstrations=len(demos.trajectories),
        n_steps=len(demos),
        epochs_run=len(res.history),
        best_epoch=int(meta["best_epoch"]),
        val_accuracy=acc,
    )


def train_run(
    run_dir: str | Path,
    *,
    envs: list[str] | None = None,
    pooled: bool = False,
    config: TrainConfig | None = None,
    paradigm: str = "shared",
    label: str = "u_h",
    progress: bool = True,
    log=print,
) -> list[TrainedPolicy]:
    """Trains pi_il on a run's successful demonstrations and exports it for Rust.

    Args:
        run_dir: the study run directory.
        envs: environments to train (default: the run's); not with ``pooled``.
        pooled: one policy on all the environments' demonstrations
            (``il/policy-all``) instead of one per environment.
        config: training hyper-parameters (default :class:`TrainConfig`).
        paradigm: which trials are demonstrations (``"shared"``: the paper's).
        label: ``"u_h"`` (default) or ``"u"`` (see :mod:`sasc.imitation.dataset`).
        progress: tqdm bars.
        log: called with one line of text per environment (None: silent).

    Returns:
        One entry per trained policy. An environment without successful
        demonstrations is skipped, and a policy left from an earlier training of
        that environment is removed (evaluation must not use a stale policy).

    Raises:
        InvalidArgumentError: no environment had any demonstration to train on, or
            ``envs`` with ``pooled``.
    """
    from sasc.errors import InvalidArgumentError
    from sasc.imitation.dataset import load_demonstrations
    from sasc.imitation.train import TrainConfig

    if pooled and envs:  # the pooled policy learns every env: envs would be ignored
        raise InvalidArgumentError(
            f"envs: not with pooled (policy-all is trained on every env), got {list(envs)}"
        )
    run_dir = Path(run_dir)
    config = config or TrainConfig()
    log = log or (lambda _msg: None)
    targets: list[str | None] = [None] if pooled else list(envs or _run_envs(run_dir))
    done: list[TrainedPolicy] = []
    for env in targets:
        demos = load_demonstrations(run_dir, env=env, paradigm=paradigm, label=label)
        name = env or "all envs"
        stem = policy_stem(run_dir, env)
        if len(demos) == 0:
            stale = _remove_policy(stem)
            log(
                f"il train: {name}: no successful {paradigm} demonstrations; skipped"
                + (f" (removed the stale {stem.name})" if stale else "")
            )
            continue
        done.append(_train_one(demos, env, stem, config, progress, log, f"{name}: "))
    if not done:
        raise InvalidArgumentError(
            f"run_dir: {run_dir} has no successful {paradigm} demonstrations to train on"
        )
    return done


def train_dataset(
    dataset_id: str,
    out_dir: str | Path,
    *,
    config: TrainConfig | None = None,
    label: str = "u_h",
    progress: bool = True,
    log: Callable[[str], None] | None = print,
) -> TrainedPolicy:
    """Trains pi_il on the successful episodes of a Minari dataset (``minari.load_dataset``).

    The dataset is one written by ``sasc data to-minari`` (one env; infos ``u_h``,
    ``mode``, ... as :data:`sasc.data.minari_export.INFO_KEYS`). The policy goes
    where :func:`train_run` puts a run's: ``OUT_DIR/il/policy-<env>``.

    Args:
        dataset_id: the Minari id, e.g. ``"sasc/passage-shared-v0"`` (looked up
            under ``$MINARI_DATASETS_PATH``, default ``~/.minari/datasets``).
        out_dir: where ``il/policy-<env>.{pt,json,mlp.json}`` are written.
        config, label, progress, log: as :func:`train_run`.

    Raises:
        InvalidArgumentError: no such dataset, a dataset of an env that is not a sasc
            env, or one without successful episodes.
    """
    from sasc.data.minari_export import dataset_env, demonstrations, load_minari_dataset
    from sasc.errors import InvalidArgumentError
    from sasc.imitation.train import TrainConfig

    dataset = load_minari_dataset(dataset_id)
    env = dataset_env(dataset)
    demos = demonstrations(dataset, env, label=label, outcome="success")
    if len(demos) == 0:
        raise InvalidArgumentError(
            f"dataset: {dataset_id} has no successful episode to train on "
            f"({dataset.total_episodes} episodes)"
        )
    return _train_one(
        demos,
        env,
        policy_stem(out_dir, env),
        config or TrainConfig(),
        progress,
        log or (lambda _msg: None),
        f"{dataset_id} ({env}): ",
    )


def run_il(
    run_dir: str | Path,
    *,
    config: TrainConfig | None = None,
    episodes: int = 10,
    seed: int = 0,
    pooled: bool = False,
    progress: bool = True,
    log=print,
) -> Path:
    """Trains (per environment) and evaluates pi_il / pi_il-sc on a study run.

    Args:
        run_dir: the study run directory.
        config: training hyper-parameters.
        episodes: evaluation episodes per environment and policy.
        seed: seed of the evaluation's fresh start states.
        pooled: one policy for all environments (see :func:`train_run`).
        progress: tqdm bars and per-env lines.
        log: line printer (None: silent).

    Returns:
        The path of ``il/summary.json``.
    """
    from sasc.imitation.evaluate import evaluate_run

    train_run(run_dir, config=config, pooled=pooled, progress=progress, log=log)
    # pooled: evaluate the policy-all just trained, never a per-env policy left from before.
    return evaluate_run(
        run_dir, episodes=episodes, seed=seed, progress=progress and bool(log), pooled=pooled
    )


__all__ = ["ENVS", "TrainedPolicy", "policy_stem", "run_il", "train_dataset", "train_run"]
