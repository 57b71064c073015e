"""Calibrating the population against the paper's user-only results (Section 4.3).

Only the *naive user-only* arm is fitted: Group A ("user-only first") flew each env
under user-only control before any shared control, succeeding in 67% (Env 1, open),
35% (Env 2, moving) and 0% (Env 3, passage) of trials, 34% overall (Table 2). The
shared-control arm and the training effect (Group B's user-only trials) are then
predictions of the model, not fits.

:func:`naive_user_success` replays Group A's user-only block — every participant flies
10 trials per env, envs in a counterbalanced order, its skill carried across trials —
and :func:`calibrate` runs a coarse grid search over :class:`PopulationConfig` knobs,
scoring the per-env success rates against :data:`TARGETS`. Rerun with
``python -m sasc.operators.calibration``.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym

from sasc.errors import InvalidArgumentError
from sasc.operators.population import PopulationConfig, make_population
from sasc.operators.simulated import SimulatedOperator
from sasc.operators.trial import ENV_IDS, fly, make_env

#: Paper Table 2, "user-only first": success rate per env of naive operators.
TARGETS = {"open": 0.67, "moving": 0.35, "passage": 0.00}
#: Paper Table 2 overall naive rate and Fig. 4 rate over all user-only trials.
TARGET_NAIVE_ALL = 0.34
TARGET_USER_ALL = 0.385

# The 6 orders of the 3 envs, cycled over participants (counterbalancing).
_ORDERS = list(itertools.permutations(ENV_IDS))


@dataclass(frozen=True)
class CalibrationPoint:
    """One evaluated population config.

    Attributes:
        config: The population config.
        success: Naive user-only success rate per env.
        score: Sum of squared deviations from :data:`TARGETS`.
    """

    config: PopulationConfig
    success: dict[str, float]
    score: float


def _default_env_factory(env_key: str) -> gym.Env:
    return make_env(env_key, "user")


def naive_user_success(
    config: PopulationConfig,
    n: int = 10,
    seed: int = 0,
    trials_per_env: int = 10,
    max_time_s: float = 60.0,
    envs: Sequence[str] = tuple(ENV_IDS),
    env_factory: Callable[[str], gym.Env] | None = None,
) -> dict[str, float]:
    """Success rate per env of a naive population flying user-only (Group A's block).

    Args:
        config: Trait distributions.
        n: Participants.
        seed: Population seed (also seeds the episodes).
        trials_per_env: Trials per env per participant (paper: 10).
        max_time_s: Trial time limit (s).
        envs: Env keys to fly (in counterbalanced order per participant).
        env_factory: Builds the user-only env for a key (default: the sasc envs).

    Returns:
        Env key -> success rate.
    """
    if n < 1 or trials_per_env < 1:
        raise InvalidArgumentError("n and trials_per_env must be >= 1")
    factory = env_factory or _default_env_factory
    built = {k: factory(k) for k in envs}
    wins = dict.fromkeys(envs, 0)
    try:
        for p in make_population(n, seed, config):
            op = SimulatedOperator(p)
            order = [k for k in _ORDERS[p.participant % len(_ORDERS)] if k in built]
            for e_i, key in enumerate(order):
                for t in range(trials_per_env):
                    ep_seed = seed * 100_000 + p.participant * 1000 + e_i * 100 + t
                    outcome, _ = fly(built[key], op, ep_seed, max_time_s)
                    wins[key] += outcome == "success"
    finally:
        for env in built.values():
            env.close()
    return {k: wins[k] / (n * trials_per_env) for k in envs}


def score(success: Mapping[str, float]) -> float:
    """Sum of squared deviations of per-env success from :data:`TARGETS`."""
    return float(sum((success[k] - TARGETS[k]) ** 2 for k in success if k in TARGETS))


def calibrate(
    grid: Mapping[str, Sequence[float]],
    base: PopulationConfig | None = None,
    **kwargs: Any,
) -> list[CalibrationPoint]:
    """Grid search over population knobs; best first.

    Args:
        grid: Knob name (a :class:`PopulationConfig` field) -> values to try.
        base: Config the grid modifies (default: the current defaults).
        **kwargs: Passed to :func:`naive_user_success`.

    Returns:
        Every evaluated point, sorted by score.
    """
    base = base or PopulationConfig()
    names = list(grid)
    for name in names:
        if not hasattr(base, name):
            raise InvalidArgumentError(f"unknown PopulationConfig knob {name!r}")
    points = []
    for values in itertools.product(*(grid[k] for k in names)):
        cfg = replace(base, **dict(zip(names, values, strict=True)))
        success = naive_user_success(cfg, **kwargs)
        points.append(CalibrationPoint(cfg, success, score(success)))
    points.sort(key=lambda pt: pt.score)
    return points


def main() -> None:
    """Rerun the documented calibration and print the ranking as JSON lines."""
    grid = {
        "overgain_median": [0.4, 0.8, 1.2],
        "lapse_median": [0.05, 0.15],
        "speed_median": [3.0, 4.5],
    }
    for pt in calibrate(grid, n=12, seed=0):
        knobs = {k: getattr(pt.config, k) for k in grid}
        print(json.dumps({"knobs": knobs, "success": pt.success, "score": round(pt.score, 4)}))


if __name__ == "__main__":
    main()


__all__ = [
    "TARGETS",
    "TARGET_NAIVE_ALL",
    "TARGET_USER_ALL",
    "CalibrationPoint",
    "calibrate",
    "main",
    "naive_user_success",
    "score",
]
