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
import math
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
        se: Standard error of each rate, clustered by participant (the sd of the
            participants' own rates over sqrt(n)), so it counts between-participant
            spread, not only the binomial noise of the trials.
        score: Sum of squared deviations from :data:`TARGETS`.
    """

    config: PopulationConfig
    success: dict[str, float]
    se: dict[str, float]
    score: float


def naive_user_block(
    config: PopulationConfig | None = None,
    n: int = 10,
    seed: int = 0,
    trials_per_env: int = 10,
    max_time_s: float = 60.0,
    envs: Sequence[str] = tuple(ENV_IDS),
) -> list[dict[str, int]]:
    """Successes per participant per env of a naive population flying user-only.

    This replays Group A's block: every participant flies ``trials_per_env`` trials per
    env, envs in one of the six orders (cycled over participants), its skill carried
    across all its trials (so later envs are flown with some practice, as in the paper).

    Args:
        config: Trait distributions (default: the calibrated defaults).
        n: Participants.
        seed: Population seed (also seeds the episodes).
        trials_per_env: Trials per env per participant (paper: 10).
        max_time_s: Trial time limit (s).
        envs: Env keys to fly.

    Returns:
        One dict per participant: env key -> successes out of ``trials_per_env``.
    """
    if n < 1 or trials_per_env < 1:
        raise InvalidArgumentError("n and trials_per_env must be >= 1")
    for k in envs:
        if k not in ENV_IDS:
            raise InvalidArgumentError(f"envs must be among {sorted(ENV_IDS)}, got {k!r}")
    out = []
    for p in make_population(n, seed, config):
        op = SimulatedOperator(p)
        wins = dict.fromkeys(envs, 0)
        order = [k for k in _ORDERS[p.participant % len(_ORDERS)] if k in wins]
        for e_i, key in enumerate(order):
            core = trial_core(key)
            for t in range(trials_per_env):
                ep_seed = seed * 100_000 + p.participant * 1000 + e_i * 100 + t
                outcome, _ = fly_layout(core, op, ep_seed, max_time_s)
                wins[key] += outcome == "success"
        out.append(wins)
    return out


def block_rates(
    block: Sequence[Mapping[str, int]], trials_per_env: int
) -> tuple[dict[str, float], dict[str, float]]:
    """Success rate per env and its participant-clustered standard error.

    Args:
        block: Output of :func:`naive_user_block`.
        trials_per_env: Trials per env per participant it was flown with.

    Returns:
        ``(rate, se)``, both env key -> float. With one participant the se is NaN.
    """
    if not block:
        raise InvalidArgumentError("block must hold at least one participant")
    n = len(block)
    rate, se = {}, {}
    for k in block[0]:
        r = [b[k] / trials_per_env for b in block]
        m = sum(r) / n
        rate[k] = m
        se[k] = math.sqrt(sum((x - m) ** 2 for x in r) / (n - 1) / n) if n > 1 else math.nan
    return rate, se


def naive_user_success(
    config: PopulationConfig | None = None,
    n: int = 10,
    seed: int = 0,
    trials_per_env: int = 10,
    max_time_s: float = 60.0,
    envs: Sequence[str] = tuple(ENV_IDS),
) -> dict[str, float]:
    """Success rate per env of a naive population flying user-only (Group A's block).

    Arguments as :func:`naive_user_block`.

    Returns:
        Env key -> success rate.
    """
    block = naive_user_block(config, n, seed, trials_per_env, max_time_s, envs)
    return block_rates(block, trials_per_env)[0]


def score(success: Mapping[str, float]) -> float:
    """Sum of squared deviations of per-env success from :data:`TARGETS`."""
    return float(sum((success[k] - TARGETS[k]) ** 2 for k in success if k in TARGETS))


def _evaluate(args: tuple[PopulationConfig, dict[str, Any]]) -> CalibrationPoint:
    cfg, kwargs = args
    block = naive_user_block(cfg, **kwargs)
    rate, se = block_rates(block, kwargs.get("trials_per_env", 10))
    return CalibrationPoint(cfg, rate, se, score(rate))


def calibrate(
    grid: Mapping[str, Sequence[Any]],
    base: PopulationConfig | None = None,
    workers: int = 1,
    **kwargs: Any,
) -> list[CalibrationPoint]:
    """Grid search over population knobs; best first.

    Every point flies the same seeded participants and episodes (common random
    numbers: a trait's standard-normal or uniform draw is shared, only its
    distribution changes), so differences between points are far less noisy than
    each point's own standard error.

    Args:
        grid: Knob name (a :class:`PopulationConfig` field) -> values to try (floats,
            or ``(low, high)`` tuples for range knobs).
        base: Config the grid modifies (default: the current defaults).
        workers: Processes to evaluate points in (1: in this process).
        **kwargs: Passed to :func:`naive_user_block`.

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
        (
            replace(
                base,
                **{
                    k: tuple(v) if isinstance(v, list) else v
                    for k, v in zip(names, values, strict=True)
                },
            ),
            dict(kwargs),
        )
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


#: Stage 1 of the documented search (docs/operators.md): knob -> values, flown by
#: 12 participants x 10 trials per env (120 trials per env per point).
COARSE_GRID: dict[str, list[Any]] = {
    "aim_sd_range": [(0.3, 1.0), (0.6, 1.6), (1.0, 2.0)],
    "prior_weight_range": [(30.0, 120.0), (60.0, 240.0)],
    "lapse_median": [0.08, 0.16],
    "margin_range": [(0.8, 2.0), (0.4, 1.2)],
}
#: Stage 2: a finer grid around the best coarse point, 24 participants per point.
FINE_GRID: dict[str, list[Any]] = {
    "practice_tau_range": [(150.0, 450.0), (300.0, 900.0)],
    "lapse_median": [0.08, 0.12, 0.16],
}
#: Both stages, in order.
STAGES = {"coarse": (COARSE_GRID, 12), "fine": (FINE_GRID, 24)}
#: Back-compatible name: the first stage.
GRID = COARSE_GRID


def _fmt(d: Mapping[str, float]) -> dict[str, float]:
    return {k: round(v, 3) for k, v in d.items()}


def main(argv: Sequence[str] | None = None) -> None:
    """Rerun one stage of the documented calibration, or check the defaults.

    Prints JSON lines, best first: the stage's knobs, success and standard error per
    env, the overall naive rate and the score.
    """
    import argparse

    ap = argparse.ArgumentParser(prog="python -m sasc.operators.calibration")
    ap.add_argument("--stage", choices=[*STAGES, "check"], default="coarse")
    ap.add_argument("--participants", type=int, default=None, help="default: the stage's")
    ap.add_argument("--trials", type=int, default=10, help="trials per env per participant")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--top", type=int, default=10)
    a = ap.parse_args(argv)
    if a.stage == "check":
        # The defaults alone, on a fresh seed: the calibration's out-of-sample check.
        grid: Mapping[str, Sequence[Any]] = {"lapse_median": [PopulationConfig().lapse_median]}
        n = a.participants or 40
    else:
        grid, n = STAGES[a.stage]
        n = a.participants or n
    if not grid:
        raise SystemExit(f"stage {a.stage!r} has an empty grid")
    pts = calibrate(grid, workers=a.workers, n=n, trials_per_env=a.trials, seed=a.seed)
    for pt in pts[: a.top]:
        knobs = {k: getattr(pt.config, k) for k in grid}
        overall = sum(pt.success.values()) / len(pt.success)
        line = {"knobs": knobs, "success": _fmt(pt.success), "se": _fmt(pt.se)}
        line |= {"overall": round(overall, 3), "score": round(pt.score, 4)}
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()


__all__ = [
    "COARSE_GRID",
    "FINE_GRID",
    "GRID",
    "STAGES",
    "TARGETS",
    "TARGET_NAIVE_ALL",
    "TARGET_USER_ALL",
    "CalibrationPoint",
    "calibrate",
    "block_rates",
    "main",
    "naive_user_block",
    "naive_user_success",
    "score",
]
