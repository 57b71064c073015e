"""Flying Group A's user-only block: what one population draw does before any shared
control (development seeds only)."""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from sasc.analysis.tables import TABLE1_METRICS
from sasc.envs import ENV_IDS
from sasc.errors import InvalidArgumentError
from sasc.operators.episode import fly_layout
from sasc.operators.population import PopulationConfig, make_population
from sasc.operators.simulated import OperatorParams, SimulatedOperator
from sasc.operators.trial_env import trial_core
from sasc.seeds import require_development

# The 6 orders of the 3 envs, cycled over participants (counterbalancing).
_ORDERS = list(itertools.permutations(ENV_IDS))


def fly_block(
    params: Sequence[OperatorParams],
    seed: int,
    trials_per_env: int = 10,
    max_time_s: float = 60.0,
    env_config: Mapping[str, Any] | None = None,
    layout: Mapping[str, Any] | None = None,
) -> Iterator[tuple[OperatorParams, str, str | None, dict[str, np.ndarray]]]:
    """Group A's user-only block, flown by ``params``: every flight as it lands.

    Every participant flies ``trials_per_env`` trials per env, envs in one of the six
    orders (cycled over participants), its skill carried across all its trials (so
    later envs are flown with some practice, as in the paper).

    Args:
        params: The participants (``make_population(n, seed, config)``).
        seed: Population seed (seeds the episodes); a development seed.
        trials_per_env: Trials per env per participant (paper: 10).
        max_time_s: Trial time limit (s).
        env_config: The world's physics/reward config (``trial_env.env_config``; None:
            the defaults), to calibrate for a lander other than Gymnasium's.
        layout: Layout fields laid over every preset's (``trial_env.trial_core``), to
            calibrate for other worlds (e.g. ``{"finish_x": 32}``, a shorter crossing).

    Yields:
        ``(participant, env key, outcome, trajectory)`` of each trial, in flying order.
    """
    require_development(seed, "seed")
    if trials_per_env < 1:
        raise InvalidArgumentError(f"trials_per_env must be >= 1, got {trials_per_env}")
    for p in params:
        op = SimulatedOperator(p)
        for e_i, key in enumerate(_ORDERS[p.participant % len(_ORDERS)]):
            core = trial_core(key, env_config, layout)
            for t in range(trials_per_env):
                ep_seed = seed * 100_000 + p.participant * 1000 + e_i * 100 + t
                outcome, traj = fly_layout(core, op, ep_seed, max_time_s)
                yield p, key, outcome, traj


def fly_draw(
    config: PopulationConfig | None = None,
    n: int = 10,
    seed: int = 0,
    trials_per_env: int = 10,
    max_time_s: float = 60.0,
    env_config: Mapping[str, Any] | None = None,
    layout: Mapping[str, Any] | None = None,
) -> list[dict[str, dict[str, Any]]]:
    """Group A's user-only block (:func:`fly_block`), flown by one population draw.

    Args:
        config: Trait distributions (default: the calibrated defaults).
        n: Participants.
        seed: Population seed (also seeds the episodes); a development seed.
        trials_per_env: Trials per env per participant (paper: 10).
        max_time_s: Trial time limit (s).
        env_config: The world's physics/reward config (as :func:`fly_block`).
        layout: Layout fields over every preset's (as :func:`fly_block`).

    Returns:
        One dict per participant: env key -> ``{"wins": successes, "table1": [[path
        length, trial time, final speed, final heading], ...] of its successful trials}``.
    """
    from sasc.study.storage import trial_metrics  # noqa: PLC0415

    # make_population checks n; fly_block checks the seed and trials_per_env.
    params = make_population(n, seed, config)
    out = [{k: {"wins": 0, "table1": []} for k in ENV_IDS} for _ in params]
    flights = fly_block(params, seed, trials_per_env, max_time_s, env_config, layout)
    for p, key, outcome, traj in flights:
        if outcome == "success":
            m = trial_metrics(traj, outcome, clearance=traj["clearance"])
            cell: dict[str, Any] = out[p.participant][key]
            cell["wins"] += 1
            cell["table1"].append([m[k] for k in TABLE1_METRICS])
    return out


def naive_user_block(
    config: PopulationConfig | None = None,
    n: int = 10,
    seed: int = 0,
    trials_per_env: int = 10,
    max_time_s: float = 60.0,
) -> list[dict[str, int]]:
    """Successes per participant per env of :func:`fly_draw` (arguments as there)."""
    draw = fly_draw(config, n, seed, trials_per_env, max_time_s)
    return [{k: c["wins"] for k, c in p.items()} for p in draw]


__all__ = [
    "fly_block",
    "fly_draw",
    "naive_user_block",
]
