"""``trials.csv``: one row per finished trial, written with one append and read back
exactly (``repr`` floats round-trip: same run, same bytes).

A row is appended with one ``write`` call followed by ``fsync``; a torn last line (no
newline) is ignored by readers and cut off by :func:`repair_run`. A trial is *done*
only once its row is in the table and its trajectory file exists.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.study.files import CorruptFileError, atomic_write_bytes
from sasc.study.trajectory import TRAJ_DIR

TRIALS_FILE = "trials.csv"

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


__all__ = [
    "RECORD_COLUMNS",
    "SPEC_COLUMNS",
    "TRIALS_FILE",
    "TRIAL_COLUMNS",
    "append_row",
    "format_row",
    "load_trials",
    "repair_run",
    "rewrite_trials_sorted",
]
