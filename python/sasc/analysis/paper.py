"""The paper's reported numbers (shipped as ``paper_results.json``), by our env keys."""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources

#: Our environment keys -> the paper's names (Env 1, 2, 3).
PAPER_ENV = {"open": "env1", "moving": "env2", "passage": "env3"}
#: Table 1 metric columns -> the paper's keys.
PAPER_METRIC = {
    "path_length": "path_length_m",
    "trial_time": "trial_time_s",
    "final_speed": "final_speed_m_per_s",
    "final_heading_deg": "final_heading_deg",
}


@lru_cache(maxsize=1)
def paper_results() -> dict:
    """The whole ``paper_results.json`` (a copy of the paper's reported numbers)."""
    text = resources.files("sasc.analysis").joinpath("paper_results.json").read_text()
    return json.loads(text)


def paper_success_overall() -> dict:
    """Fig. 4, all environments: ``{"user": 0.385, "shared": 0.96, "wilcoxon_p": "< 0.005"}``."""
    return dict(paper_results()["fig4_success_rate"]["all"])


def paper_table1(metric: str, env: str, paradigm: str) -> tuple[float, float] | None:
    """Table 1 value (mean, sd) of ``metric`` in ``env`` under ``paradigm``, or None."""
    table = paper_results()["table1_successful_trials_mean_sd"]
    try:
        mean, sd = table[PAPER_METRIC[metric]][PAPER_ENV[env]][paradigm]
    except KeyError:
        return None
    return float(mean), float(sd)


def paper_table2(env: str) -> dict | None:
    """Table 2 row: ``{"first", "second", "mann_whitney_p"}``; ``env`` may be ``"all"``."""
    key = "all" if env == "all" else PAPER_ENV.get(env)
    row = paper_results()["table2_user_only_success"].get(key) if key else None
    return dict(row) if row else None


__all__ = [
    "PAPER_ENV",
    "PAPER_METRIC",
    "paper_results",
    "paper_success_overall",
    "paper_table1",
    "paper_table2",
]
