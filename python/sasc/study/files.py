"""Crash-safe file I/O of a run directory: atomic replaces, the npz encoder, JSON
reading that names the damaged file, and the writer lock.

Every file is written to a temp file in the same directory and moved into place with
``os.replace``, so a killed process never leaves a torn file; ``durable`` writes also
fsync the file and its directory (docs/study.md, "Crash safety").
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from sasc.errors import SascError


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
    array) at zlib level 1 rather than its default 6: the default's encoding cost
    more than flying a short trial, for files barely smaller (docs/study.md,
    "Storage costs"). Separate from writing so that a worker process can encode and
    the parent only writes (the study runner does this).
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


__all__ = [
    "ConfigMismatchError",
    "CorruptFileError",
    "LOCK_FILE",
    "RunLockedError",
    "StorageError",
    "atomic_save_npz",
    "atomic_write_bytes",
    "atomic_write_json",
    "encode_npz",
    "read_json",
    "run_lock",
]
