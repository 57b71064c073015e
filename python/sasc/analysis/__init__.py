"""Analysis of study runs: the paper's Fig. 4, Tables 1-2 and the Markdown report, of one
run directory or several pooled (people's sessions and simulated runs)."""

from __future__ import annotations

from sasc.analysis.pool import load_pool
from sasc.analysis.report import write_report
from sasc.analysis.stats import mann_whitney, mean_sd, wilcoxon_paired
from sasc.analysis.tables import fig4, left_out_of_tests, table1, table2

__all__ = [
    "fig4",
    "left_out_of_tests",
    "load_pool",
    "mann_whitney",
    "mean_sd",
    "table1",
    "table2",
    "wilcoxon_paired",
    "write_report",
]
