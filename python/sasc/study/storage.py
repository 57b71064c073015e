"""The run directory of a study (CONTRACTS.md, "Study storage").

Layout of one run directory::

    config.json                  the study configuration (protocol + trial function)
    trials.csv                   one row per finished trial (:mod:`sasc.study.table`)
    trajectories/<trial_id>.npz  t, states, u_h, u_a, u, mode, obstacles
                                 (+ rewards, terminations, truncations;
                                 :mod:`sasc.study.trajectory`)
    operators/<pNN>.json         operator learning state after its last stored trial

Crash safety: every file is replaced atomically (:mod:`sasc.study.files`). The config
and rewritten ``trials.csv`` are also fsynced (file and directory). The per-trial
trajectory and operator files are not fsynced themselves (five fsyncs per trial were
most of the study's bookkeeping): the one fsync per trial is the row's, which on a
journaling filesystem (ext4 ``data=ordered``, XFS) also commits the renames before it;
a kill loses at most the trials in flight. Per trial the order of writes is
trajectory, operator state, row. Because the operator file is written before the row,
it keeps the state after the newest trial *and* the state before it (``previous``), so
a kill between the two writes still resumes exactly.

This module is the run directory; it re-exports the names of its parts (file I/O,
the trial table, the trajectory contract, and :func:`~sasc.analysis.metrics.trial_metrics`)
so that ``sasc.study.storage.X`` keeps working for each of them.
"""

from __future__ import annotations

import contextlib
import json
import os
import zipfile
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from sasc.analysis.metrics import trial_metrics
from sasc.errors import InvalidArgumentError
from sasc.study.files import (
    ConfigMismatchError,
    CorruptFileError,
    RunLockedError,
    StorageError,
    atomic_save_npz,
    atomic_write_bytes,
    atomic_write_json,
    encode_npz,
    read_json,
    run_lock,
)
from sasc.study.protocol import participant_key
from sasc.study.table import (
    RECORD_COLUMNS,
    SPEC_COLUMNS,
    TRIAL_COLUMNS,
    TRIALS_FILE,
    append_row,
    format_row,
    load_trials,
    repair_run,
    rewrite_trials_sorted,
)
from sasc.study.trajectory import (
    MODE_ACCEPTED,
    MODE_BLOCKED,
    MODE_REPLACED,
    STEP_KEYS,
    TRAJ_DIR,
    TRAJECTORY_KEYS,
    has_step_arrays,
    trajectory_path,
    validate_trajectory,
)

CONFIG_FILE = "config.json"
OPERATORS_DIR = "operators"
#: Keys of ``config.json`` that describe the machine, not the study (not compared on resume).
CONFIG_METADATA_KEYS = frozenset({"created_with"})


class EncodedTrajectory:
    """A validated trajectory already encoded as ``.npz`` bytes (see :func:`encode_trajectory`).

    :func:`store_trial` accepts it in place of the arrays and writes the bytes as they
    are. Attributes: ``data`` (bytes), ``n_steps`` (T).
    """

    __slots__ = ("data", "n_steps")

    def __init__(self, data: bytes, n_steps: int) -> None:
        self.data = data
        self.n_steps = n_steps


def encode_trajectory(traj: dict) -> EncodedTrajectory:
    """Validate a trajectory (:func:`validate_trajectory`) and encode its ``.npz`` bytes.

    The file written from it is byte-identical to :func:`save_trajectory`'s.

    Raises:
        InvalidArgumentError: as :func:`validate_trajectory`.
    """
    arrays = validate_trajectory(traj)
    return EncodedTrajectory(encode_npz(arrays), int(arrays["mode"].shape[0]))


def remove_stale_temp_files(run_dir: str | os.PathLike) -> int:
    """Delete the temp files (``.<name>.*.tmp``) a killed writer left; returns how many.

    Call it only while holding :func:`run_lock` (a live writer's temp files are in use).
    """
    n = 0
    run_dir = Path(run_dir)
    for d in (run_dir, run_dir / TRAJ_DIR, run_dir / OPERATORS_DIR):
        with contextlib.suppress(FileNotFoundError):
            for name in os.listdir(d):
                if name.startswith(".") and name.endswith(".tmp"):
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(d / name)
                        n += 1
    return n


# ----------------------------------------------------------------------------- config


def _canonical(obj):
    # JSON round trip so tuples/lists and int/float spellings compare as stored.
    return json.loads(json.dumps(obj, sort_keys=True))


def init_run(run_dir: str | os.PathLike, config: dict) -> Path:
    """Create a run directory, or check that an existing one holds the same study.

    Args:
        run_dir: directory of the run (created if missing).
        config: the study configuration (JSON-able dict).

    Returns:
        The run directory as a ``Path``.

    Raises:
        ConfigMismatchError: if ``run_dir/config.json`` exists with a different study.
    """
    run_dir = Path(run_dir)
    if not isinstance(config, dict):
        raise InvalidArgumentError(f"config must be a dict, got {type(config).__name__}")
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / TRAJ_DIR).mkdir(exist_ok=True)
    (run_dir / OPERATORS_DIR).mkdir(exist_ok=True)
    path = run_dir / CONFIG_FILE
    new = _canonical(config)
    if path.exists():
        old = load_config(run_dir)
        a = {k: v for k, v in old.items() if k not in CONFIG_METADATA_KEYS}
        b = {k: v for k, v in new.items() if k not in CONFIG_METADATA_KEYS}
        if a != b:
            keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            diffs = "; ".join(f"{k}: stored {a.get(k)!r}, requested {b.get(k)!r}" for k in keys)
            raise ConfigMismatchError(
                f"{run_dir} already holds a study with a different configuration ({diffs}). "
                "Resume it with the same settings, or choose another output directory."
            )
        return run_dir
    atomic_write_json(path, new)
    return run_dir


def load_config(run_dir: str | os.PathLike) -> dict:
    """Read ``run_dir/config.json``.

    Raises:
        FileNotFoundError: if the directory is not a run directory.
        CorruptFileError: if the file is truncated or not JSON (names the file).
    """
    path = Path(run_dir) / CONFIG_FILE
    if not path.exists():
        raise FileNotFoundError(f"{run_dir} is not a study run directory (no {CONFIG_FILE})")
    config = read_json(path, "the study configuration")
    if not isinstance(config, dict):
        raise CorruptFileError(path, f"expected a JSON object, got {type(config).__name__}")
    return config


# ----------------------------------------------------------------------------- trajectories


def save_trajectory(run_dir: str | os.PathLike, trial_id: str, traj: dict) -> Path:
    """Validate and store a trajectory atomically; returns its path."""
    arrays = validate_trajectory(traj)
    path = trajectory_path(run_dir, trial_id)
    atomic_save_npz(path, arrays)
    return path


def load_trajectory(run_dir: str | os.PathLike, trial_id: str) -> dict[str, np.ndarray]:
    """Load the trajectory of ``trial_id`` as a dict of arrays.

    Raises:
        FileNotFoundError: if the trial has no trajectory file.
        CorruptFileError: if the file is truncated, damaged or lacks arrays (names it).
    """
    path = trajectory_path(run_dir, trial_id)
    if not path.exists():
        raise FileNotFoundError(f"no trajectory for trial {trial_id!r} in {run_dir}")
    try:
        with np.load(path, allow_pickle=False) as z:
            out = {k: z[k] for k in z.files}
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zlib.error) as e:
        raise CorruptFileError(
            path, f"unreadable trajectory file (truncated or damaged: {type(e).__name__}: {e})"
        ) from None
    missing = [k for k in TRAJECTORY_KEYS if k not in out]
    if missing:
        raise CorruptFileError(path, f"trajectory file lacks the arrays {missing}")
    return out


def iter_trajectories(
    run_dir: str | os.PathLike,
    filter: Callable[[dict], bool] | None = None,  # noqa: A002 - the documented name
    *,
    outcome: str | None = None,
    success: bool | None = None,
    env: str | None = None,
    paradigm: str | None = None,
    participant: int | None = None,
) -> Iterator[tuple[dict, dict[str, np.ndarray]]]:
    """Iterate over stored trials as ``(row, trajectory)`` pairs, in file order.

    Args:
        run_dir: the run directory.
        filter: optional predicate on the row dict (applied after the keyword filters).
        outcome: keep trials with this outcome string (e.g. ``"success"``).
        success: keep successful (True) or failed (False) trials.
        env: keep trials of this environment key.
        paradigm: keep trials of this paradigm (``"user"`` / ``"shared"``).
        participant: keep trials of this participant index.

    Yields:
        ``(row, trajectory)`` with row as in :func:`load_trials`.
    """
    for row in load_trials(run_dir):
        if outcome is not None and row["outcome"] != outcome:
            continue
        if success is not None and bool(row["success"]) != bool(success):
            continue
        if env is not None and row["env"] != env:
            continue
        if paradigm is not None and row["paradigm"] != paradigm:
            continue
        if participant is not None and row["participant"] != participant:
            continue
        if filter is not None and not filter(row):
            continue
        yield row, load_trajectory(run_dir, row["trial_id"])


# ----------------------------------------------------------------------------- operators


def operator_path(run_dir: str | os.PathLike, participant: int) -> Path:
    """Path of the operator-state file of ``participant``."""
    return Path(run_dir) / OPERATORS_DIR / f"{participant_key(participant)}.json"


def save_operator_state(
    run_dir: str | os.PathLike,
    participant: int,
    position: int,
    trial_id: str,
    state,
    *,
    durable: bool = True,
) -> None:
    """Store the operator state after the trial at ``position`` (keeps the one before too).

    ``durable=False`` skips the fsyncs (see :func:`atomic_write_bytes`).
    """
    path = operator_path(run_dir, participant)
    previous = None
    if path.exists():
        old = _read_operator_file(path)
        if old["position"] == position - 1:
            previous = {
                "position": old["position"],
                "trial_id": old["trial_id"],
                "state": old["state"],
            }
        elif old["position"] == position and old.get("previous") is not None:
            previous = old["previous"]  # rewriting the same trial (resume after a kill)
    payload = {
        "participant": participant,
        "position": position,
        "trial_id": trial_id,
        "state": state,
        "previous": previous,
    }
    atomic_write_json(path, payload, durable=durable)


def _read_operator_file(path: Path) -> dict:
    data = read_json(path, "the operator state")
    if not isinstance(data, dict) or not {"position", "trial_id", "state"} <= set(data):
        raise CorruptFileError(path, "expected an operator state object with position, state")
    return data


def load_operator_state(
    run_dir: str | os.PathLike, participant: int, after_position: int | None = None
):
    """The operator state of ``participant`` after a stored trial.

    Args:
        run_dir: the run directory.
        participant: participant index.
        after_position: the sequence position whose post-trial state is wanted;
            ``None`` means the newest stored.

    Returns:
        The JSON state, or ``None`` if the participant has no stored state
        (or ``after_position`` is -1, i.e. before the first trial).

    Raises:
        StorageError: if the file holds neither the requested state nor the one before.
    """
    if after_position is not None and after_position < 0:
        return None
    path = operator_path(run_dir, participant)
    if not path.exists():
        if after_position is None:
            return None
        raise StorageError(f"{path} is missing but trial position {after_position} is stored")
    data = _read_operator_file(path)
    if after_position is None or data["position"] == after_position:
        return data["state"]
    prev = data.get("previous")
    if prev is not None and prev["position"] == after_position:
        return prev["state"]
    raise StorageError(
        f"{path} holds the state after position {data['position']}, "
        f"but the state after position {after_position} is needed to resume"
    )


def store_trial(run_dir: str | os.PathLike, row: dict, traj, operator_state) -> None:
    """Store one finished trial: trajectory, then operator state, then the row.

    The trajectory and operator files are replaced atomically without their own
    fsync; the row's append is fsynced (one fsync per trial, see the module notes).

    Args:
        run_dir: the run directory.
        row: the full ``trials.csv`` row (spec columns + record columns).
        traj: the trajectory arrays, or an :class:`EncodedTrajectory`.
        operator_state: JSON-able operator learning state after this trial.
    """
    format_row(row)  # validate before touching any file
    try:
        json.dumps(operator_state)
    except (TypeError, ValueError) as e:
        raise InvalidArgumentError(
            f"operator state of {row['trial_id']} is not JSON-able: {e}"
        ) from e
    if not isinstance(traj, EncodedTrajectory):
        traj = encode_trajectory(traj)
    atomic_write_bytes(trajectory_path(run_dir, row["trial_id"]), traj.data, durable=False)
    save_operator_state(
        run_dir,
        row["participant"],
        row["position"],
        row["trial_id"],
        operator_state,
        durable=False,
    )
    append_row(run_dir, row)


__all__ = [
    "CONFIG_FILE",
    "CONFIG_METADATA_KEYS",
    "MODE_ACCEPTED",
    "MODE_BLOCKED",
    "MODE_REPLACED",
    "OPERATORS_DIR",
    "TRAJ_DIR",
    "TRIALS_FILE",
    "ConfigMismatchError",
    "CorruptFileError",
    "EncodedTrajectory",
    "RECORD_COLUMNS",
    "RunLockedError",
    "SPEC_COLUMNS",
    "STEP_KEYS",
    "StorageError",
    "TRAJECTORY_KEYS",
    "TRIAL_COLUMNS",
    "append_row",
    "atomic_save_npz",
    "atomic_write_bytes",
    "atomic_write_json",
    "encode_npz",
    "encode_trajectory",
    "format_row",
    "has_step_arrays",
    "init_run",
    "iter_trajectories",
    "load_config",
    "load_operator_state",
    "load_trajectory",
    "load_trials",
    "repair_run",
    "read_json",
    "remove_stale_temp_files",
    "rewrite_trials_sorted",
    "run_lock",
    "save_operator_state",
    "save_trajectory",
    "store_trial",
    "trajectory_path",
    "trial_metrics",
    "validate_trajectory",
]
