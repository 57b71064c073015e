"""The sasc exception hierarchy.

Every error sasc raises on purpose is a :class:`SascError`. Errors about a bad
argument or layout are also :class:`ValueError`, so ``except ValueError`` works
as Python users expect. The Rust binding raises these same classes.
"""

from __future__ import annotations


class SascError(Exception):
    """Base class of every sasc error."""


class InvalidArgumentError(SascError, ValueError):
    """An argument had the wrong shape, was not finite, or was out of range."""


class LayoutError(SascError, ValueError):
    """A layout (world, obstacles, start region, finish line) is inconsistent."""


class FitError(SascError, ValueError):
    """A model could not be fitted (no data, rank deficient, non-finite result)."""


class ModelFormatError(SascError, ValueError):
    """A saved model or weight file could not be parsed."""


class StateError(SascError, RuntimeError):
    """An operation was called in the wrong state (e.g. step before reset)."""


__all__ = [
    "FitError",
    "InvalidArgumentError",
    "LayoutError",
    "ModelFormatError",
    "SascError",
    "StateError",
]
