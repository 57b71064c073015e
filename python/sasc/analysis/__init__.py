"""Analysis of study runs: the paper's Fig. 4, Tables 1-2 and the Markdown report, of one
run directory or several pooled (people's sessions and simulated runs); the metric
columns of a trial (:mod:`sasc.analysis.metrics`).

The names below are imported on first use: a study worker computes a trial's metrics
(:mod:`sasc.analysis.metrics`) without loading the report's plotting and statistics.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sasc.analysis.metrics import trial_metrics
    from sasc.analysis.pool import load_pool
    from sasc.analysis.report import write_report
    from sasc.analysis.stats import mann_whitney, mean_sd, wilcoxon_paired
    from sasc.analysis.tables import fig4, left_out_of_tests, table1, table2

_HOMES = {
    "fig4": "tables",
    "left_out_of_tests": "tables",
    "load_pool": "pool",
    "mann_whitney": "stats",
    "mean_sd": "stats",
    "table1": "tables",
    "table2": "tables",
    "trial_metrics": "metrics",
    "wilcoxon_paired": "stats",
    "write_report": "report",
}


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'sasc.analysis' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"sasc.analysis.{home}"), name)
    globals()[name] = value
    return value


__all__ = [
    "fig4",
    "left_out_of_tests",
    "load_pool",
    "mann_whitney",
    "mean_sd",
    "table1",
    "table2",
    "trial_metrics",
    "wilcoxon_paired",
    "write_report",
]
