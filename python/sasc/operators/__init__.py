"""Operators: who holds the sticks — simulated participants, a person, a policy.

See ``docs/operators.md`` for the design and the calibration result.
"""

from __future__ import annotations

from sasc.operators.base import Operator, Transition, engine_power, visible_info
from sasc.operators.population import PopulationConfig, make_participant, make_population
from sasc.operators.simulated import OperatorParams, SimulatedOperator
from sasc.operators.skill import SkillState
from sasc.operators.trial import fly, make_env, run_trial

__all__ = [
    "Operator",
    "OperatorParams",
    "PopulationConfig",
    "SimulatedOperator",
    "SkillState",
    "Transition",
    "engine_power",
    "fly",
    "make_env",
    "make_participant",
    "make_population",
    "run_trial",
    "visible_info",
]
