"""Shared control lets a small seeded population of simulated operators (a
development population, not the study's) succeed clearly more often than flying
alone, in every study env."""

from __future__ import annotations

import pytest
from sasc.operators.trial import run_trial

pytestmark = pytest.mark.slow

#: Development population seed (the study uses its own seed, 0 by default).
POPULATION_SEED = 11
PARTICIPANTS = 4
TRIALS = 3


def _success(env: str, paradigm: str) -> float:
    cfg = {"options": {"population_seed": POPULATION_SEED, "max_time_s": 45.0}}
    wins = 0
    for p in range(PARTICIPANTS):
        state = None
        for t in range(TRIALS):
            spec = {
                "participant": p,
                "env": env,
                "paradigm": paradigm,
                "trial": t,
                "seed": POPULATION_SEED * 1000 + p * 100 + t + 7,
            }
            rec, _, state = run_trial(spec, state, cfg)
            wins += rec["outcome"] == "success"
    return wins / (PARTICIPANTS * TRIALS)


#: Least shared success per env. In the passage the certified rescue's side pulses can
#: hold a pilot at the gap's entrance until time runs out (this population: 8 of 12
#: succeed, none crashes; the view-extrapolation population's 11 of 12).
MIN_SHARED = {"open": 0.6, "moving": 0.6, "passage": 0.5}


@pytest.mark.parametrize("env", ["open", "moving", "passage"])
def test_shared_control_beats_user_only(env):
    user, shared = _success(env, "user"), _success(env, "shared")
    assert shared >= user + 0.2, f"{env}: shared {shared:.2f} vs user {user:.2f}"
    assert shared >= MIN_SHARED[env], f"{env}: shared success {shared:.2f}"
