"""One study trial: a participant flies one env under one paradigm.

:func:`run_trial` is what the study runner calls (``sasc.operators.trial:run_trial``,
the default ``--trial-fn`` stored in every run's ``config.json``). It restores the
participant's learning state, flies the trial's layout (seeded) under user-only or
safety-aware shared control until an outcome or the time limit, and returns the trial
record, the trajectory arrays of ``docs/CONTRACTS.md`` and the operator's new
learning state.

The parts live in their own modules and are re-exported here: the episode loops
(:mod:`sasc.operators.episode`), the trial's env, core and controller
(:mod:`sasc.operators.trial_env`) and the participants' traits
(:func:`sasc.operators.population.participant_params`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sasc.analysis.metrics import trial_metrics
from sasc.envs import ENV_IDS
from sasc.errors import InvalidArgumentError
from sasc.operators.base import CoreOperator
from sasc.operators.episode import (
    MODE_CODES,
    check_time_limit,
    core_seed,
    fly,
    fly_layout,
    max_steps,
)
from sasc.operators.population import participant_params
from sasc.operators.simulated import SimulatedOperator
from sasc.operators.trial_env import (
    WORLD_OPTIONS,
    check_keys,
    check_world,
    env_config,
    make_env,
    shared_options,
    trial_controller,
    trial_core,
)
from sasc.study.protocol import PARADIGMS

#: Default trial time limit (s) when neither the spec nor the config sets one.
DEFAULT_MAX_TIME_S = 60.0
#: The options :func:`run_trial` reads (``--option KEY=VALUE``): who flies
#: (``participants``, ``population``, ``population_seed``), for how long
#: (``max_time_s``), and the world and partner (``WORLD_OPTIONS``).
TRIAL_OPTIONS = ("participants", "population", "population_seed", "max_time_s", *WORLD_OPTIONS)


def check_trial_options(options: Mapping[str, Any] | None, build: bool = False) -> None:
    """Refuse a study option :func:`run_trial` would not read or could not use.

    Args:
        options: A study config's ``options``.
        build: Also draw participant 0 and build the world and the partner once (~1 s),
            so that a bad trait, physics field or controller option is named before the
            study starts, not at its first shared trial (``sasc study run`` does).

    Raises:
        InvalidArgumentError: naming the option.
    """
    if options is None:
        return
    if not isinstance(options, Mapping):
        raise InvalidArgumentError(f"options: expected a JSON object, got {options!r}")
    unknown = sorted(set(options) - set(TRIAL_OPTIONS))
    if unknown:
        raise InvalidArgumentError(
            f"options: {unknown} not read by the trial function "
            f"(sasc.operators.trial:run_trial); it takes {list(TRIAL_OPTIONS)}"
        )
    if options.get("max_time_s") is not None:
        check_time_limit(options["max_time_s"])
    check_world(options, build)
    if build:
        participant_params(0, options)


def trial_options(config: Mapping[str, Any] | None) -> dict[str, Any]:
    """The study config with its ``options`` (the trial function's settings) on top: what
    :func:`run_trial` reads, and pi_il's evaluation of a run with it."""
    config = dict(config or {})
    opts = dict(config.pop("options", None) or {})
    if "population_seed" not in opts and "seed" in config:
        opts["population_seed"] = config["seed"]
    return {**config, **opts}


def run_trial(
    spec: Any, operator_state: dict[str, Any] | None, config: Mapping[str, Any] | None
) -> tuple[dict[str, Any], dict[str, np.ndarray], dict[str, Any]]:
    """Run one study trial (the study runner's contract).

    Args:
        spec: A ``sasc.study.protocol.TrialSpec`` (or mapping) with ``participant``,
            ``env``, ``paradigm``, ``trial``, ``seed`` and optionally ``max_time_s``.
        operator_state: The participant's state from its previous trial (None: naive).
        config: Study config; its ``options`` (or top level) may set the participant
            traits (see :func:`participant_params`; ``population_seed`` defaults to the
            study ``seed``), ``max_time_s`` and the world options
            (``sasc.operators.trial_env.WORLD_OPTIONS``: ``env_kwargs``, ``preset``,
            ``shared_kwargs``).

    Returns:
        ``(record, trajectory, new_operator_state)``; the record has exactly
        ``sasc.study.table.RECORD_COLUMNS``, outcome ``"timeout"`` when time ran out.
    """

    def get(name: str, default: Any = None) -> Any:
        if isinstance(spec, Mapping):
            return spec.get(name, default)
        return getattr(spec, name, default)

    check_trial_options((config or {}).get("options"))
    config = trial_options(config)
    participant = int(get("participant", 0))
    env_key, paradigm = str(get("env")), str(get("paradigm"))
    check_keys(env_key, paradigm)
    seed = int(get("seed", 0))
    # `is None`, not `or`: a spec's explicit 0 is a bad limit to refuse, not "unset".
    limit = get("max_time_s")
    max_time = check_time_limit(
        config.get("max_time_s", DEFAULT_MAX_TIME_S) if limit is None else limit
    )
    params = participant_params(participant, config)
    skill = None
    if operator_state is not None:
        skill = operator_state.get("skill", operator_state)
    operator = SimulatedOperator(params, skill)
    controller = None
    if paradigm == "shared":
        controller = trial_controller(env_key, shared_options(config))
    core = trial_core(env_key, env_config(config))
    outcome, traj = fly_layout(core, operator, seed, max_time, controller)
    clearance = traj.pop("clearance")
    record = trial_metrics(traj, outcome or "timeout", clearance=clearance)
    return record, traj, {"params": params.to_dict(), "skill": operator.get_state()}


__all__ = [
    "CoreOperator",
    "DEFAULT_MAX_TIME_S",
    "TRIAL_OPTIONS",
    "check_trial_options",
    "ENV_IDS",
    "MODE_CODES",
    "PARADIGMS",
    "core_seed",
    "fly",
    "fly_layout",
    "make_env",
    "max_steps",
    "participant_params",
    "run_trial",
    "shared_options",
    "trial_controller",
    "trial_core",
    "trial_options",
]
