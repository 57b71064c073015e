"""The metric columns of ``trials.csv`` for one trajectory, computed one way only."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sasc.errors import InvalidArgumentError


def _wrap_angle(theta: float) -> float:
    return (theta + math.pi) % (2.0 * math.pi) - math.pi


def min_clearance(clearance: Any, obstacles: np.ndarray) -> float:
    """The trial's smallest hull-to-obstacle clearance (m).

    The clearance is the env's own measure, from the hull outline to the nearest
    obstacle surface, as the env reports it each step (``info["clearance"]``, the
    core's recorded ``clearance``). A trajectory cannot recompute it: it stores the
    hull's centre, not its outline.

    Args:
        clearance: the per-step clearance (T+1,) the env reported, or None for a
            trajectory without obstacles.
        obstacles: the trajectory's (T+1, K, 5) obstacles, NaN-padded.

    Returns:
        The minimum of ``clearance``; ``inf`` without obstacles.

    Raises:
        InvalidArgumentError: if ``clearance`` is missing while the trajectory has
            obstacles, empty, or NaN.
    """
    if clearance is None:
        if obstacles.size and np.any(np.isfinite(obstacles)):
            raise InvalidArgumentError(
                "clearance: the trajectory has obstacles; pass the env's per-step "
                "clearance (hull outline to obstacle surface, info['clearance'])"
            )
        return math.inf
    c = np.asarray(clearance, dtype=np.float64).ravel()
    if c.size == 0 or np.any(np.isnan(c)):
        raise InvalidArgumentError("clearance must be a non-empty array without NaN")
    return float(c.min())


def trial_metrics(traj: dict, outcome: str, clearance: Any = None) -> dict:
    """The metric columns of ``trials.csv`` for one trajectory.

    Args:
        traj: the trajectory (see :func:`sasc.study.trajectory.validate_trajectory`).
        outcome: the trial's outcome string (``"success"`` counts as success).
        clearance: the env's per-step clearance (T+1,) (see :func:`min_clearance`);
            may be omitted only for a trajectory without obstacles.

    Returns:
        A dict with exactly ``sasc.study.table.RECORD_COLUMNS``: ``outcome``,
        ``success`` (0/1), ``path_length`` (sum of hull displacements, m),
        ``trial_time`` (s), ``final_speed`` (|v| at the end, m/s),
        ``final_heading_deg`` (|theta| at the end, wrapped to [0, 180] degrees),
        ``min_clearance`` (m, inf without obstacles), ``frac_accepted`` /
        ``frac_blocked`` / ``frac_replaced`` (fractions of steps by shared-control
        mode; 0 for a trial without steps) and ``n_steps``.
    """
    # Imported here: sasc.study (whose storage re-exports this function) imports it.
    from sasc.study.trajectory import validate_trajectory

    if not isinstance(outcome, str) or not outcome:
        raise InvalidArgumentError(f"outcome must be a non-empty string, got {outcome!r}")
    a = validate_trajectory(traj)
    states, t, mode = a["states"], a["t"], a["mode"]
    n = int(mode.shape[0])
    min_clear = min_clearance(clearance, a["obstacles"])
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


__all__ = ["min_clearance", "trial_metrics"]
