"""Minimal reader of the study storage format (docs/CONTRACTS.md, "Study storage").

Used only while ``sasc.study.storage`` is not installed; it mirrors the names
and behaviour of ``sasc.study.storage.iter_trajectories`` that this package uses.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

_INT = {"participant", "block", "trial", "position", "seed", "success", "n_steps"}
_STR = {"trial_id", "group", "env", "paradigm", "outcome"}


def _typed(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if k in _STR or v is None:
            out[k] = v
        elif k in _INT:
            out[k] = int(float(v)) if v != "" else None
        else:
            out[k] = float(v) if v != "" else float("nan")
    return out


def load_trials(run_dir: str | Path) -> list[dict]:
    """Rows of ``trials.csv`` whose trajectory file exists, typed."""
    run_dir = Path(run_dir)
    text = (run_dir / "trials.csv").read_text()
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]  # a torn last line is not a trial yet
    rows = [_typed(r) for r in csv.DictReader(text.splitlines())]
    return [r for r in rows if (run_dir / "trajectories" / f"{r['trial_id']}.npz").exists()]


def iter_trajectories(
    run_dir: str | Path,
    filter: Callable[[dict], bool] | None = None,  # noqa: A002
) -> Iterator[tuple[dict, dict[str, np.ndarray]]]:
    """``(row, trajectory arrays)`` for every stored trial the filter keeps."""
    run_dir = Path(run_dir)
    for row in load_trials(run_dir):
        if filter is None or filter(row):
            with np.load(run_dir / "trajectories" / f"{row['trial_id']}.npz") as z:
                yield row, {k: z[k] for k in z.files}
