"""Where trials run: in this process, in local worker processes, or on a Ray cluster.

The runner keeps at most one trial per participant in flight (a participant's trials
are sequential because the simulated operator learns from its own experience), so an
executor only needs to run independent tasks and hand back whichever finishes first.
Results travel back to the parent process, which alone writes the run directory.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import sys
from collections import deque
from collections.abc import Callable

from sasc.errors import InvalidArgumentError, SascError

#: Names accepted by :func:`make_executor`.
EXECUTORS: tuple[str, ...] = ("local", "serial", "ray")


class ExecutorUnavailableError(SascError, RuntimeError):
    """The requested executor cannot run here (e.g. Ray is not installed)."""


class TaskError(Exception):
    """A task raised; ``tag`` names the task, ``__cause__`` is the original error."""

    def __init__(self, tag, error: BaseException):
        super().__init__(f"{type(error).__name__}: {error}")
        self.tag = tag
        self.error = error


def default_workers() -> int:
    """Number of usable cores (the default worker count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on every platform
        return max(1, os.cpu_count() or 1)


class Executor:
    """Runs tasks ``fn(*args)`` and returns them one at a time as they finish.

    Subclasses implement :meth:`submit`, :meth:`next_done` and :meth:`close`.
    """

    def submit(self, tag, fn: Callable, *args) -> None:
        """Start ``fn(*args)``; ``tag`` identifies it in :meth:`next_done`."""
        raise NotImplementedError

    def next_done(self):
        """Block until a task finishes; return ``(tag, result)`` (re-raises its error)."""
        raise NotImplementedError

    def pending(self) -> int:
        """Number of submitted tasks not yet returned by :meth:`next_done`."""
        raise NotImplementedError

    def close(self, cancel: bool = False) -> None:
        """Release workers; with ``cancel`` drop tasks that have not started."""

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close(cancel=exc_type is not None)


class SerialExecutor(Executor):
    """Runs each task in this process, in submission order (debugging, one worker)."""

    def __init__(self):
        self._queue: deque = deque()

    def submit(self, tag, fn, *args):
        self._queue.append((tag, fn, args))

    def next_done(self):
        tag, fn, args = self._queue.popleft()
        try:
            return tag, fn(*args)
        except Exception as e:
            raise TaskError(tag, e) from e

    def pending(self):
        return len(self._queue)


#: Linux ``prctl`` option asking the kernel to signal a process when its parent dies.
_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent_pid: int) -> None:
    """Worker initializer: be killed (SIGKILL) when the parent process dies.

    Without it a ``kill -9`` of the study left its workers (and, through them, the
    multiprocessing resource tracker) running. Linux only (``prctl``); elsewhere the
    workers exit when they next find their call queue closed.
    """
    import signal  # noqa: PLC0415 - worker-side only

    if sys.platform.startswith("linux"):
        import ctypes  # noqa: PLC0415

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before the prctl took effect
        os._exit(1)


class LocalExecutor(Executor):
    """Runs tasks in local worker processes (``concurrent.futures.ProcessPoolExecutor``).

    Workers are started with ``spawn`` (safe with threads in the parent, same on every
    OS), so task functions must be importable top-level callables. On Linux every
    worker is killed by the kernel when the parent dies (``PR_SET_PDEATHSIG``).
    """

    def __init__(self, workers: int | None = None):
        workers = default_workers() if workers is None else workers
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InvalidArgumentError(f"workers must be an int >= 1, got {workers!r}")
        self._pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=mp.get_context("spawn"),
            initializer=_die_with_parent,
            initargs=(os.getpid(),),
        )
        self._futures: dict[cf.Future, object] = {}

    def submit(self, tag, fn, *args):
        self._futures[self._pool.submit(fn, *args)] = tag

    def next_done(self):
        done, _ = cf.wait(self._futures, return_when=cf.FIRST_COMPLETED)
        # Deterministic pick among simultaneously finished futures (by submission order).
        fut = next(f for f in self._futures if f in done)
        tag = self._futures.pop(fut)
        try:
            return tag, fut.result()
        except Exception as e:
            raise TaskError(tag, e) from e

    def pending(self):
        return len(self._futures)

    def close(self, cancel=False):
        self._pool.shutdown(wait=True, cancel_futures=cancel)


class RayExecutor(Executor):
    """Runs tasks on a Ray cluster (``ray.init(address=...)``; optional dependency).

    Args:
        address: Ray cluster address (``None``: ``RAY_ADDRESS`` or a local cluster).
        workers: CPUs per task is 1; ``workers`` is not used to size the cluster.
    """

    def __init__(self, address: str | None = None, workers: int | None = None):
        try:
            import ray  # noqa: PLC0415 - optional dependency
        except ImportError as e:
            raise ExecutorUnavailableError(
                'executor "ray" needs Ray, which is not installed: pip install "sasc[ray]" '
                '(or pip install "ray>=2.9")'
            ) from e
        self._ray = ray
        if not ray.is_initialized():
            ray.init(address=address, ignore_reinit_error=True)
        self._remote_cache: dict[Callable, object] = {}
        self._refs: dict[object, object] = {}

    def submit(self, tag, fn, *args):
        remote = self._remote_cache.get(fn)
        if remote is None:
            remote = self._remote_cache[fn] = self._ray.remote(fn)
        self._refs[remote.remote(*args)] = tag

    def next_done(self):
        ready, _ = self._ray.wait(list(self._refs), num_returns=1)
        ref = ready[0]
        tag = self._refs.pop(ref)
        try:
            return tag, self._ray.get(ref)
        except Exception as e:
            raise TaskError(tag, e) from e

    def pending(self):
        return len(self._refs)

    def close(self, cancel=False):
        if cancel:
            for ref in self._refs:
                self._ray.cancel(ref)
        self._refs.clear()


def check_executor(
    name: str = "local", workers: int | None = None, address: str | None = None
) -> None:
    """Raise :class:`InvalidArgumentError` unless :func:`make_executor` takes these.

    Lets a command refuse bad executor options before it does any work (a resumed
    run with nothing left to fly never builds its executor).
    """
    if name not in EXECUTORS:
        raise InvalidArgumentError(f"executor must be one of {EXECUTORS}, got {name!r}")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise InvalidArgumentError(f"workers must be an int >= 1, got {workers!r}")
    # Only Ray connects anywhere: an address with another executor ran locally unread.
    if address is not None and name != "ray":
        raise InvalidArgumentError(
            f"address (--address {address!r}) is a Ray cluster address: it needs "
            f'executor "ray" (--executor ray), got executor {name!r}'
        )


def make_executor(
    name: str = "local", workers: int | None = None, address: str | None = None
) -> Executor:
    """Build an executor by name.

    Args:
        name: ``"local"`` (worker processes; ``workers == 1`` runs in this process),
            ``"serial"`` (this process) or ``"ray"``.
        workers: worker processes for ``"local"`` (default: number of cores).
        address: Ray cluster address for ``"ray"`` (refused with the others).

    Returns:
        The executor (use it as a context manager).

    Raises:
        InvalidArgumentError: see :func:`check_executor`.
    """
    check_executor(name, workers, address)
    if name == "serial" or (name == "local" and workers == 1):
        return SerialExecutor()
    if name == "local":
        return LocalExecutor(workers)
    return RayExecutor(address=address, workers=workers)


__all__ = [
    "EXECUTORS",
    "Executor",
    "ExecutorUnavailableError",
    "LocalExecutor",
    "RayExecutor",
    "SerialExecutor",
    "TaskError",
    "check_executor",
    "default_workers",
    "make_executor",
]
