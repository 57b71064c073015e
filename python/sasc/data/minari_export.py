"""Study runs as Minari datasets (``pip install sasc[data]``).

One Minari episode per stored trial of one environment: observations are the
recorded states (float32, as the env's observations), actions the applied
``u``, rewards, terminations and truncations the trajectory file's own
``rewards``, ``terminations`` and ``truncations`` (the env's, stored by the
study). Files written before those arrays existed are replayed instead: ``u``
from the trial's seed in the Rust core, which must reproduce every recorded
state (else :class:`ReplayMismatchError`), so the rewards are the ones the
flight earned. Infos (``T + 1`` rows: the reset's, then every step's), fixed-shape
and numeric as ``SharedControl(numeric_info=True)``'s:

- ``u_h``, ``u_a``, ``u`` float64 (2,): NaN at reset;
- ``mode`` int8: -1 at reset, then 0 accepted, 1 blocked, 2 replaced;
- ``time`` float64 (s); ``outcome_code`` int64 (0 flying, 1..4 = ``OUTCOMES``);
- ``obstacles`` float64 (K, 5) NaN-padded (K = the trial's largest count).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from sasc import _sasc
from sasc.envs import ENV_IDS, OUTCOMES
from sasc.envs.reward import episode_ends
from sasc.errors import InvalidArgumentError, SascError
from sasc.study import storage

#: Info keys of every exported step (and of the reset row).
INFO_KEYS = ("u_h", "u_a", "u", "mode", "time", "outcome_code", "obstacles")
#: The env's state always agrees with the recorded one to this (m, rad, s).
REPLAY_TOLERANCE = 1e-9


class ReplayMismatchError(SascError, RuntimeError):
    """A trial's recorded states are not what its seed and actions give."""


def _minari():
    try:
        import minari
    except ImportError as e:  # pragma: no cover - the data extra is missing
        raise ImportError("Minari export needs `pip install sasc[data]`") from e
    return minari


def _replay(row: dict, traj: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, bool]:
    """Rewards (T,), outcome codes (T+1,) and whether the last step terminated."""
    from sasc.operators.episode import core_seed

    core = _sasc.LanderCore(_sasc.preset_layout(row["env"]))
    states = traj["states"]
    core.reset(core_seed(int(row["seed"])))
    first = core.state
    n = len(traj["u"])
    rewards, codes = np.zeros(n), np.zeros(n + 1, dtype=np.int64)
    worst = float(np.max(np.abs(first - states[0])))
    for k, u in enumerate(traj["u"]):
        _, r, _, info = core.step(u)
        s, outcome = core.state, info["outcome"]
        worst = max(worst, float(np.max(np.abs(s - states[k + 1]))))
        rewards[k], codes[k + 1] = r, OUTCOMES.index(outcome)
        if outcome is not None and k + 1 < n:
            worst = math.inf  # the replayed flight ended before the recorded one
            break
    if worst > REPLAY_TOLERANCE:
        raise ReplayMismatchError(
            f"trial {row['trial_id']}: replaying its seed and actions departs from the "
            f"recorded states by {worst:.3g} (> {REPLAY_TOLERANCE:g})"
        )
    return rewards, codes, bool(codes[-1] != 0)


_Steps = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _steps(row: dict, traj: dict[str, np.ndarray]) -> _Steps:
    """Rewards (T,), outcome codes (T+1,), terminations and truncations (T,): the
    file's own, else replayed (files written before the study stored them)."""
    if storage.has_step_arrays(traj):
        terminations = np.asarray(traj["terminations"], dtype=bool)
        codes = np.zeros(len(terminations) + 1, dtype=np.int64)
        if terminations[-1]:
            codes[-1] = OUTCOMES.index(row["outcome"])
        rewards = np.asarray(traj["rewards"], dtype=np.float64)
        return rewards, codes, terminations, np.asarray(traj["truncations"], dtype=bool)
    rewards, codes, terminated = _replay(row, traj)
    ends = episode_ends(len(rewards), OUTCOMES[codes[-1]] if terminated else None)
    return rewards, codes, ends["terminations"], ends["truncations"]


def _infos(traj: dict[str, np.ndarray], codes: np.ndarray) -> dict[str, np.ndarray]:
    nan_row = np.full((1, 2), np.nan)
    infos = {key: np.concatenate([nan_row, traj[key]]) for key in ("u_h", "u_a", "u")}
    infos["mode"] = np.concatenate([[-1], traj["mode"]]).astype(np.int8)
    infos["time"] = np.asarray(traj["t"], dtype=np.float64)
    infos["outcome_code"] = codes
    infos["obstacles"] = np.asarray(traj["obstacles"], dtype=np.float64)
    return infos


def episode_buffers(
    run_dir: str | os.PathLike, env: str, paradigm: str | None = None
) -> Iterator[Any]:
    """``minari.data_collector.EpisodeBuffer`` per stored trial of ``env`` (and ``paradigm``)."""
    from minari.data_collector import EpisodeBuffer

    for i, (row, traj) in enumerate(storage.iter_trajectories(run_dir, env=env, paradigm=paradigm)):
        if len(traj["u"]) == 0:
            continue
        rewards, codes, terminations, truncations = _steps(row, traj)
        yield EpisodeBuffer(
            id=i,
            seed=int(row["seed"]),
            observations=traj["states"].astype(np.float32),
            actions=traj["u"].astype(np.float32),
            rewards=rewards.tolist(),
            terminations=terminations.tolist(),
            truncations=truncations.tolist(),
            infos=_infos(traj, codes),
        )


def run_env_spec(run_dir: str | os.PathLike, env: str) -> Any:
    """The Gymnasium spec of the world a run's trials of ``env`` were flown in: the
    registered id, with the run's ``env_kwargs`` config (``--option env_kwargs=...``) in
    its kwargs, so that ``dataset.recover_environment()`` rebuilds that world and not
    the default one."""
    import dataclasses

    import gymnasium as gym

    from sasc.operators.trial import trial_options
    from sasc.operators.trial_env import env_config

    spec = gym.spec(ENV_IDS[env])
    cfg = env_config(trial_options(storage.load_config(run_dir)))
    return spec if cfg is None else dataclasses.replace(spec, kwargs={**spec.kwargs, "config": cfg})


def to_minari(
    run_dir: str | os.PathLike,
    dataset_id: str,
    *,
    env: str | None = None,
    paradigm: str | None = "shared",
    author: str | None = None,
    author_email: str | None = None,
    description: str | None = None,
    code_permalink: str | None = None,
) -> Any:
    """Writes a study run's trials of one env as the Minari dataset ``dataset_id``.

    Args:
        run_dir: the study's run directory.
        dataset_id: Minari id, e.g. ``"sasc/passage-shared-v0"``.
        env: env key (``"open"``, ``"moving"``, ``"passage"``); default: the
            run's only env (a run with several needs one named).
        paradigm: ``"shared"`` (default), ``"user"``, or None for both.
        author, author_email, description, code_permalink: Minari's dataset metadata
            (default description: the run, env, paradigm and fields).

    Returns:
        The ``minari.MinariDataset`` (under ``$MINARI_DATASETS_PATH`` or ``~/.minari``).

    Raises:
        InvalidArgumentError: no such env in the run, or no trials selected.
        ReplayMismatchError: a trajectory file without stored rewards (written
            before they were) does not replay from its seed.
    """
    minari = _minari()
    run_dir = Path(run_dir)
    envs = sorted({row["env"] for row in storage.load_trials(run_dir)})
    if env is None:
        if len(envs) != 1:
            raise InvalidArgumentError(f"env: the run has envs {envs}; name one")
        env = envs[0]
    if env not in envs:
        raise InvalidArgumentError(f"env: expected one of the run's envs {envs}, got {env!r}")
    buffers = list(episode_buffers(run_dir, env, paradigm))
    if not buffers:
        raise InvalidArgumentError(f"paradigm: no {paradigm} trials of {env} in {run_dir}")
    import sasc

    spec = run_env_spec(run_dir, env)
    return minari.create_dataset_from_buffers(
        dataset_id=dataset_id,
        buffer=buffers,
        env=spec,
        eval_env=spec,  # the world it was flown in, said explicitly (Minari's default too)
        algorithm_name=f"sasc study ({paradigm or 'all paradigms'})",
        author=author,
        author_email=author_email,
        code_permalink=code_permalink,
        description=description
        or f"sasc study run {run_dir.name}: {len(buffers)} {paradigm or ''} trials of {env}; "
        "actions = applied u; infos u_h, u_a, u, mode, time, outcome_code, obstacles",
        requirements=[f"sasc=={sasc.__version__}"],
    )


def load_minari_dataset(dataset_id: str) -> Any:
    """``minari.load_dataset(dataset_id)``; a missing dataset is an InvalidArgumentError
    saying where it was looked for."""
    minari = _minari()
    try:
        return minari.load_dataset(dataset_id)
    except FileNotFoundError as e:
        raise InvalidArgumentError(
            f"dataset: no Minari dataset {dataset_id!r} ({e}); write one with "
            "`sasc data to-minari`, or set MINARI_DATASETS_PATH to where it is"
        ) from None


def dataset_env(dataset: Any) -> str:
    """The sasc env key (``"open"``, ``"moving"``, ``"passage"``) of a dataset's env.

    Raises:
        InvalidArgumentError: the dataset was not recorded in a sasc lander env.
    """
    spec = dataset.spec.env_spec
    env_id = getattr(spec, "id", None)
    for key, registered in ENV_IDS.items():
        if registered == env_id:
            return key
    raise InvalidArgumentError(
        f"dataset: {dataset.spec.dataset_id} was recorded in {env_id!r}; expected one of "
        f"the sasc envs {sorted(ENV_IDS.values())}"
    )


def demonstrations(
    dataset: Any, env: str | None = None, label: str = "u_h", outcome: str | None = None
) -> Any:
    """A Minari dataset written by :func:`to_minari` as
    :class:`sasc.imitation.Demonstrations` (for ``train_policy``).

    Args:
        dataset: a ``minari.MinariDataset`` or its id.
        env: the env key the episodes were flown in (default: the dataset's,
            :func:`dataset_env`).
        label: ``"u_h"`` (the operator's command) or ``"u"`` (the applied action).
        outcome: keep only the episodes that ended so (e.g. ``"success"``, what
            ``sasc il train`` learns from); None keeps every episode.
    """
    from sasc.imitation.dataset import Trajectory, from_trajectories

    if isinstance(dataset, str):
        dataset = load_minari_dataset(dataset)
    if env is None:
        env = dataset_env(dataset)
    if outcome is not None and outcome not in OUTCOMES[1:]:
        raise InvalidArgumentError(f"outcome: expected one of {OUTCOMES[1:]}, got {outcome!r}")
    trajectories = []
    for ep in dataset.iterate_episodes():
        info = ep.infos
        missing = [k for k in INFO_KEYS if k not in info]
        if missing:
            raise InvalidArgumentError(f"dataset: episode {ep.id} lacks infos {missing}")
        if outcome is not None and int(info["outcome_code"][-1]) != OUTCOMES.index(outcome):
            continue
        trajectories.append(
            Trajectory(
                trial_id=f"minari-{ep.id}",
                row={"env": env, "seed": None},
                t=np.asarray(info["time"], dtype=np.float64),
                states=np.asarray(ep.observations, dtype=np.float64),
                u_h=np.asarray(info["u_h"][1:], dtype=np.float64),
                u_a=np.asarray(info["u_a"][1:], dtype=np.float64),
                u=np.asarray(ep.actions, dtype=np.float64),
                mode=np.asarray(info["mode"][1:], dtype=np.int8),
                obstacles=np.asarray(info["obstacles"], dtype=np.float64),
            )
        )
    filters = {"minari": dataset.spec.dataset_id, "outcome": outcome}
    return from_trajectories(trajectories, label=label, filters=filters)
