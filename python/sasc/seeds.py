"""The evaluation rule's one home: which seeds are for development, which for reporting.

Every seed sasc takes at the top of a job (a study's population seed, from which every
trial seed derives; an imitation evaluation's start seed; a safety benchmark's seed) is
either a *development* seed or a *reporting* seed:

* development seeds, ``0 <= seed < REPORTING_MIN``: tests, tuning, calibration, docs
  experiments and CI. Defaults, thresholds and operator behaviours are chosen here only.
* reporting seeds, ``seed >= REPORTING_MIN``: used only to produce the headline figures
  of the README and of a report; nothing is chosen by looking at them.

See docs/evaluation.md.
"""

from __future__ import annotations

#: Smallest reporting seed; every seed below it is a development seed.
REPORTING_MIN = 100

#: The population seeds behind the README's headline figures (mean +- sd over these).
REPORTING_SEEDS: tuple[int, ...] = (101, 202, 303, 404, 505)

#: Development population seeds for tuning and calibration (draws of a population).
DEVELOPMENT_SEEDS: tuple[int, ...] = tuple(range(10))


def is_reporting(seed: int) -> bool:
    """Whether ``seed`` is reserved for reporting (``seed >= REPORTING_MIN``)."""
    return int(seed) >= REPORTING_MIN


def require_development(seed: int, what: str = "seed") -> int:
    """Return ``seed`` if it is a development seed, else raise ``ValueError``.

    Tuning and calibration entry points call this so a reporting seed cannot be tuned on.
    """
    seed = int(seed)
    if seed < 0:
        raise ValueError(f"{what} must be a non-negative integer, got {seed}")
    if is_reporting(seed):
        raise ValueError(
            f"{what}={seed} is a reporting seed (>= {REPORTING_MIN}); tuning and calibration "
            f"use development seeds 0..{REPORTING_MIN - 1} only (docs/evaluation.md)"
        )
    return seed


__all__ = [
    "DEVELOPMENT_SEEDS",
    "REPORTING_MIN",
    "REPORTING_SEEDS",
    "is_reporting",
    "require_development",
]
