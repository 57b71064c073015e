"""The paper's Fig. 4, Table 1 and Table 2 computed from ``trials.csv`` rows.

Each function returns plain dicts (numbers or None); :mod:`sasc.analysis.report`
renders them beside the paper's values.
"""

from __future__ import annotations

from sasc.analysis.stats import mann_whitney, mean_sd, rates_by, wilcoxon_paired
from sasc.study.outcomes import EXCLUDED_OUTCOMES
from sasc.study.protocol import PARADIGMS

#: Table 1 metrics (trials.csv columns) with their display names and units.
TABLE1_METRICS: dict[str, str] = {
    "path_length": "Path length (m)",
    "trial_time": "Trial time (s)",
    "final_speed": "Final speed (m/s)",
    "final_heading_deg": "Final heading (deg)",
}


def _success_cell(rows: list[dict]) -> dict:
    """Success of user vs shared in a subset of rows, with the paired Wilcoxon test."""
    cell: dict = {}
    per_p = rates_by(rows, ("participant", "paradigm"))
    for paradigm in ("user", "shared"):
        sub = [r for r in rows if r["paradigm"] == paradigm]
        cell[f"n_{paradigm}"] = len(sub)
        cell[paradigm] = sum(r["success"] for r in sub) / len(sub) if sub else None
        cell[f"{paradigm}_by_participant"] = {
            p: v for (p, par), v in sorted(per_p.items()) if par == paradigm
        }
        cell[f"{paradigm}_participant_stats"] = mean_sd(cell[f"{paradigm}_by_participant"].values())
    paired = sorted(set(cell["user_by_participant"]) & set(cell["shared_by_participant"]))
    cell["wilcoxon"] = wilcoxon_paired(
        [cell["shared_by_participant"][p] for p in paired],
        [cell["user_by_participant"][p] for p in paired],
    )
    return cell


def fig4(rows: list[dict], envs: tuple[str, ...]) -> dict:
    """Fig. 4: fraction of successful trials per paradigm, overall and per environment.

    Args:
        rows: trial rows (``load_trials``).
        envs: environment keys in display order.

    Returns:
        ``{"all": cell, "per_env": {env: cell}}``; a cell has ``user``/``shared``
        (pooled fraction of trials, None without trials), ``n_user``/``n_shared``,
        per-participant rates ``*_by_participant`` and their ``*_participant_stats``,
        and ``wilcoxon`` (shared vs user, paired over participants).
    """
    return {
        "all": _success_cell(rows),
        "per_env": {e: _success_cell([r for r in rows if r["env"] == e]) for e in envs},
    }


def table1(rows: list[dict], envs: tuple[str, ...]) -> dict:
    """Table 1: mean and sd of trajectory metrics over *successful* trials.

    Returns:
        ``{metric: {env: {paradigm: {"n", "mean", "sd"}}}}`` for :data:`TABLE1_METRICS`.
    """
    ok = [r for r in rows if r["success"]]
    return {
        m: {
            e: {
                par: mean_sd(r[m] for r in ok if r["env"] == e and r["paradigm"] == par)
                for par in ("user", "shared")
            }
            for e in envs
        }
        for m in TABLE1_METRICS
    }


def _order_cell(rows: list[dict]) -> dict:
    user = [r for r in rows if r["paradigm"] == "user"]
    rates = rates_by(user, ("participant", "group"))
    first = [v for (_, g), v in sorted(rates.items()) if g == "A"]
    second = [v for (_, g), v in sorted(rates.items()) if g == "B"]
    f, s = mean_sd(first), mean_sd(second)
    diff = s["mean"] - f["mean"] if f["mean"] is not None and s["mean"] is not None else None
    return {
        "first": f["mean"],
        "second": s["mean"],
        "difference": diff,
        "n_first": f["n"],
        "n_second": s["n"],
        "mann_whitney": mann_whitney(first, second),
    }


def table2(rows: list[dict], envs: tuple[str, ...]) -> dict:
    """Table 2: user-only success of group A (user-only first) vs group B (second).

    Rates are means over participants of each participant's user-only success rate;
    the test is a two-sided Mann-Whitney U over those rates.

    Returns:
        ``{env or "all": {"first", "second", "difference", "n_first", "n_second",
        "mann_whitney"}}``.
    """
    out = {e: _order_cell([r for r in rows if r["env"] == e]) for e in envs}
    out["all"] = _order_cell(rows)
    return out


def mode_fractions(rows: list[dict], envs: tuple[str, ...]) -> dict:
    """Mean fraction of accepted/blocked/replaced steps of shared trials, per env."""
    out = {}
    for e in envs:
        sub = [r for r in rows if r["env"] == e and r["paradigm"] == "shared"]
        out[e] = {
            k: mean_sd(r[f"frac_{k}"] for r in sub)["mean"]
            for k in ("accepted", "blocked", "replaced")
        }
        out[e]["n"] = len(sub)
    return out


#: Paradigms each participant-level test needs of a participant: Fig. 4's Wilcoxon pairs
#: shared with user-only rates, Table 2's Mann-Whitney compares user-only rates.
TEST_NEEDS: dict[str, tuple[str, ...]] = {"wilcoxon": PARADIGMS, "mann_whitney": ("user",)}


def _missing_reason(rows: list[dict], needs: tuple[str, ...]) -> str | None:
    """Why a participant's stored rows of one scope cannot enter a test, or None."""
    if not rows:
        return "no trials stored in this scope yet"
    why = []
    for par in needs:
        stored = [r for r in rows if r["paradigm"] == par]
        if not stored:
            why.append(f"no {par} trials stored yet")
        elif all(r["outcome"] in EXCLUDED_OUTCOMES for r in stored):
            outcomes = sorted({r["outcome"] for r in stored})
            why.append(f"every {par} trial was {' / '.join(outcomes)}")
    return "; ".join(why) or None


def left_out_of_tests(rows: list[dict], envs: tuple[str, ...]) -> dict:
    """Who each participant-level test leaves out, and why.

    Every participant with stored rows is considered; one enters a test of a scope (all
    environments, or one) when their analysed trials there cover :data:`TEST_NEEDS`
    (the criterion :func:`fig4` and :func:`table2` apply).

    Args:
        rows: stored trial rows, *including* the excluded outcomes (aborted trials), so
            that the reasons can say a paradigm's trials were all aborted.
        envs: environment keys.

    Returns:
        ``{test: {scope ("all" or env): {participant: reason}}}`` for the tests of
        :data:`TEST_NEEDS`; scopes without left-out participants are empty dicts.
    """
    participants = sorted({r["participant"] for r in rows})
    out: dict = {}
    for test, needs in TEST_NEEDS.items():
        out[test] = {}
        for scope in ("all", *envs):
            sub = rows if scope == "all" else [r for r in rows if r["env"] == scope]
            cell = {}
            for p in participants:
                reason = _missing_reason([r for r in sub if r["participant"] == p], needs)
                if reason is not None:
                    cell[p] = reason
            out[test][scope] = cell
    return out


def outcome_counts(rows: list[dict]) -> dict:
    """Number of trials per (paradigm, outcome)."""
    out: dict = {}
    for r in rows:
        d = out.setdefault(r["paradigm"], {})
        d[r["outcome"]] = d.get(r["outcome"], 0) + 1
    return out


__all__ = [
    "TABLE1_METRICS",
    "TEST_NEEDS",
    "fig4",
    "left_out_of_tests",
    "mode_fractions",
    "outcome_counts",
    "table1",
    "table2",
]
