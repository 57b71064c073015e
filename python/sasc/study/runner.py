"""Run (or resume) a study: the protocol, a trial function, an executor, storage.

A *trial function* has the signature::

    trial_fn(spec: TrialSpec, operator_state: dict | None, config: dict)
        -> (record: dict, trajectory: dict[str, np.ndarray], new_operator_state: dict)

``record`` holds exactly :data:`~sasc.study.storage.RECORD_COLUMNS` (compute them with
:func:`~sasc.study.storage.trial_metrics`), ``operator_state`` is ``None`` before a
participant's first trial, and the function must be an importable top-level callable
(it is pickled to worker processes). It is named in the config as ``"module:attr"``.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass
from pathlib import Path

from sasc.errors import InvalidArgumentError, SascError
from sasc.study.executors import TaskError, make_executor
from sasc.study.protocol import ENVS, Protocol, TrialSpec, build_protocol
from sasc.study.storage import (
    RECORD_COLUMNS,
    StorageError,
    encode_trajectory,
    init_run,
    load_config,
    load_operator_state,
    remove_stale_temp_files,
    repair_run,
    rewrite_trials_sorted,
    run_lock,
    store_trial,
)

#: Trial function of the real study (simulated operators flying the lander).
DEFAULT_TRIAL_FN = "sasc.operators.trial:run_trial"
#: Who flies a study, as ``config["options"]["operator"]`` says: people (human
#: sessions) or simulated participants (every study without that option).
OPERATOR_HUMAN, OPERATOR_SIMULATED = "human", "simulated"
OPERATOR_KINDS: tuple[str, ...] = (OPERATOR_SIMULATED, OPERATOR_HUMAN)
#: Whom an analysis selects (``sasc study report --operator``): one kind, or all of them.
ALL_OPERATORS = "all"
OPERATOR_CHOICES: tuple[str, ...] = (*OPERATOR_KINDS, ALL_OPERATORS)
_CONFIG_VERSION = 1


class TrialFunctionError(SascError, RuntimeError):
    """The trial function could not be imported, failed, or returned a bad result."""


@dataclass(frozen=True)
class RunResult:
    """What :func:`run_study` did.

    Attributes:
        run_dir: the run directory.
        n_total: trials in the protocol.
        n_skipped: trials already stored before this call (resume).
        n_run: trials run by this call.
    """

    run_dir: Path
    n_total: int
    n_skipped: int
    n_run: int


def study_config(
    n_participants: int = 20,
    trials_per_cell: int = 10,
    envs=ENVS,
    seed: int = 0,
    trial_fn: str = DEFAULT_TRIAL_FN,
    options: dict | None = None,
) -> dict:
    """The configuration of a study, as stored in ``config.json``.

    Args:
        n_participants: even number of participants (default: the paper's 20).
        trials_per_cell: trials per environment per paradigm (default 10).
        envs: environment keys (default all three, paper order).
        seed: study seed.
        trial_fn: ``"module:attr"`` of the trial function.
        options: JSON-able options passed to the trial function in ``config["options"]``.

    Returns:
        The config dict (validated: the protocol is built once to check it).
    """
    protocol = build_protocol(n_participants, trials_per_cell, envs, seed)
    if not isinstance(trial_fn, str) or ":" not in trial_fn:
        raise InvalidArgumentError(f"trial_fn must be 'module:attr', got {trial_fn!r}")
    if options is not None and not isinstance(options, dict):
        raise InvalidArgumentError(f"options must be a dict, got {type(options).__name__}")
    return {
        "version": _CONFIG_VERSION,
        **protocol.to_config(),
        "trial_fn": trial_fn,
        "options": dict(options or {}),
    }


def operator_kind(config: dict) -> str:
    """:data:`OPERATOR_HUMAN` or :data:`OPERATOR_SIMULATED`: who flies the study of ``config``."""
    options = config.get("options") or {}
    human = isinstance(options, dict) and options.get("operator") == OPERATOR_HUMAN
    return OPERATOR_HUMAN if human else OPERATOR_SIMULATED


def protocol_from_config(config: dict) -> Protocol:
    """Rebuild the protocol a config describes."""
    try:
        return build_protocol(
            config["n_participants"],
            config["trials_per_cell"],
            tuple(config["envs"]),
            config["seed"],
        )
    except KeyError as e:
        raise InvalidArgumentError(f"study config lacks the key {e}") from None


def resolve_trial_fn(name: str):
    """Import a trial function named ``"module:attr"``.

    Raises:
        TrialFunctionError: with the import error, if it cannot be imported.
    """
    module, _, attr = name.partition(":")
    try:
        fn = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as e:
        hint = (
            " (it is provided by sasc.operators; is that part of sasc installed?)"
            if name == DEFAULT_TRIAL_FN
            else ""
        )
        raise TrialFunctionError(f"cannot import the trial function {name!r}{hint}: {e}") from e
    if not callable(fn):
        raise TrialFunctionError(f"trial function {name!r} is not callable")
    return fn


def _run_one(trial_fn, spec: TrialSpec, state, config: dict):
    """Worker-side task: one trial. Top level so it pickles.

    The trajectory is validated and encoded to ``.npz`` bytes here, in the worker,
    so the parent (which stores every trial) only writes bytes.
    """
    out = trial_fn(spec, state, config)
    if not (isinstance(out, tuple) and len(out) == 3):
        raise TrialFunctionError(
            f"trial {spec.trial_id}: the trial function must return (record, trajectory, "
            f"new_operator_state), got {type(out).__name__}"
        )
    record, traj, new_state = out
    _row(spec, record)  # a bad record is the first thing to report
    try:
        encoded = encode_trajectory(traj)
    except ValueError as e:
        raise TrialFunctionError(f"trial {spec.trial_id}: bad result: {e}") from e
    return record, encoded, new_state


def _row(spec: TrialSpec, record) -> dict:
    if not isinstance(record, dict) or set(record) != set(RECORD_COLUMNS):
        got = sorted(record) if isinstance(record, dict) else type(record).__name__
        raise TrialFunctionError(
            f"trial {spec.trial_id}: record must have exactly the keys {list(RECORD_COLUMNS)} "
            f"(use sasc.study.storage.trial_metrics), got {got}"
        )
    return {**spec.to_dict(), **record}


def _done_prefix(protocol: Protocol, done_ids: set[str]) -> dict[int, int]:
    """Number of stored trials per participant; they must be a prefix of its sequence."""
    counts = {}
    for plan in protocol.participants:
        flags = [t.trial_id in done_ids for t in plan.trials]
        m = sum(flags)
        if not all(flags[:m]):
            raise StorageError(
                f"participant {plan.key}: stored trials are not a prefix of its sequence; "
                "the run directory was modified by hand"
            )
        counts[plan.participant] = m
    return counts


def run_study(
    out_dir: str | os.PathLike,
    config: dict | None = None,
    *,
    trial_fn=None,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> RunResult:
    """Run a study into ``out_dir``, resuming whatever is already stored there.

    Args:
        out_dir: run directory (created if missing).
        config: study config from :func:`study_config`; ``None`` resumes the config
            stored in ``out_dir`` (or, for a new directory, the full paper protocol).
        trial_fn: callable overriding ``config["trial_fn"]`` (must be importable
            top-level for the process executors).
        executor: ``"local"``, ``"serial"`` or ``"ray"``.
        workers: local worker processes (default: number of cores).
        address: Ray cluster address.
        progress: show a tqdm progress bar over trials.

    Returns:
        A :class:`RunResult`. ``trials.csv`` ends sorted in protocol order, so the same
        config gives the same file whatever the worker count or interruptions.

    Raises:
        ConfigMismatchError: if ``out_dir`` holds a study with another config.
        RunLockedError: if another live process is running into ``out_dir``.
        TrialFunctionError: if the trial function cannot be imported or a trial fails.
    """
    out_dir = Path(out_dir)
    if config is None:
        try:
            config = load_config(out_dir)
        except FileNotFoundError:
            config = study_config()
    config = {k: v for k, v in config.items() if k != "created_with"}
    protocol = protocol_from_config(config)
    fn = trial_fn if trial_fn is not None else resolve_trial_fn(config["trial_fn"])
    with run_lock(out_dir):
        return _run_locked(out_dir, config, protocol, fn, executor, workers, address, progress)


def _run_locked(out_dir, config, protocol, fn, executor, workers, address, progress) -> RunResult:
    """:func:`run_study` while holding the run directory's writer lock."""
    init_run(out_dir, config)
    remove_stale_temp_files(out_dir)
    done = {r["trial_id"] for r in repair_run(out_dir)}
    counts = _done_prefix(protocol, done)
    n_skipped = sum(counts.values())
    order = [t.trial_id for t in protocol.trials()]

    from tqdm.auto import tqdm  # noqa: PLC0415 - keep import cheap for library users

    bar = tqdm(
        total=len(order), initial=n_skipped, unit="trial", disable=not progress, desc="study"
    )
    n_run = 0
    try:
        with make_executor(executor, workers, address) as ex:
            for plan in protocol.participants:
                m = counts[plan.participant]
                if m < len(plan.trials):
                    state = load_operator_state(out_dir, plan.participant, m - 1)
                    spec = plan.trials[m]
                    ex.submit(spec, _run_one, fn, spec, state, config)
            while ex.pending():
                try:
                    spec, (record, traj, new_state) = ex.next_done()
                except TaskError as e:
                    if isinstance(e.error, TrialFunctionError):
                        raise e.error from None
                    raise TrialFunctionError(f"trial {e.tag.trial_id} failed: {e}") from e.error
                try:
                    store_trial(out_dir, _row(spec, record), traj, new_state)
                except ValueError as e:
                    raise TrialFunctionError(f"trial {spec.trial_id}: bad result: {e}") from e
                n_run += 1
                bar.update(1)
                plan = protocol.participants[spec.participant]
                if spec.position + 1 < len(plan.trials):
                    nxt = plan.trials[spec.position + 1]
                    ex.submit(nxt, _run_one, fn, nxt, new_state, config)
    finally:
        bar.close()
    rewrite_trials_sorted(out_dir, order)
    return RunResult(out_dir, len(order), n_skipped, n_run)


__all__ = [
    "ALL_OPERATORS",
    "DEFAULT_TRIAL_FN",
    "OPERATOR_CHOICES",
    "OPERATOR_HUMAN",
    "OPERATOR_KINDS",
    "OPERATOR_SIMULATED",
    "RunResult",
    "TrialFunctionError",
    "operator_kind",
    "protocol_from_config",
    "resolve_trial_fn",
    "run_study",
    "study_config",
]
