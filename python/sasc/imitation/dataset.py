"""Demonstrations for behaviour cloning, read from a study run directory.

The supervisor's data set D (paper Section 3.3) is the successful trials flown
under shared control. Each step gives a state ``s_t`` and the operator's input
``u_h``, the autonomy's ``u_a``, the applied ``u`` and the allocator's mode.

Which action is the label. The default is ``u_h``, the operator's command: the
paper's objective (Eq. 4) fits pi_il to pi_h, and at imitation time pi_il-sc
puts u_il exactly where u_h was, in front of the same Sa-MDA allocator. Learning
the applied ``u`` instead would bake the allocator's decisions into pi_il (zero
whenever the command was blocked, u_a whenever it was replaced), so under
pi_il-sc the safety filter would act twice, and the zero commands of blocked
steps, which carry no task information, would be learnt as the operator's
intent. ``label="u"`` is available to learn pi_sa-sc as a whole (e.g. to run
pi_il alone as a safer imitation of the shared-control behaviour).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.study import storage

LABELS = ("u_h", "u")


@dataclass
class Trajectory:
    """One demonstration.

    Attributes:
        trial_id: the study's trial id.
        row: the trial's row of ``trials.csv`` (typed values).
        t: times ``(T+1,)``.
        states: states ``(T+1, 6)``.
        u_h, u_a, u: operator, autonomy and applied actions ``(T, 2)``.
        mode: allocator modes ``(T,)`` (0 accepted, 1 blocked, 2 replaced).
        obstacles: obstacles ``(T+1, K, 5)`` NaN-padded (cx, cy, r, vx, vy).
    """

    trial_id: str
    row: dict
    t: np.ndarray
    states: np.ndarray
    u_h: np.ndarray
    u_a: np.ndarray
    u: np.ndarray
    mode: np.ndarray
    obstacles: np.ndarray

    @property
    def env(self) -> str:
        return str(self.row["env"])

    @property
    def seed(self) -> int | None:
        s = self.row.get("seed")
        return None if s is None else int(s)


@dataclass
class Demonstrations:
    """A set of demonstrations flattened to (state, label) pairs.

    Attributes:
        trajectories: the demonstrations, in file order.
        states: states ``(N, 6)`` at which an action was taken.
        actions: the label actions ``(N, 2)`` (see the module docstring).
        traj_index: index into ``trajectories`` of every step ``(N,)``.
        label: which stored action is the label (``"u_h"`` or ``"u"``).
    """

    trajectories: list[Trajectory]
    states: np.ndarray
    actions: np.ndarray
    traj_index: np.ndarray
    label: str = "u_h"
    filters: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.states.shape[0])

    @property
    def envs(self) -> list[str]:
        """Environment keys present, sorted."""
        return sorted({t.env for t in self.trajectories})

    def subset(self, traj_ids: Iterable[int]) -> Demonstrations:
        """The demonstrations of the given trajectory indices."""
        keep = sorted(set(int(i) for i in traj_ids))
        return from_trajectories(
            [self.trajectories[i] for i in keep], label=self.label, filters=self.filters
        )


def _as_set(x) -> set | None:
    if x is None:
        return None
    if isinstance(x, (str, int)):
        return {x}
    return set(x)


def from_trajectories(
    trajectories: list[Trajectory], *, label: str = "u_h", filters: dict | None = None
) -> Demonstrations:
    """Flattens trajectories into a :class:`Demonstrations` set.

    Args:
        trajectories: demonstrations (may be empty).
        label: ``"u_h"`` (operator command, default) or ``"u"`` (applied action).
        filters: the selection that produced them (kept for metadata).

    Raises:
        InvalidArgumentError: unknown label, inconsistent array shapes or
            non-finite states/actions.
    """
    if label not in LABELS:
        raise InvalidArgumentError(f"label: expected one of {LABELS}, got {label!r}")
    states, actions, index = [], [], []
    for i, tr in enumerate(trajectories):
        T = tr.u.shape[0]
        if tr.states.shape != (T + 1, 6) or getattr(tr, label).shape != (T, 2):
            raise InvalidArgumentError(
                f"trajectory {tr.trial_id}: expected states (T+1, 6) and {label} (T, 2), "
                f"got {tr.states.shape} and {getattr(tr, label).shape}"
            )
        s, a = tr.states[:-1], getattr(tr, label)
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(a))):
            raise InvalidArgumentError(f"trajectory {tr.trial_id}: non-finite states or actions")
        states.append(s)
        actions.append(a)
        index.append(np.full(T, i, dtype=np.int64))
    cat = lambda xs, w: np.concatenate(xs) if xs else np.zeros((0, w))  # noqa: E731
    return Demonstrations(
        trajectories=list(trajectories),
        states=cat(states, 6).astype(np.float64),
        actions=cat(actions, 2).astype(np.float64),
        traj_index=np.concatenate(index) if index else np.zeros(0, dtype=np.int64),
        label=label,
        filters=dict(filters or {}),
    )


def load_demonstrations(
    run_dir: str | Path,
    *,
    env: str | Iterable[str] | None = None,
    paradigm: str | Iterable[str] | None = "shared",
    outcome: str | Iterable[str] | None = "success",
    participant: int | Iterable[int] | None = None,
    label: str = "u_h",
) -> Demonstrations:
    """Reads demonstrations from a study run directory.

    Args:
        run_dir: a run directory (``trials.csv`` + ``trajectories/*.npz``).
        env: keep these environment keys (``"open"``, ``"moving"``, ``"passage"``);
            None keeps all.
        paradigm: keep these paradigms (default ``"shared"``, the paper's supervisor).
        outcome: keep these outcomes (default ``"success"``).
        participant: keep these participant indices; None keeps all.
        label: which action is the label: ``"u_h"`` (default) or ``"u"``.

    Returns:
        The selected demonstrations (possibly empty; training refuses empty sets).

    Raises:
        FileNotFoundError: ``run_dir`` has no ``trials.csv``.
    """
    run_dir = Path(run_dir)
    if not (run_dir / "trials.csv").exists():
        raise FileNotFoundError(f"run_dir: no trials.csv in {run_dir}")
    envs, pars, outs, parts = map(_as_set, (env, paradigm, outcome, participant))

    def keep(row: dict) -> bool:
        return (
            (envs is None or row["env"] in envs)
            and (pars is None or row["paradigm"] in pars)
            and (outs is None or row["outcome"] in outs)
            and (parts is None or int(row["participant"]) in parts)
        )

    trajectories = [
        Trajectory(
            trial_id=row["trial_id"],
            row=row,
            t=np.asarray(z["t"], dtype=float),
            states=np.asarray(z["states"], dtype=float),
            u_h=np.asarray(z["u_h"], dtype=float),
            u_a=np.asarray(z["u_a"], dtype=float),
            u=np.asarray(z["u"], dtype=float),
            mode=np.asarray(z["mode"], dtype=np.int8),
            obstacles=np.asarray(z["obstacles"], dtype=float),
        )
        for row, z in storage.iter_trajectories(run_dir, keep)
    ]
    filters = {
        "env": env if env is None or isinstance(env, str) else sorted(env),
        "paradigm": paradigm if paradigm is None or isinstance(paradigm, str) else sorted(paradigm),
        "outcome": outcome if outcome is None or isinstance(outcome, str) else sorted(outcome),
        "participant": participant
        if participant is None or isinstance(participant, int)
        else sorted(participant),
    }
    return from_trajectories(trajectories, label=label, filters=filters)


__all__ = ["LABELS", "Demonstrations", "Trajectory", "from_trajectories", "load_demonstrations"]
