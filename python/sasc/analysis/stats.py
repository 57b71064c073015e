"""Statistics of the paper's analysis: rates per participant, Wilcoxon, Mann-Whitney.

All results are plain dicts with finite numbers or ``None`` (never NaN), so that the
report can say "n/a" instead of printing noise.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable
from typing import Any

import numpy as np
from scipy import stats as sps

from sasc.errors import InvalidArgumentError


def mean_sd(values: Iterable[float]) -> dict:
    """Mean and sample standard deviation (``ddof=1``).

    Args:
        values: finite numbers.

    Returns:
        ``{"n", "mean", "sd"}``; ``mean`` is None for no values, ``sd`` is None for
        fewer than two values.
    """
    a = np.asarray(list(values), dtype=np.float64)
    if a.size and not np.all(np.isfinite(a)):
        raise InvalidArgumentError("mean_sd: values must be finite")
    n = int(a.size)
    mean = float(a.mean()) if n else None
    sd = float(a.std(ddof=1)) if n >= 2 else None
    return {"n": n, "mean": mean, "sd": sd}


def rates_by(rows: list[dict], keys: tuple[str, ...]) -> dict[tuple, float]:
    """Success rate of the rows in each group of ``keys`` (e.g. participant, paradigm).

    Args:
        rows: trial rows (with a ``success`` column of 0/1).
        keys: columns to group by.

    Returns:
        ``{key tuple: fraction of successful trials}`` for every group with trials.
    """
    n: defaultdict[tuple, int] = defaultdict(int)
    s: defaultdict[tuple, int] = defaultdict(int)
    for r in rows:
        k = tuple(r[c] for c in keys)
        n[k] += 1
        s[k] += int(r["success"])
    return {k: s[k] / n[k] for k in n}


def wilcoxon_paired(x: Iterable[float], y: Iterable[float]) -> dict:
    """Two-sided Wilcoxon signed-rank test of paired samples ``x`` vs ``y``.

    Zero differences are dropped (``zero_method="wilcox"``, the classic test); scipy
    picks the exact null distribution for small samples without ties and the normal
    approximation otherwise.

    Args:
        x: first sample (e.g. per-participant shared success rates).
        y: second sample, same length and pairing.

    Returns:
        ``{"n", "n_nonzero", "statistic", "pvalue", "note"}``; if every difference is
        zero there is no evidence of a difference: statistic 0, p-value 1, and a note.
        With no pairs at all, statistic and p-value are None.
    """
    x = np.asarray(list(x), dtype=np.float64)
    y = np.asarray(list(y), dtype=np.float64)
    if x.shape != y.shape:
        raise InvalidArgumentError(
            f"wilcoxon_paired: x and y must pair up, got {x.shape} and {y.shape}"
        )
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise InvalidArgumentError("wilcoxon_paired: values must be finite")
    d = x - y
    nz = int(np.count_nonzero(d))
    out: dict[str, Any] = {
        "n": int(d.size),
        "n_nonzero": nz,
        "statistic": None,
        "pvalue": None,
        "note": "",
    }
    if d.size == 0:
        out["note"] = "no pairs"
        return out
    if nz == 0:
        out.update(statistic=0.0, pvalue=1.0, note="all differences are zero")
        return out
    res = sps.wilcoxon(x, y, zero_method="wilcox", alternative="two-sided")
    out.update(statistic=float(res.statistic), pvalue=float(res.pvalue))
    return out


def mann_whitney(x: Iterable[float], y: Iterable[float]) -> dict:
    """Two-sided Mann-Whitney U test of independent samples ``x`` and ``y``.

    Args:
        x: first sample (e.g. group A participants' user-only success rates).
        y: second sample (group B).

    Returns:
        ``{"n_x", "n_y", "statistic" (U of x), "pvalue", "note"}``; if all values are
        equal the p-value is 1 with a note; with an empty sample, None.
    """
    x = np.asarray(list(x), dtype=np.float64)
    y = np.asarray(list(y), dtype=np.float64)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise InvalidArgumentError("mann_whitney: values must be finite")
    out: dict[str, Any] = {
        "n_x": int(x.size),
        "n_y": int(y.size),
        "statistic": None,
        "pvalue": None,
        "note": "",
    }
    if x.size == 0 or y.size == 0:
        out["note"] = "empty sample"
        return out
    allv = np.concatenate([x, y])
    if np.all(allv == allv[0]):
        out.update(statistic=x.size * y.size / 2.0, pvalue=1.0, note="all values are equal")
        return out
    res = sps.mannwhitneyu(x, y, alternative="two-sided")
    out.update(statistic=float(res.statistic), pvalue=float(res.pvalue))
    return out


def stars(p: float | None) -> str:
    """Significance marker: ``***`` p < 0.005 (the paper's threshold), ``**`` < 0.01,
    ``*`` < 0.05, ``n.s.`` otherwise, ``""`` when there is no test."""
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return ""
    if p < 0.005:
        return "***"
    if p < 0.01:
        return "**"
    if p < 0.05:
        return "*"
    return "n.s."


__all__ = ["mann_whitney", "mean_sd", "rates_by", "stars", "wilcoxon_paired"]
