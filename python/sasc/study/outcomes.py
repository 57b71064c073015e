"""Trial outcomes that are not flights' physical endings, and which rows the statistics use.

An env ends a trial with ``success``, ``crash_ground``, ``crash_obstacle`` or
``out_of_bounds``; the study adds :data:`TIMEOUT` (time limit reached) and, for people,
:data:`ABORTED` (the person or the researcher stopped the trial: Escape, window close,
Ctrl-C, the pad's abort button, an unplugged pad). An aborted trial is stored but is
neither a success nor a failure: the statistics leave it out (:func:`analysed_rows`),
the outcome table still counts it.
"""

from __future__ import annotations

#: Outcome of a trial whose time limit ran out.
TIMEOUT = "timeout"
#: Outcome of a trial stopped by the person or the researcher.
ABORTED = "aborted"
#: Outcomes the success statistics and tables leave out.
EXCLUDED_OUTCOMES = frozenset({ABORTED})


def analysed_rows(rows: list[dict]) -> list[dict]:
    """The trial rows the statistics use: all but :data:`EXCLUDED_OUTCOMES`."""
    return [r for r in rows if r["outcome"] not in EXCLUDED_OUTCOMES]


__all__ = ["ABORTED", "EXCLUDED_OUTCOMES", "TIMEOUT", "analysed_rows"]
