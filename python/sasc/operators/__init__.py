"""Operators: who holds the sticks — simulated participants, a person, a policy.

See ``docs/operators.md`` for the design and the calibration result.
"""

from __future__ import annotations

from sasc.operators.base import CoreOperator, Operator, Transition, engine_power, visible_info
from sasc.operators.episode import fly, fly_layout
from sasc.operators.population import (
    POPULATIONS,
    PopulationConfig,
    make_participant,
    make_population,
    participant_params,
)
from sasc.operators.simulated import OperatorParams, SimulatedOperator
from sasc.operators.skill import SkillState
from sasc.operators.trial import run_trial
from sasc.operators.trial_env import make_env

__all__ = [
    "POPULATIONS",
    "CoreOperator",
    "Operator",
    "OperatorParams",
    "PopulationConfig",
    "SimulatedOperator",
    "SkillState",
    "Transition",
    "engine_power",
    "fly",
    "fly_layout",
    "make_env",
    "make_participant",
    "make_population",
    "participant_params",
    "run_trial",
    "visible_info",
]
