"""The trajectory arrays of one trial (CONTRACTS.md, "Study storage"): their names,
shapes and codes, and the check every writer passes them through."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from sasc.errors import InvalidArgumentError

#: Directory of a run's trajectory files (``<trial_id>.npz``).
TRAJ_DIR = "trajectories"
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
#: Codes of the ``mode`` array by allocator decision (same as the Rust ``Mode``).
MODE_CODES: dict[str, int] = {"accepted": 0, "blocked": 1, "replaced": 2}
MODE_ACCEPTED, MODE_BLOCKED, MODE_REPLACED = (
    MODE_CODES["accepted"],
    MODE_CODES["blocked"],
    MODE_CODES["replaced"],
)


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


__all__ = [
    "MODE_ACCEPTED",
    "MODE_BLOCKED",
    "MODE_CODES",
    "MODE_REPLACED",
    "STEP_KEYS",
    "TRAJECTORY_KEYS",
    "TRAJ_DIR",
    "has_step_arrays",
    "trajectory_path",
    "validate_trajectory",
]
