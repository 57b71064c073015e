"""Several run directories as one analysis: people's sessions, simulated runs, or both.

:func:`load_pool` reads the trials of each run directory and gives every row its source:
``operator`` (``"human"`` / ``"simulated"``, from the run's config), ``run_dir``, and a
``participant`` id that is unique across the pool (the stored index moves to
``participant_index``). People keep their pseudonymous ids (``"P03"``): the same id in two
run directories is refused, since it is either one person counted twice or a typo. A
simulated participant is an index into its run's population, so several simulated runs
are namespaced by run (``"run_a/p03"``); people and simulated participants never mix
(each kind is analysed on its own).

Pooled rows are an analysis view (``participant`` is a string there), never stored.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from sasc.errors import InvalidArgumentError
from sasc.study.outcomes import ABORTED, EXCLUDED_OUTCOMES
from sasc.study.protocol import ENVS, PARADIGMS, participant_key, participant_label
from sasc.study.runner import OPERATOR_HUMAN, OPERATOR_KINDS, operator_kind
from sasc.study.storage import load_config, load_trials

#: Values of ``operator=`` / ``--operator``: one kind, or every kind in the pool.
ALL_OPERATORS = "all"
OPERATOR_CHOICES: tuple[str, ...] = (*OPERATOR_KINDS, ALL_OPERATORS)


class ParticipantCollisionError(InvalidArgumentError):
    """The same person's id has trials in two of the pooled run directories."""


@dataclass(frozen=True)
class Source:
    """One pooled run directory.

    Attributes:
        run_dir: the directory as given.
        operator: who flew it (:data:`~sasc.study.runner.OPERATOR_KINDS`).
        config: its ``config.json``.
        rows: its stored trials in pooled form (aborted ones included).
    """

    run_dir: Path
    operator: str
    config: dict
    rows: list[dict]

    @property
    def trials_per_participant(self) -> int:
        """Trials one participant flies in this run's protocol."""
        c = self.config
        return len(c["envs"]) * len(PARADIGMS) * int(c["trials_per_cell"])

    @property
    def n_expected(self) -> int:
        """Trials of the whole protocol (all its participants)."""
        return int(self.config["n_participants"]) * self.trials_per_participant


@dataclass(frozen=True)
class Pool:
    """The pooled trials (see :func:`load_pool`).

    Attributes:
        sources: the selected run directories, in the order given.
        rows: their trials in pooled form, aborted ones included.
        envs: the environments of any source, in the paper's order.
        operator: the selection (:data:`OPERATOR_CHOICES`).
        left_out: ``(run_dir, kind)`` of the directories the selection leaves out.
    """

    sources: tuple[Source, ...]
    rows: list[dict]
    envs: tuple[str, ...]
    operator: str = ALL_OPERATORS
    left_out: tuple[tuple[Path, str], ...] = ()

    @property
    def kinds(self) -> tuple[str, ...]:
        """Operator kinds with a selected run directory, in :data:`OPERATOR_KINDS` order."""
        present = {s.operator for s in self.sources}
        return tuple(k for k in OPERATOR_KINDS if k in present)

    def rows_of(self, kind: str) -> list[dict]:
        """The pooled rows of one operator kind."""
        return [r for r in self.rows if r["operator"] == kind]

    def sources_of(self, kind: str) -> list[Source]:
        """The run directories of one operator kind."""
        return [s for s in self.sources if s.operator == kind]


def _check_operator(operator: str) -> str:
    if operator not in OPERATOR_CHOICES:
        raise InvalidArgumentError(
            f"operator: expected one of {OPERATOR_CHOICES}, got {operator!r}"
        )
    return operator


def _as_dirs(run_dirs: str | os.PathLike | Iterable[str | os.PathLike]) -> list[Path]:
    if isinstance(run_dirs, (str, os.PathLike)):
        dirs = [Path(run_dirs)]
    else:
        dirs = [Path(d) for d in run_dirs]
    if not dirs:
        raise InvalidArgumentError("run_dirs: expected at least one run directory, got none")
    seen: dict[Path, Path] = {}
    for d in dirs:
        key = d.resolve()
        if key in seen:
            raise InvalidArgumentError(f"run_dirs: {d} is given twice (as {seen[key]} and {d})")
        seen[key] = d
    return dirs


def _simulated_namespaces(dirs: Sequence[Path]) -> dict[Path, str]:
    # One simulated run keeps its ids ("p03"); several get their directory name as
    # prefix, or the whole path where two share a name.
    if len(dirs) <= 1:
        return {d: "" for d in dirs}
    names = [d.name for d in dirs]
    return {d: (d.name if names.count(d.name) == 1 else str(d)) + "/" for d in dirs}


def load_pool(
    run_dirs: str | os.PathLike | Iterable[str | os.PathLike], operator: str = ALL_OPERATORS
) -> Pool:
    """Read run directories as one pool of trials.

    Args:
        run_dirs: one run directory or several (human session directories and/or
            simulated runs).
        operator: analyse only ``"human"`` or ``"simulated"`` runs, or ``"all"``.

    Returns:
        A :class:`Pool` whose rows carry ``operator``, ``run_dir``, a pool-unique
        ``participant`` id and the stored ``participant_index``.

    Raises:
        InvalidArgumentError: no directories, one given twice, an unknown ``operator``,
            or no directory of the selected kind.
        ParticipantCollisionError: a person's id has trials in two directories.
        FileNotFoundError: a directory is not a run directory.
    """
    _check_operator(operator)
    dirs = _as_dirs(run_dirs)
    configs = {d: load_config(d) for d in dirs}
    kind_of = {d: operator_kind(configs[d]) for d in dirs}
    chosen = [d for d in dirs if operator in (ALL_OPERATORS, kind_of[d])]
    if not chosen:
        found = ", ".join(f"{d} ({kind_of[d]})" for d in dirs)
        raise InvalidArgumentError(
            f"operator={operator!r}: none of the run directories holds {operator} "
            f"participants ({found})"
        )
    namespace = _simulated_namespaces([d for d in chosen if kind_of[d] != OPERATOR_HUMAN])
    owner: dict[str, Path] = {}  # a person's id -> the directory with their trials
    sources = []
    for d in chosen:
        kind, rows = kind_of[d], []
        for stored in load_trials(d):
            index = stored["participant"]
            if kind == OPERATOR_HUMAN:
                pid = participant_label(index)
                if owner.setdefault(pid, d) != d:
                    raise ParticipantCollisionError(
                        f"participant {pid} has trials in both {owner[pid]} and {d}: a "
                        "person's id must be unique across the pooled run directories "
                        "(leave one directory out, or correct the id of one session)"
                    )
            else:
                pid = namespace[d] + participant_key(index)
            rows.append(
                {
                    **stored,
                    "participant": pid,
                    "participant_index": index,
                    "operator": kind,
                    "run_dir": str(d),
                }
            )
        sources.append(Source(d, kind, configs[d], rows))
    present = {e for s in sources for e in s.config["envs"]}
    envs = tuple(e for e in ENVS if e in present) + tuple(sorted(present - set(ENVS)))
    left_out = tuple((d, kind_of[d]) for d in dirs if d not in chosen)
    return Pool(tuple(sources), [r for s in sources for r in s.rows], envs, operator, left_out)


def participant_summary(pool: Pool) -> list[dict]:
    """One entry per participant with stored trials: how far their session got.

    Returns:
        Dicts with ``participant``, ``operator``, ``run_dir``, ``group``, ``stored``
        (trials, aborted included), ``aborted``, ``expected`` (their trials in the
        protocol), ``complete`` (all stored) and ``by_paradigm`` (analysed trials per
        paradigm), in pool order.
    """
    out: dict[str, dict] = {}
    for s in pool.sources:
        for r in s.rows:
            e = out.setdefault(
                r["participant"],
                {
                    "participant": r["participant"],
                    "operator": s.operator,
                    "run_dir": str(s.run_dir),
                    "group": r["group"],
                    "stored": 0,
                    "aborted": 0,
                    "expected": s.trials_per_participant,
                    "by_paradigm": dict.fromkeys(PARADIGMS, 0),
                },
            )
            e["stored"] += 1
            e["aborted"] += r["outcome"] == ABORTED
            if r["outcome"] not in EXCLUDED_OUTCOMES:
                e["by_paradigm"][r["paradigm"]] += 1
    for e in out.values():
        e["complete"] = e["stored"] >= e["expected"]
    return list(out.values())


__all__ = [
    "ALL_OPERATORS",
    "OPERATOR_CHOICES",
    "ParticipantCollisionError",
    "Pool",
    "Source",
    "load_pool",
    "participant_summary",
]
