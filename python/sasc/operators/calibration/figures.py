"""From a draw's flights to the calibration's figures and its objective.

The targets (the paper's user-only first figures, read from :mod:`sasc.analysis.paper`),
one draw's figures, their expected value over draws, the standardised residuals and the
objective the calibration minimises, and the table that prints them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, TypeVar

import numpy as np

from sasc.analysis.paper import paper_table1, paper_table2
from sasc.analysis.tables import TABLE1_METRICS
from sasc.envs import ENV_IDS
from sasc.errors import InvalidArgumentError

_T = TypeVar("_T")


def _paper(value: _T | None, what: str) -> _T:
    """A paper figure the calibration needs (sasc/analysis/paper_results.json has them)."""
    if value is None:
        raise KeyError(f"paper_results.json lacks {what}")
    return value


#: Paper Table 2, "user-only first": success rate per env of naive operators.
TARGETS = {e: _paper(paper_table2(e), f"Table 2 {e}")["first"] for e in ENV_IDS}


#: Paper Table 1, user-only: (mean, sd) per metric per env.
TABLE1_TARGETS = {
    m: {e: _paper(paper_table1(m, e, "user"), f"Table 1 {m} {e}") for e in ENV_IDS}
    for m in TABLE1_METRICS
}


#: Scale of a success residual in the objective: the 5-point target tolerance (#10).
SUCCESS_SCALE = 0.05


def block_rates(
    block: Sequence[Mapping[str, int]], trials_per_env: int
) -> tuple[dict[str, float], dict[str, float]]:
    """Success rate per env and its participant-clustered standard error.

    Args:
        block: Output of :func:`naive_user_block`.
        trials_per_env: Trials per env per participant it was flown with.

    Returns:
        ``(rate, se)``, both env key -> float. With one participant the se is NaN.
    """
    if not block:
        raise InvalidArgumentError("block must hold at least one participant")
    n = len(block)
    rate, se = {}, {}
    for k in block[0]:
        r = [b[k] / trials_per_env for b in block]
        m = sum(r) / n
        rate[k] = m
        se[k] = math.sqrt(sum((x - m) ** 2 for x in r) / (n - 1) / n) if n > 1 else math.nan
    return rate, se


def draw_figures(draw: Sequence[Mapping[str, Mapping[str, Any]]], trials_per_env: int) -> dict:
    """One draw's calibration figures: success per env and Table 1 means per env.

    Returns:
        ``{"success": {env: rate}, "table1": {metric: {env: mean or None}}}`` (None:
        no successful trial in that env).
    """
    block = [{k: c["wins"] for k, c in p.items()} for p in draw]
    success = block_rates(block, trials_per_env)[0]
    table1: dict[str, dict[str, float | None]] = {}
    for j, m in enumerate(TABLE1_METRICS):
        table1[m] = {}
        for e in ENV_IDS:
            vals = [row[j] for p in draw for row in p[e]["table1"]]
            table1[m][e] = float(np.mean(vals)) if vals else None
    return {"success": success, "table1": table1}


def _mean_se(values: Sequence[float | None]) -> tuple[float | None, float | None]:
    v = [x for x in values if x is not None]
    if not v:
        return None, None
    se = float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else None
    return float(np.mean(v)), se


def expected_figures(per_draw: Sequence[dict]) -> dict:
    """Mean over draws of each figure and its standard error (sd over draws / sqrt(k)).

    Returns:
        ``{"success": {env: (mean, se)}, "table1": {metric: {env: (mean, se)}}}``;
        a Table 1 figure is averaged over the draws where it is defined.
    """
    return {
        "success": {e: _mean_se([d["success"][e] for d in per_draw]) for e in ENV_IDS},
        "table1": {
            m: {e: _mean_se([d["table1"][m][e] for d in per_draw]) for e in ENV_IDS}
            for m in TABLE1_METRICS
        },
    }


def residuals(expected: dict) -> dict[str, float]:
    """Standardised deviations from the paper: success in units of
    :data:`SUCCESS_SCALE`, Table 1 in units of the paper's sd.

    Table 1 counts only in envs where the paper's first block had successful trials
    (its passage user-only row comes from the second block, which is never fitted),
    and only where ours is defined.
    """
    out = {}
    for e, (m, _) in expected["success"].items():
        out[f"success/{e}"] = (m - TARGETS[e]) / SUCCESS_SCALE
    for metric, per_env in expected["table1"].items():
        for e, (m, _) in per_env.items():
            if m is not None and TARGETS[e] > 0:
                mean, sd = TABLE1_TARGETS[metric][e]
                out[f"{metric}/{e}"] = (m - mean) / sd
    return out


def objective(expected: dict) -> float:
    """Sum of squared :func:`residuals` (the calibration minimises it)."""
    return float(sum(r * r for r in residuals(expected).values()))


def format_figures(expected: dict) -> str:
    """Markdown table: ours (mean ± SE over draws) beside the paper, per env."""

    def cell(ms: tuple, scale: float = 1.0) -> str:
        m, se = ms
        if m is None:
            return "n/a"
        return f"{scale * m:.1f}" + ("" if se is None else f" ± {scale * se:.1f}")

    rows = ["| figure | " + " | ".join(ENV_IDS) + " |", "|---|" + "---|" * len(ENV_IDS)]
    ours = [cell(expected["success"][e], 100) for e in ENV_IDS]
    rows.append("| user-only first success (%), ours | " + " | ".join(ours) + " |")
    rows.append("| paper | " + " | ".join(f"{100 * TARGETS[e]:.0f}" for e in ENV_IDS) + " |")
    for m, name in TABLE1_METRICS.items():
        ours = [cell(expected["table1"][m][e]) for e in ENV_IDS]
        rows.append(f"| {name}, ours | " + " | ".join(ours) + " |")
        paper = [f"{TABLE1_TARGETS[m][e][0]:.1f} ± {TABLE1_TARGETS[m][e][1]:.1f}" for e in ENV_IDS]
        rows.append("| paper (mean ± sd) | " + " | ".join(paper) + " |")
    return "\n".join(rows)


__all__ = [
    "SUCCESS_SCALE",
    "TABLE1_TARGETS",
    "TARGETS",
    "block_rates",
    "draw_figures",
    "expected_figures",
    "format_figures",
    "objective",
    "residuals",
]
