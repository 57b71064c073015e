"""The study of the paper (Section 4.3): protocol, run-directory storage, executors
and the runner that resumes an interrupted study where it stopped."""

from __future__ import annotations

from sasc.study.frames import load_trials
from sasc.study.protocol import (
    ENVS,
    PARADIGMS,
    ParticipantPlan,
    Protocol,
    TrialSpec,
    build_protocol,
    trial_id,
)
from sasc.study.runner import (
    DEFAULT_TRIAL_FN,
    RunResult,
    TrialFunctionError,
    run_study,
    study_config,
)
from sasc.study.storage import (
    TRIAL_COLUMNS,
    ConfigMismatchError,
    iter_trajectories,
    load_trajectory,
    trial_metrics,
)

__all__ = [
    "DEFAULT_TRIAL_FN",
    "ENVS",
    "PARADIGMS",
    "TRIAL_COLUMNS",
    "ConfigMismatchError",
    "ParticipantPlan",
    "Protocol",
    "RunResult",
    "TrialFunctionError",
    "TrialSpec",
    "build_protocol",
    "iter_trajectories",
    "load_trajectory",
    "load_trials",
    "run_study",
    "study_config",
    "trial_id",
    "trial_metrics",
]
