"""The run directory of a study (CONTRACTS.md, "Study storage").

Layout of one run directory::

    config.json                  the study configuration (protocol + trial function)
    trials.csv                   one row per finished trial, columns TRIAL_COLUMNS
    trajectories/<trial_id>.npz  t, states, u_h, u_a, u, mode, obstacles
                                 (+ rewards, terminations, truncations)
    operators/<pNN>.json         operator learning state after its last stored trial

Crash safety: every file is written to a temp file in the same directory and moved
into place with ``os.replace``, so a killed process never leaves a torn file. A trial
row is appended to ``trials.csv`` with one ``write`` call followed by ``fsync``; a
torn last line (no newline) is ignored by readers and cut off by :func:`repair_run`.
The config and rewritten ``trials.csv`` are also fsynced (file and directory). The
per-trial trajectory and operator files are not fsynced themselves (five fsyncs per
trial were most of the study's bookkeeping): the one fsync per trial is the row's,
which on a journaling filesystem (ext4 ``data=ordered``, XFS) also commits the
renames before it; a kill loses at most the trials in flight. A trial is *done* only once its
row is in ``trials.csv`` and its trajectory file exists. Per trial the order of
writes is trajectory, operator state, row. Because the operator file is written
before the row, it keeps the state after the newest trial *and* the state before it
(``previous``), so a kill between the two writes still resumes exactly.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from sasc.errors import InvalidArgumentError, SascError
from sasc.study.protocol import participant_key

#: Columns of ``trials.csv`` in order.
TRIAL_COLUMNS: tuple[str, ...] = (
    "trial_id",
    "participant",
    "group",
    "env",
    "paradigm",
    "block",
    "trial",
    "position",
    "seed",
    "outcome",
    "success",
    "path_length",
    "trial_time",
    "final_speed",
    "final_heading_deg",
    "min_clearance",
    "frac_accepted",
    "frac_blocked",
    "frac_replaced",
    "n_steps",
)
#: Columns that come from the :class:`~sasc.study.protocol.TrialSpec`.
SPEC_COLUMNS: tuple[str, ...] = TRIAL_COLUMNS[:9]
#: Columns a trial function must return in its record.
RECORD_COLUMNS: tuple[str, ...] = TRIAL_COLUMNS[9:]

_INT_COLUMNS = frozenset(
    {"participant", "block", "trial", "position", "seed", "success", "n_steps"}
)
_STR_COLUMNS = frozenset({"trial_id", "group", "env", "paradigm", "outcome"})
_FLOAT_COLUMNS = frozenset(TRIAL_COLUMNS) - _INT_COLUMNS - _STR_COLUMNS

#: Arrays of a trajectory file.
TRAJECTORY_KEYS: tuple[str, ...] = ("t", "states", "u_h", "u_a", "u", "mode", "obstacles")
#: Per-step arrays (T,) that trajectory files written since they were added hold, with
#: their dtypes: the env's reward, and whether the step ended the episode with an
#: outcome (terminated) or by the time limit (truncated). Older files lack them.
STEP_KEYS: dict[str, type] = {
    "rewards": np.float64,
    "terminations": np.bool_,
    "truncations": np.bool_,
}
#: Codes of the ``mode`` array (same as the Rust ``Mode``).
MODE_ACCEPTED, MODE_BLOCKED, MODE_REPLACED = 0, 1, 2

CONFIG_FILE = "config.json"
TRIALS_FILE = "trials.csv"
TRAJ_DIR = "trajectories"
OPERATORS_DIR = "operators"
#: Keys of ``config.json`` that describe the machine, not the study (not compared on resume).
CONFIG_METADATA_KEYS = frozenset({"created_with"})


class ConfigMismatchError(SascError, ValueError):
    """A run directory holds a study with a different configuration."""


class StorageError(SascError, RuntimeError):
    """A run directory is inconsistent (e.g. a trial stored out of sequence)."""


class CorruptFileError(StorageError, ValueError):
    """A file of a run directory cannot be read (truncated, not UTF-8, not JSON, ...).

    The message names the file and what is wrong with it; ``path`` holds the file.
    """

    def __init__(self, path: str | os.PathLike, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = Path(path)


class RunLockedError(StorageError):
    """Another live process is writing the run directory (``pid`` holds its pid)."""

    def __init__(self, path: Path, pid: int | None) -> None:
        who = f"process {pid}" if pid is not None else "another process"
        super().__init__(
            f"{path.parent} is in use by {who} (lock file {path}); wait for it to finish "
            "or stop it, then run again (the run resumes where it stopped)"
        )
        self.pid = pid


def read_json(path: str | os.PathLike, what: str):
    """Parse the JSON file ``path``; every failure names the file (``what`` says what it is).

    Raises:
        FileNotFoundError: if the file is missing.
        CorruptFileError: if it is not UTF-8 or not valid JSON (e.g. truncated).
    """
    path = Path(path)
    data = path.read_bytes()
    try:
        return json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise CorruptFileError(path, f"{what} is not UTF-8 text ({e})") from None
    except json.JSONDecodeError as e:
        hint = " (the file is empty)" if not data.strip() else ""
        raise CorruptFileError(
            path, f"{what} is not valid JSON{hint}: {e.msg} at line {e.lineno} column {e.colno}"
        ) from None


# ----------------------------------------------------------------------------- atomic writes


def atomic_write_bytes(path: str | os.PathLike, data: bytes, *, durable: bool = True) -> None:
    """Write ``data`` to ``path`` atomically (temp file in the same dir, replace).

    Args:
        path: destination file.
        data: the file's full content.
        durable: fsync the file before and its directory after the rename (default);
            ``False`` keeps only the atomicity (a killed process leaves the old file
            or the new one), for files a later fsync in the same sequence covers.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            if durable:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    if durable:
        _fsync_dir(path.parent)


def _fsync_dir(directory: Path) -> None:
    # Makes the rename itself durable; not supported on every platform.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_json(path: str | os.PathLike, obj, *, durable: bool = True) -> None:
    """Write ``obj`` as pretty JSON to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    text = json.dumps(obj, indent=2, sort_keys=True, allow_nan=True) + "\n"
    atomic_write_bytes(path, text.encode(), durable=durable)


def encode_npz(arrays: dict[str, np.ndarray]) -> bytes:
    """The bytes of a compressed ``.npz`` file holding ``arrays``.

    The layout of ``np.savez_compressed`` (one ``<key>.npy`` deflated member per
    array) at zlib level 1: ~2x faster to write than the default level 6 (which took
    ~10 ms per study trial, more than flying a short one) for files ~5% larger, and
    ~6x smaller than uncompressed. Separate from writing so that a worker process can
    encode and the parent only writes (the study runner does this).
    """
    buf = io.BytesIO()
    with zipfile.ZipFile(
        buf, mode="w", compression=zipfile.ZIP_DEFLATED, allowZip64=True, compresslevel=1
    ) as zf:
        for key, val in arrays.items():
            with zf.open(key + ".npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(val), allow_pickle=False)
    return buf.getvalue()


def atomic_save_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> None:
    """Save arrays to an ``.npz`` file atomically (see :func:`encode_npz`)."""
    atomic_write_bytes(path, encode_npz(arrays))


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


# ----------------------------------------------------------------------------- writer lock

LOCK_FILE = ".lock"


@contextlib.contextmanager
def run_lock(run_dir: str | os.PathLike) -> Iterator[Path]:
    """Hold the run directory's writer lock (``run_dir/.lock``) for the ``with`` block.

    The lock is an ``flock`` on the lock file, which also records the holder's pid: a
    second writer is refused with :class:`RunLockedError` naming that pid, and the lock
    of a killed process is released by the kernel, so the next run takes it over.

    Raises:
        RunLockedError: if another live process holds the lock.
    """
    import fcntl  # noqa: PLC0415 - POSIX only; the study runs on Linux and macOS

    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / LOCK_FILE
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            text = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
            raise RunLockedError(path, int(text) if text.isdigit() else None) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield path
        finally:
            os.ftruncate(fd, 0)  # no stale pid for readers; the flock goes with the fd
    finally:
        os.close(fd)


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


# ----------------------------------------------------------------------------- rows


def _format_value(column: str, value) -> str:
    if column in _STR_COLUMNS:
        s = str(value)
        if any(c in s for c in ',\n\r"'):
            raise InvalidArgumentError(
                f'column {column!r}: value {s!r} must not contain , " or newlines'
            )
        return s
    if column in _INT_COLUMNS:
        if isinstance(value, (bool, np.bool_)):
            return str(int(value))
        if isinstance(value, (float, np.floating)) and not float(value).is_integer():
            raise InvalidArgumentError(f"column {column!r} must be an integer, got {value!r}")
        return str(int(value))
    v = float(value)
    return repr(v)  # repr round-trips exactly: same run, same bytes


def _parse_value(column: str, text: str):
    if column in _STR_COLUMNS:
        return text
    if column in _INT_COLUMNS:
        return int(text)
    return float(text)


def format_row(row: dict) -> str:
    """One ``trials.csv`` line (with newline) for ``row``; checks the columns.

    Raises:
        InvalidArgumentError: if a column is missing or unknown, or a value is invalid.
    """
    missing = [c for c in TRIAL_COLUMNS if c not in row]
    extra = [c for c in row if c not in TRIAL_COLUMNS]
    if missing or extra:
        raise InvalidArgumentError(
            f"trial row: missing columns {missing}, unknown columns {extra}; "
            f"expected exactly {list(TRIAL_COLUMNS)}"
        )
    return ",".join(_format_value(c, row[c]) for c in TRIAL_COLUMNS) + "\n"


def _header() -> str:
    return ",".join(TRIAL_COLUMNS) + "\n"


def _column_parsers() -> tuple:
    return tuple(
        str if c in _STR_COLUMNS else int if c in _INT_COLUMNS else float for c in TRIAL_COLUMNS
    )


_PARSERS = _column_parsers()  # _parse_value of each column, looked up once


def _parse_line(path: Path, n: int, line: str) -> dict:
    fields = line.split(",")
    if len(fields) != len(TRIAL_COLUMNS):
        raise CorruptFileError(
            path, f"line {n}: {len(fields)} fields, expected {len(TRIAL_COLUMNS)}"
        )
    try:
        values = [f(v) for f, v in zip(_PARSERS, fields, strict=True)]
    except ValueError as e:
        raise CorruptFileError(path, f"line {n}: {e}") from None
    return dict(zip(TRIAL_COLUMNS, values, strict=True))


def _read_rows(path: Path) -> tuple[list[dict], int, bool]:
    """Complete rows of a trials file, the byte length of the complete part, and
    whether the file lacks its header (empty, or rows without the header line)."""
    if not path.exists():
        return [], 0, False
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1  # a torn last line (no newline) is not a row
    try:
        lines = data[:end].decode("utf-8").splitlines()
    except UnicodeDecodeError as e:
        raise CorruptFileError(path, f"the trials table is not UTF-8 text ({e})") from None
    if not lines:
        return [], end, True
    start = 1
    if tuple(lines[0].split(",")) != TRIAL_COLUMNS:
        try:  # rows without a header (appended to an emptied file): keep them
            _parse_line(path, 1, lines[0])
        except CorruptFileError:
            raise CorruptFileError(
                path,
                f"unexpected header {lines[0][:200]!r}; expected {','.join(TRIAL_COLUMNS)!r}",
            ) from None
        start = 0
    rows = [_parse_line(path, n, line) for n, line in enumerate(lines[start:], start=start + 1)]
    return rows, end, start == 0


def _stored_trajectories(run_dir: Path) -> set[str]:
    """Trial ids with a trajectory file (one directory listing, not a stat per row)."""
    try:
        names = os.listdir(run_dir / TRAJ_DIR)
    except FileNotFoundError:
        return set()
    return {n[:-4] for n in names if n.endswith(".npz") and not n.startswith(".")}


def _write_rows(path: Path, rows: list[dict]) -> None:
    atomic_write_bytes(path, (_header() + "".join(format_row(r) for r in rows)).encode())


def append_row(run_dir: str | os.PathLike, row: dict) -> None:
    """Append one row to ``trials.csv`` with a single write + fsync.

    Args:
        run_dir: the run directory.
        row: a dict with exactly the keys of :data:`TRIAL_COLUMNS`.
    """
    path = Path(run_dir) / TRIALS_FILE
    line = format_row(row).encode()
    if not path.exists() or path.stat().st_size == 0:  # never append rows without a header
        atomic_write_bytes(path, _header().encode())
    with open(path, "ab") as f:
        f.write(line)
        f.flush()
        os.fsync(f.fileno())


def load_trials(run_dir: str | os.PathLike) -> list[dict]:
    """Rows of ``trials.csv`` whose trajectory file exists, as dicts of typed values.

    Args:
        run_dir: the run directory.

    Returns:
        One dict per done trial (keys :data:`TRIAL_COLUMNS`), in file order.
    """
    run_dir = Path(run_dir)
    rows, _, _ = _read_rows(run_dir / TRIALS_FILE)
    if not rows:
        return rows
    stored = _stored_trajectories(run_dir)
    return [r for r in rows if r["trial_id"] in stored]


def repair_run(run_dir: str | os.PathLike) -> list[dict]:
    """Make ``trials.csv`` hold exactly the done trials (for resume).

    Cuts off a torn last line, drops rows without a trajectory file and duplicate
    rows (first kept), restores a missing header line, then rewrites the file
    atomically if anything changed.

    Returns:
        The done rows (as :func:`load_trials`).

    Raises:
        CorruptFileError: if the table is unreadable, or empty while trajectory files
            exist (their rows are lost: the run is refused rather than rerun).
    """
    run_dir = Path(run_dir)
    path = run_dir / TRIALS_FILE
    if not path.exists():
        return []
    rows, end, headerless = _read_rows(path)
    stored = _stored_trajectories(run_dir)
    if not rows and headerless and stored:
        raise CorruptFileError(
            path,
            f"the trials table has no rows but {len(stored)} trajectory files exist in "
            f"{run_dir / TRAJ_DIR}: the table was emptied or truncated outside sasc. Restore "
            "it from a backup, or move the run directory aside to run the study afresh",
        )
    kept, seen = [], set()
    for r in rows:
        if r["trial_id"] in seen or r["trial_id"] not in stored:
            continue
        seen.add(r["trial_id"])
        kept.append(r)
    if headerless or len(kept) != len(rows) or end != path.stat().st_size:
        _write_rows(path, kept)
    return kept


def rewrite_trials_sorted(run_dir: str | os.PathLike, order: list[str]) -> None:
    """Rewrite ``trials.csv`` with rows in the order of ``order`` (trial ids).

    Rows whose id is not in ``order`` go last in file order. Makes the file independent
    of the order in which parallel workers finished.
    """
    run_dir = Path(run_dir)
    rows = repair_run(run_dir)
    rank = {tid: i for i, tid in enumerate(order)}
    rows.sort(key=lambda r: rank.get(r["trial_id"], len(rank)))
    _write_rows(run_dir / TRIALS_FILE, rows)


# ----------------------------------------------------------------------------- trajectories


def trajectory_path(run_dir: str | os.PathLike, trial_id: str) -> Path:
    """Path of the trajectory file of ``trial_id``."""
    return Path(run_dir) / TRAJ_DIR / f"{trial_id}.npz"


def validate_trajectory(traj: dict) -> dict[str, np.ndarray]:
    """Check a trajectory dict against the contract and return it as typed arrays.

    Args:
        traj: dict with ``t`` (T+1,), ``states`` (T+1, 6), ``u_h``/``u_a``/``u`` (T, 2),
            ``mode`` (T,) in {0, 1, 2}, ``obstacles`` (T+1, K, 5) NaN-padded, and
            optionally the :data:`STEP_KEYS` (T,): ``rewards``, ``terminations``,
            ``truncations`` (all three or none). Extra arrays are kept.

    Returns:
        A new dict of numpy arrays (float64, ``mode`` int8, the flags bool).

    Raises:
        InvalidArgumentError: naming the array and the expected shape.
    """
    if not isinstance(traj, dict):
        raise InvalidArgumentError(
            f"trajectory must be a dict of arrays, got {type(traj).__name__}"
        )
    missing = [k for k in TRAJECTORY_KEYS if k not in traj]
    if missing:
        raise InvalidArgumentError(f"trajectory: missing arrays {missing}")
    out = {k: np.asarray(v) for k, v in traj.items()}
    for k in TRAJECTORY_KEYS:
        if k != "mode":
            out[k] = np.asarray(out[k], dtype=np.float64)
    t, states = out["t"], out["states"]
    if t.ndim != 1 or t.shape[0] < 1:
        raise InvalidArgumentError(f"trajectory['t'] must have shape (T+1,), got {t.shape}")
    n = t.shape[0] - 1
    expect = {"states": (n + 1, 6), "u_h": (n, 2), "u_a": (n, 2), "u": (n, 2)}
    for k, shape in expect.items():
        if out[k].shape != shape:
            raise InvalidArgumentError(
                f"trajectory[{k!r}] must have shape {shape}, got {out[k].shape}"
            )
    if not np.all(np.isfinite(states)) or not np.all(np.isfinite(t)):
        raise InvalidArgumentError("trajectory: 't' and 'states' must be finite")
    mode = out["mode"]
    if mode.shape != (n,):
        raise InvalidArgumentError(f"trajectory['mode'] must have shape ({n},), got {mode.shape}")
    if n and (not np.all(np.isin(mode, (0, 1, 2)))):
        raise InvalidArgumentError(
            "trajectory['mode'] values must be 0 (accepted), 1 (blocked), 2 (replaced)"
        )
    out["mode"] = mode.astype(np.int8)
    obs = out["obstacles"]
    if obs.ndim != 3 or obs.shape[0] != n + 1 or obs.shape[2] != 5:
        raise InvalidArgumentError(
            f"trajectory['obstacles'] must have shape ({n + 1}, K, 5), got {obs.shape}"
        )
    present = [k for k in STEP_KEYS if k in out]
    if present and len(present) != len(STEP_KEYS):
        raise InvalidArgumentError(
            f"trajectory: has {present} but not {[k for k in STEP_KEYS if k not in out]}; "
            f"the per-step arrays {list(STEP_KEYS)} go together"
        )
    for k in present:
        if out[k].shape != (n,):
            raise InvalidArgumentError(
                f"trajectory[{k!r}] must have shape ({n},), got {out[k].shape}"
            )
        if STEP_KEYS[k] is np.bool_ and not np.all(np.isin(out[k], (0, 1))):
            raise InvalidArgumentError(f"trajectory[{k!r}] must hold booleans")
        out[k] = out[k].astype(STEP_KEYS[k])
    if present:
        if not np.all(np.isfinite(out["rewards"])):
            raise InvalidArgumentError("trajectory['rewards'] must be finite")
        ends = out["terminations"] | out["truncations"]
        if (
            np.any(ends[:-1])
            or (n and not ends[-1])
            or np.any(out["terminations"] & ends & out["truncations"])
        ):
            raise InvalidArgumentError(
                "trajectory: exactly the last step must be terminated or truncated (not both)"
            )
    return out


def has_step_arrays(traj: dict) -> bool:
    """Whether a loaded trajectory holds the :data:`STEP_KEYS` (files written before
    they were added do not)."""
    return all(k in traj for k in STEP_KEYS)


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


# ----------------------------------------------------------------------------- metrics


def _wrap_angle(theta: float) -> float:
    return (theta + math.pi) % (2.0 * math.pi) - math.pi


def min_clearance_from_obstacles(states: np.ndarray, obstacles: np.ndarray) -> float:
    """Smallest distance from the hull centre to an obstacle surface over a trajectory.

    Args:
        states: (T+1, 6) states.
        obstacles: (T+1, K, 5) rows cx, cy, r, vx, vy, NaN-padded.

    Returns:
        The minimum of ``|p - c| - r`` over steps and obstacles; ``inf`` if there is no
        obstacle. (The env's own ``clearance`` measures from the hull outline; pass it to
        :func:`trial_metrics` when available.)
    """
    if obstacles.size == 0:
        return math.inf
    d = np.hypot(states[:, None, 0] - obstacles[:, :, 0], states[:, None, 1] - obstacles[:, :, 1])
    gap = d - obstacles[:, :, 2]
    gap = gap[np.isfinite(gap)]
    return float(gap.min()) if gap.size else math.inf


def trial_metrics(traj: dict, outcome: str, clearance=None) -> dict:
    """The metric columns of ``trials.csv`` for one trajectory (computed one way only).

    Args:
        traj: the trajectory (see :func:`validate_trajectory`).
        outcome: the trial's outcome string (``"success"`` counts as success).
        clearance: optional per-step clearance (array, from env ``info["clearance"]``);
            without it the clearance is computed from ``traj["obstacles"]``.

    Returns:
        A dict with exactly :data:`RECORD_COLUMNS`: ``outcome``, ``success`` (0/1),
        ``path_length`` (sum of hull displacements, m), ``trial_time`` (s),
        ``final_speed`` (|v| at the end, m/s), ``final_heading_deg`` (|theta| at the end,
        wrapped to [0, 180] degrees), ``min_clearance`` (m, inf without obstacles),
        ``frac_accepted``/``frac_blocked``/``frac_replaced`` (fractions of steps by
        shared-control mode; 0 for a trial without steps) and ``n_steps``.
    """
    if not isinstance(outcome, str) or not outcome:
        raise InvalidArgumentError(f"outcome must be a non-empty string, got {outcome!r}")
    a = validate_trajectory(traj)
    states, t, mode = a["states"], a["t"], a["mode"]
    n = int(mode.shape[0])
    if clearance is not None:
        c = np.asarray(clearance, dtype=np.float64).ravel()
        if c.size == 0 or np.any(np.isnan(c)):
            raise InvalidArgumentError("clearance must be a non-empty array without NaN")
        min_clear = float(c.min())
    else:
        min_clear = min_clearance_from_obstacles(states, a["obstacles"])
    counts = np.bincount(mode.astype(np.int64), minlength=3) if n else np.zeros(3, dtype=np.int64)
    return {
        "outcome": outcome,
        "success": int(outcome == "success"),
        "path_length": float(np.sum(np.hypot(np.diff(states[:, 0]), np.diff(states[:, 1])))),
        "trial_time": float(t[-1] - t[0]),
        "final_speed": float(math.hypot(states[-1, 3], states[-1, 4])),
        "final_heading_deg": abs(math.degrees(_wrap_angle(float(states[-1, 2])))),
        "min_clearance": min_clear,
        "frac_accepted": float(counts[0] / n) if n else 0.0,
        "frac_blocked": float(counts[1] / n) if n else 0.0,
        "frac_replaced": float(counts[2] / n) if n else 0.0,
        "n_steps": n,
    }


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
    "min_clearance_from_obstacles",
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
