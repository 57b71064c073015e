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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from sasc.errors import InvalidArgumentError
from sasc.operators.population import PopulationConfig, make_population
from sasc.operators.simulated import SimulatedOperator
from sasc.operators.trial import ENV_IDS, fly_layout, trial_core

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


def naive_user_success(
    config: PopulationConfig | None = None,
    n: int = 10,
    seed: int = 0,
    trials_per_env: int = 10,
    max_time_s: float = 60.0,
    envs: Sequence[str] = tuple(ENV_IDS),
) -> dict[str, float]:
    """Success rate per env of a naive population flying user-only (Group A's block).

    Every participant flies ``trials_per_env`` trials per env, envs in one of the six
    orders (cycled over participants), its skill carried across all its trials.

    Args:
        config: Trait distributions (default: the calibrated defaults).
        n: Participants.
        seed: Population seed (also seeds the episodes).
        trials_per_env: Trials per env per participant (paper: 10).
        max_time_s: Trial time limit (s).
        envs: Env keys to fly.

    Returns:
        Env key -> success rate.
    """
    if n < 1 or trials_per_env < 1:
        raise InvalidArgumentError("n and trials_per_env must be >= 1")
    for k in envs:
        if k not in ENV_IDS:
            raise InvalidArgumentError(f"envs must be among {sorted(ENV_IDS)}, got {k!r}")
    wins = dict.fromkeys(envs, 0)
    for p in make_population(n, seed, config):
        op = SimulatedOperator(p)
        order = [k for k in _ORDERS[p.participant % len(_ORDERS)] if k in wins]
        for e_i, key in enumerate(order):
            core = trial_core(key)
            for t in range(trials_per_env):
                ep_seed = seed * 100_000 + p.participant * 1000 + e_i * 100 + t
                outcome, _ = fly_layout(core, op, ep_seed, max_time_s)
                wins[key] += outcome == "success"
    return {k: wins[k] / (n * trials_per_env) for k in envs}


def score(success: Mapping[str, float]) -> float:
    """Sum of squared deviations of per-env success from :data:`TARGETS`."""
    return float(sum((success[k] - TARGETS[k]) ** 2 for k in success if k in TARGETS))


def _evaluate(args: tuple[PopulationConfig, dict[str, Any]]) -> CalibrationPoint:
    cfg, kwargs = args
    success = naive_user_success(cfg, **kwargs)
    return CalibrationPoint(cfg, success, score(success))


def calibrate(
    grid: Mapping[str, Sequence[float]],
    base: PopulationConfig | None = None,
    workers: int = 1,
    **kwargs: Any,
) -> list[CalibrationPoint]:
    """Grid search over population knobs; best first.

    Args:
        grid: Knob name (a :class:`PopulationConfig` field) -> values to try.
        base: Config the grid modifies (default: the current defaults).
        workers: Processes to evaluate points in (1: in this process).
        **kwargs: Passed to :func:`naive_user_success`.

    Returns:
        Every evaluated point, sorted by score (ties keep grid order).
    """
    base = base or PopulationConfig()
    names = list(grid)
    for name in names:
        if not hasattr(base, name):
            raise InvalidArgumentError(f"unknown PopulationConfig knob {name!r}")
    if workers < 1:
        raise InvalidArgumentError(f"workers must be >= 1, got {workers}")
    jobs = [
        (replace(base, **dict(zip(names, values, strict=True))), dict(kwargs))
        for values in itertools.product(*(grid[k] for k in names))
    ]
    if workers == 1:
        points = [_evaluate(j) for j in jobs]
    else:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(workers) as pool:
            points = pool.map(_evaluate, jobs, chunksize=1)
    points.sort(key=lambda pt: pt.score)
    return points


#: The documented search (docs/operators.md): knob -> values.
GRID = {
    "overgain_median": [0.1, 0.4],
    "side_belief_median": [0.6, 0.8],
    "lapse_median": [0.08, 0.16],
    "noise_median": [0.05, 0.15],
}


def main(argv: Sequence[str] | None = None) -> None:
    """Rerun the documented calibration; print the ranking as JSON lines (best first)."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m sasc.operators.calibration")
    ap.add_argument("--participants", type=int, default=8)
    ap.add_argument("--trials", type=int, default=10, help="trials per env per participant")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--top", type=int, default=10)
    a = ap.parse_args(argv)
    pts = calibrate(GRID, workers=a.workers, n=a.participants, trials_per_env=a.trials, seed=a.seed)
    for pt in pts[: a.top]:
        knobs = {k: getattr(pt.config, k) for k in GRID}
        print(json.dumps({"knobs": knobs, "success": pt.success, "score": round(pt.score, 4)}))


if __name__ == "__main__":
    main()


__all__ = [
    "GRID",
    "TARGETS",
    "TARGET_NAIVE_ALL",
    "TARGET_USER_ALL",
    "CalibrationPoint",
    "calibrate",
    "main",
    "naive_user_success",
    "score",
]
