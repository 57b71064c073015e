"""Statistics against hand-computed cases (exact null distributions, means and sds)."""

from __future__ import annotations

import math

import pytest
from sasc.analysis.stats import mann_whitney, mean_sd, rates_by, stars, wilcoxon_paired


def test_mean_sd_by_hand():
    r = mean_sd([2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0])
    assert r["n"] == 8 and r["mean"] == 5.0
    assert r["sd"] == pytest.approx(math.sqrt(32.0 / 7.0))  # sum of squares 32, ddof=1
    assert mean_sd([]) == {"n": 0, "mean": None, "sd": None}
    assert mean_sd([3.0]) == {"n": 1, "mean": 3.0, "sd": None}
    with pytest.raises(ValueError, match="finite"):
        mean_sd([1.0, float("nan")])


def test_wilcoxon_exact_by_hand():
    # All 5 differences positive: W- = 0, exact two-sided p = 2 / 2**5.
    r = wilcoxon_paired([1, 2, 3, 4, 5], [0, 0, 0, 0, 0])
    assert r["pvalue"] == pytest.approx(2 / 32) and r["statistic"] == 0.0
    # Differences 1, 2, 3, 4, -5: W- = 5; subsets of {1..5} with sum <= 5 number 10,
    # so two-sided p = 2 * 10 / 32.
    r = wilcoxon_paired([1, 2, 3, 4, 0], [0, 0, 0, 0, 5])
    assert r["statistic"] == 5.0 and r["pvalue"] == pytest.approx(20 / 32)


def test_wilcoxon_zero_differences():
    r = wilcoxon_paired([0.5, 0.5, 0.1], [0.5, 0.5, 0.1])
    assert (r["statistic"], r["pvalue"], r["n_nonzero"]) == (0.0, 1.0, 0)
    assert "zero" in r["note"]
    # Zeros are dropped (classic test): same as the three non-zero pairs alone.
    with_zero = wilcoxon_paired([1, 2, 3, 7], [0, 0, 0, 7])
    assert with_zero["n_nonzero"] == 3
    assert with_zero["pvalue"] == pytest.approx(2 / 8)
    assert wilcoxon_paired([], [])["pvalue"] is None
    with pytest.raises(ValueError, match="pair"):
        wilcoxon_paired([1, 2], [1])


def test_mann_whitney_exact_by_hand():
    # Complete separation, n = m = 3: P(U = 0) = 1 / C(6, 3) = 1/20; two-sided 0.1.
    r = mann_whitney([1, 2, 3], [4, 5, 6])
    assert r["statistic"] == 0.0 and r["pvalue"] == pytest.approx(0.1)
    # x = 1, 2, 4 vs y = 3, 5, 6: U_x = 1; P(U <= 1) = 2/20, two-sided 0.2.
    r = mann_whitney([1, 2, 4], [3, 5, 6])
    assert r["statistic"] == 1.0 and r["pvalue"] == pytest.approx(0.2)


def test_mann_whitney_degenerate():
    r = mann_whitney([0.0, 0.0], [0.0, 0.0, 0.0])
    assert r["pvalue"] == 1.0 and "equal" in r["note"]
    assert mann_whitney([], [1.0])["pvalue"] is None


def test_rates_and_stars():
    rows = [
        {"participant": 0, "paradigm": "user", "success": 1},
        {"participant": 0, "paradigm": "user", "success": 0},
        {"participant": 0, "paradigm": "shared", "success": 1},
    ]
    assert rates_by(rows, ("participant", "paradigm")) == {(0, "user"): 0.5, (0, "shared"): 1.0}
    assert [stars(p) for p in (0.001, 0.007, 0.03, 0.2, None)] == ["***", "**", "*", "n.s.", ""]
