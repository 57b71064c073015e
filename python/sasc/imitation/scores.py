"""How pi_il's reproductions score: whether the allocator acted as Sa-MDA must, and how
far a reproduced path strays from the demonstrated ones."""

from __future__ import annotations

import math

import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.study.trajectory import MODE_ACCEPTED, MODE_BLOCKED, MODE_REPLACED


def allocator_violations(traj: dict[str, np.ndarray], atol: float = 1e-9) -> int:
    """Steps where the applied action is not the Sa-MDA decision for the command.

    Sa-MDA (paper Algorithm 1) applies ``u_h`` when accepted, zero when blocked
    (which requires ``<u_h, u_a> < 0``), and ``u_a`` when the state is unsafe.

    Args:
        traj: a shared-control trajectory with ``u_h``, ``u_a``, ``u``, ``mode``.

    Returns:
        The number of inconsistent steps (0 for a correct shared-control run).
    """
    u, uh, ua, mode = (np.asarray(traj[k]) for k in ("u", "u_h", "u_a", "mode"))
    acc = mode == MODE_ACCEPTED
    blk = mode == MODE_BLOCKED
    rep = mode == MODE_REPLACED
    bad = ~(acc | blk | rep)
    bad |= acc & ~np.all(np.abs(u - np.clip(uh, -1, 1)) <= atol, axis=1)
    bad |= blk & ~np.all(np.abs(u) <= atol, axis=1)
    bad |= blk & ~(np.sum(uh * ua, axis=1) < 0)
    bad |= rep & ~np.all(np.abs(u - ua) <= atol, axis=1)
    return int(bad.sum())


#: Spacing (m) at which demonstrated paths are resampled for :class:`PathIndex`.
PATH_SPACING_M = 0.05


def _resample(line: np.ndarray, spacing: float) -> np.ndarray:
    """The polyline's vertices plus points every ``spacing`` m along each segment."""
    if len(line) == 1:
        return line
    seg = np.diff(line, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(*seg.T) / spacing).astype(int))
    first = np.repeat(np.cumsum(n) - n, n)  # index of each sample's segment start
    t = (np.arange(int(n.sum())) - first) / np.repeat(n, n)
    start = np.repeat(line[:-1], n, axis=0)
    return np.vstack([start + t[:, None] * np.repeat(seg, n, axis=0), line[-1:]])


class PathIndex:
    """Demonstrated paths prepared for fast distance queries.

    Each polyline is resampled every ``spacing`` m and put in a k-d tree; the
    distance from a point to the nearest sample exceeds its distance to the
    polyline by at most ``spacing / 2`` (2.5 cm by default), and is never less.
    The exact point-to-segment computation is far slower than a tree query
    (docs/imitation.md, "Path deviation").

    Args:
        demos: demonstrated positions, each ``(T_i, 2)``.
        spacing: resampling step in metres.
    """

    def __init__(self, demos: list[np.ndarray], spacing: float = PATH_SPACING_M) -> None:
        from scipy.spatial import cKDTree

        if not spacing > 0:
            raise InvalidArgumentError(f"spacing: expected > 0, got {spacing}")
        self.spacing = float(spacing)
        self.trees = []
        for i, d in enumerate(demos):
            d = np.asarray(d, dtype=float)
            if d.ndim != 2 or d.shape[1] != 2 or len(d) == 0 or not np.all(np.isfinite(d)):
                raise InvalidArgumentError(
                    f"demos[{i}]: expected finite positions of shape (T, 2), got {d.shape}"
                )
            self.trees.append(cKDTree(_resample(d, self.spacing)))

    def __len__(self) -> int:
        return len(self.trees)

    def deviation(self, path: np.ndarray, max_points: int = 400) -> float:
        """See :func:`path_deviation`."""
        path = np.asarray(path, dtype=float)
        if path.ndim != 2 or path.shape[1] != 2 or len(path) == 0:
            raise InvalidArgumentError(f"path: expected shape (T, 2) with T >= 1, got {path.shape}")
        if not self.trees:
            return math.nan
        idx = np.unique(np.linspace(0, len(path) - 1, min(len(path), max_points)).astype(int))
        pts = path[idx]
        return float(min(np.mean(tree.query(pts)[0]) for tree in self.trees))


def path_deviation(
    path: np.ndarray, demos: list[np.ndarray] | PathIndex, max_points: int = 400
) -> float:
    """Mean distance (m) from a reproduced path to the nearest demonstrated path.

    For each demonstration, the mean over the reproduction's points of the
    distance to that demonstration's polyline; the smallest such mean (the
    nearest demonstration) is returned. Distances are computed on the
    demonstrations resampled every :data:`PATH_SPACING_M` (see :class:`PathIndex`:
    at most 2.5 cm above the exact polyline distance).

    Args:
        path: reproduced positions ``(T, 2)`` (x, y).
        demos: demonstrated positions, each ``(T_i, 2)``, or a :class:`PathIndex`
            of them (build it once when scoring many paths).
        max_points: the reproduction is subsampled evenly to at most this many points.

    Returns:
        The deviation in metres (NaN if there are no demonstrations).
    """
    index = demos if isinstance(demos, PathIndex) else PathIndex(list(demos))
    return index.deviation(path, max_points)


__all__ = ["PATH_SPACING_M", "PathIndex", "allocator_violations", "path_deviation"]
