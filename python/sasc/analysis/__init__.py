"""Analysis of a study run: the paper's Fig. 4, Tables 1-2 and the Markdown report."""

from __future__ import annotations

from sasc.analysis.report import write_report
from sasc.analysis.stats import mann_whitney, mean_sd, wilcoxon_paired
from sasc.analysis.tables import fig4, table1, table2

__all__ = ["fig4", "mann_whitney", "mean_sd", "table1", "table2", "wilcoxon_paired", "write_report"]
