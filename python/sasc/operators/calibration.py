"""Calibrating the population distribution against the paper's user-only figures.

Only the *naive user-only* arm is fitted: Group A ("user-only first") flew each env
under user-only control before any shared control. The targets are the paper's
Table 2 *first* success per env (67 / 35 / 0 %) and Table 1's user-only path length,
trial time, final speed and final heading per env, read from
:mod:`sasc.analysis.paper`. The shared arm, the second block and the training effect
are predictions of the model, never fitted; only development seeds are flown
(:func:`sasc.seeds.require_development`).

The objective is an *expected value over population draws*: every evaluation flies
the same development draws (seeds) of ``n`` participants through Group A's block, and
averages each draw's figures. Draws share their random numbers between evaluations
(common random numbers: a trait's standard-normal or uniform draw is fixed, only its
distribution's parameters move), so a derivative-free optimiser
(:func:`scipy.optimize.minimize`, Nelder-Mead with bounds) can follow differences far
smaller than one evaluation's standard error. Each draw's flights are cached on disk,
so a rerun resumes; draws are independent tasks for the local or Ray executor.

``python -m sasc.operators.calibration --out DIR`` (docs/operators.md).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from sasc.analysis.paper import paper_table1, paper_table2
from sasc.analysis.tables import TABLE1_METRICS
from sasc.envs import ENV_IDS
from sasc.errors import InvalidArgumentError, LayoutError
from sasc.operators.episode import fly_layout
from sasc.operators.population import PopulationConfig, make_population, population_arg
from sasc.operators.simulated import OperatorParams, SimulatedOperator
from sasc.operators.trial_env import trial_core
from sasc.seeds import DEVELOPMENT_SEEDS, require_development

_T = TypeVar("_T")


def _paper(value: _T | None, what: str) -> _T:
    """A paper figure the calibration needs (sasc/analysis/paper_results.json has them)."""
    if value is None:
        raise KeyError(f"paper_results.json lacks {what}")
    return value


#: Paper Table 2, "user-only first": success rate per env of naive operators.
TARGETS = {e: _paper(paper_table2(e), f"Table 2 {e}")["first"] for e in ENV_IDS}
#: Paper Table 1, user-only: (mean, sd) per metric per env.
TABLE1_TARGETS = {
    m: {e: _paper(paper_table1(m, e, "user"), f"Table 1 {m} {e}") for e in ENV_IDS}
    for m in TABLE1_METRICS
}
#: Scale of a success residual in the objective: the 5-point target tolerance (#10).
SUCCESS_SCALE = 0.05

# The 6 orders of the 3 envs, cycled over participants (counterbalancing).
_ORDERS = list(itertools.permutations(ENV_IDS))


@dataclass(frozen=True)
class Knob:
    """One fitted parameter of :class:`PopulationConfig`.

    Attributes:
        field: The config field.
        low, high: Search bounds of the fitted value.
        half_width: For a ``(low, high)`` range field, the fitted value is the range's
            centre and the range is ``centre -+ half_width`` (clipped at 0); None for a
            scalar field.
    """

    field: str
    low: float
    high: float
    half_width: float | None = None

    def get(self, cfg: PopulationConfig) -> float:
        v = getattr(cfg, self.field)
        return float(v) if self.half_width is None else 0.5 * (v[0] + v[1])

    def set(self, cfg: PopulationConfig, value: float) -> PopulationConfig:
        change: dict[str, Any]  # one PopulationConfig field: a float or a (lo, hi) range
        if self.half_width is None:
            change = {self.field: float(value)}
        else:
            lo = max(0.0, value - self.half_width)
            change = {self.field: (lo, max(lo, value + self.half_width))}
        return replace(cfg, **change)


#: The fitted parameters: what makes naive people fail (lapses, aiming through a gap,
#: over-controlling their height while threading it), how fast and how high they fly
#: (cruise speed, height), how long they hesitate at the start and how they race to the
#: line (dash).
KNOBS: tuple[Knob, ...] = (
    Knob("lapse_median", 0.03, 0.4),
    Knob("aim_sd_range", 0.5, 3.0, 0.5),
    Knob("speed_median", 0.8, 3.5),
    Knob("dash_dist_range", 0.0, 20.0, 8.0),
    Knob("dash_tilt_range", 20.0, 80.0, 20.0),
    Knob("height_range", 2.0, 9.0, 2.5),
    Knob("hesitate_range", 0.0, 10.0, 2.0),
    Knob("tight_gain_median", 0.0, 12.0),
)
#: Every knob ``--knobs`` may name: the default fit's, the drifting height
#: misjudgement (``height_drift_range``), how often a pilot waits for a moving obstacle
#: (``wait_prob_range``), the clearance it wants from obstacles (``margin_range``) and
#: how much of its speed it keeps while it dodges one (``dodge_speed_range``) and how
#: strongly its flaws go together (``flaw_correlation``) (the calibrated population's
#: fits: docs/operators.md).
ALL_KNOBS: dict[str, Knob] = {
    k.field: k
    for k in (
        *KNOBS,
        Knob("height_drift_range", 0.0, 1.5, 0.25),
        Knob("wait_prob_range", 0.0, 0.8, 0.2),
        Knob("margin_range", 0.2, 2.0, 0.4),
        Knob("dodge_speed_range", 0.2, 0.8, 0.2),
        Knob("flaw_correlation", 0.0, 0.95),
    )
}


def knobs_arg(names: Sequence[str] | None) -> tuple[Knob, ...]:
    """The knobs named (all of :data:`KNOBS` when None or empty), in that order."""
    if not names:
        return KNOBS
    unknown = [n for n in names if n not in ALL_KNOBS]
    if unknown or len(set(names)) != len(names):
        raise InvalidArgumentError(
            f"knobs must be distinct names among {sorted(ALL_KNOBS)}, got {list(names)}"
        )
    return tuple(ALL_KNOBS[n] for n in names)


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


def draw_figures(draw: Sequence[Mapping[str, Mapping[str, Any]]], trials_per_env: int) -> dict:
    """One draw's calibration figures: success per env and Table 1 means per env.

    Returns:
        ``{"success": {env: rate}, "table1": {metric: {env: mean or None}}}`` (None:
        no successful trial in that env).
    """
    block = [{k: c["wins"] for k, c in p.items()} for p in draw]
    success = block_rates(block, trials_per_env)[0]
    table1: dict[str, dict[str, float | None]] = {}
    for j, m in enumerate(TABLE1_METRICS):
        table1[m] = {}
        for e in ENV_IDS:
            vals = [row[j] for p in draw for row in p[e]["table1"]]
            table1[m][e] = float(np.mean(vals)) if vals else None
    return {"success": success, "table1": table1}


def _mean_se(values: Sequence[float | None]) -> tuple[float | None, float | None]:
    v = [x for x in values if x is not None]
    if not v:
        return None, None
    se = float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else None
    return float(np.mean(v)), se


def expected_figures(per_draw: Sequence[dict]) -> dict:
    """Mean over draws of each figure and its standard error (sd over draws / sqrt(k)).

    Returns:
        ``{"success": {env: (mean, se)}, "table1": {metric: {env: (mean, se)}}}``;
        a Table 1 figure is averaged over the draws where it is defined.
    """
    return {
        "success": {e: _mean_se([d["success"][e] for d in per_draw]) for e in ENV_IDS},
        "table1": {
            m: {e: _mean_se([d["table1"][m][e] for d in per_draw]) for e in ENV_IDS}
            for m in TABLE1_METRICS
        },
    }


def residuals(expected: dict) -> dict[str, float]:
    """Standardised deviations from the paper: success in units of
    :data:`SUCCESS_SCALE`, Table 1 in units of the paper's sd.

    Table 1 counts only in envs where the paper's first block had successful trials
    (its passage user-only row comes from the second block, which is never fitted),
    and only where ours is defined.
    """
    out = {}
    for e, (m, _) in expected["success"].items():
        out[f"success/{e}"] = (m - TARGETS[e]) / SUCCESS_SCALE
    for metric, per_env in expected["table1"].items():
        for e, (m, _) in per_env.items():
            if m is not None and TARGETS[e] > 0:
                mean, sd = TABLE1_TARGETS[metric][e]
                out[f"{metric}/{e}"] = (m - mean) / sd
    return out


def objective(expected: dict) -> float:
    """Sum of squared :func:`residuals` (the calibration minimises it)."""
    return float(sum(r * r for r in residuals(expected).values()))


def _draw_task(
    cfg: dict,
    seed: int,
    n: int,
    trials: int,
    max_time_s: float,
    env_config: dict | None,
    layout: dict | None,
) -> list:
    config = PopulationConfig.from_dict(cfg)
    return fly_draw(config, n, seed, trials, max_time_s, env_config, layout)


class Evaluator:
    """Evaluates population configs over fixed development draws, caching each draw.

    Args:
        cache_dir: Directory of cached draws (``<sha1>.json``; created).
        seeds: Development population seeds, one draw each.
        n: Participants per draw.
        trials_per_env: Trials per env per participant.
        max_time_s: Trial time limit (s).
        executor: An open :class:`sasc.study.executors.Executor` (None: in-process).
        env_config: The world's physics/reward config (as :func:`fly_block`; part of
            every cache key, so draws of two worlds never mix).
        layout: Layout fields over every preset's (as :func:`fly_block`; in the cache
            keys too).
    """

    def __init__(
        self,
        cache_dir: str | os.PathLike,
        seeds: Sequence[int],
        n: int,
        trials_per_env: int,
        max_time_s: float = 60.0,
        executor: Any = None,
        env_config: Mapping[str, Any] | None = None,
        layout: Mapping[str, Any] | None = None,
    ) -> None:
        if not seeds:
            raise InvalidArgumentError("seeds must name at least one development seed")
        self.seeds = [require_development(s, "seeds") for s in seeds]
        if n < 1 or trials_per_env < 1:
            raise InvalidArgumentError("n and trials_per_env must be >= 1")
        self.n, self.trials, self.max_time_s = int(n), int(trials_per_env), float(max_time_s)
        self.cache = Path(cache_dir)
        self.cache.mkdir(parents=True, exist_ok=True)
        self.executor = executor
        self.env_config = dict(env_config) if env_config else None
        self.layout = dict(layout) if layout else None
        self.n_flown = 0  # draws flown (not read from the cache) by this evaluator

    def _path(self, cfg: dict, seed: int) -> Path:
        parts: list[Any] = [cfg, seed, self.n, self.trials, self.max_time_s]
        if self.env_config:  # the default world keeps the keys of caches made before
            parts.append(self.env_config)
        if self.layout:
            parts.append({"layout": self.layout})
        key = json.dumps(parts, sort_keys=True)
        return self.cache / f"{hashlib.sha1(key.encode()).hexdigest()}.json"

    def draws(self, config: PopulationConfig) -> list[list]:
        """Every seed's :func:`fly_draw` for ``config`` (from the cache where stored)."""
        from sasc.study.storage import atomic_write_bytes  # noqa: PLC0415

        cfg = config.key_dict()
        out: dict[int, list] = {}
        todo = []
        for s in self.seeds:
            path = self._path(cfg, s)
            if path.exists():
                out[s] = json.loads(path.read_text())
            else:
                todo.append(s)
        world = (self.env_config, self.layout)
        args = [(cfg, s, self.n, self.trials, self.max_time_s, *world) for s in todo]
        if self.executor is None:
            results = [(a[1], _draw_task(*a)) for a in args]
        else:
            for a in args:
                self.executor.submit(a[1], _draw_task, *a)
            results = [self.executor.next_done() for _ in args]
        for s, draw in results:
            atomic_write_bytes(self._path(cfg, s), json.dumps(draw).encode())
            out[s] = draw
            self.n_flown += 1
        return [out[s] for s in self.seeds]

    def expected(self, config: PopulationConfig) -> dict:
        """:func:`expected_figures` of ``config`` over the evaluator's draws."""
        return expected_figures([draw_figures(d, self.trials) for d in self.draws(config)])


def _clip_x(x: np.ndarray, knobs: Sequence[Knob]) -> np.ndarray:
    return np.array([min(max(v, k.low), k.high) for v, k in zip(x, knobs, strict=True)])


def config_at(
    x: Sequence[float] | np.ndarray, base: PopulationConfig, knobs: Sequence[Knob] = KNOBS
) -> PopulationConfig:
    """``base`` with each knob set to the matching value of ``x`` (clipped to bounds)."""
    cfg = base
    for k, v in zip(knobs, _clip_x(np.asarray(x, dtype=float), knobs), strict=True):
        cfg = k.set(cfg, float(round(v, 6)))  # rounded: stable cache keys
    return cfg


def calibrate(
    evaluator: Evaluator,
    base: PopulationConfig | None = None,
    knobs: Sequence[Knob] = KNOBS,
    max_evals: int = 40,
    progress: bool = True,
) -> dict:
    """Minimise :func:`objective` over ``knobs`` with bounded Nelder-Mead.

    The first simplex steps 25% of each knob's range from the ``base`` point. Every
    evaluation flies (or reads from the cache) all the evaluator's draws.

    Returns:
        ``{"x": {field: value}, "config": dict, "objective", "expected", "history":
        [{"x", "objective"}], "n_evals"}`` of the best point.
    """
    from scipy.optimize import minimize  # noqa: PLC0415
    from tqdm.auto import tqdm  # noqa: PLC0415

    base = base or PopulationConfig()
    if max_evals < 1:
        raise InvalidArgumentError(f"max_evals must be >= 1, got {max_evals}")
    x0 = np.array([k.get(base) for k in knobs])
    span = np.array([k.high - k.low for k in knobs])
    simplex = [x0] + [
        _clip_x(
            x0 + np.eye(len(knobs))[i] * 0.25 * span * (1 if x0[i] < knobs[i].high else -1), knobs
        )
        for i in range(len(knobs))
    ]
    history: list[dict] = []
    bar = tqdm(total=max_evals, unit="eval", desc="calibration", disable=not progress)

    def f(x: np.ndarray) -> float:
        cfg = config_at(x, base, knobs)
        value = objective(evaluator.expected(cfg))
        history.append({"x": [k.get(cfg) for k in knobs], "objective": value})
        best = min(h["objective"] for h in history)
        bar.update(1)
        bar.set_postfix(objective=f"{value:.2f}", best=f"{best:.2f}")
        return value

    bounds = [(k.low, k.high) for k in knobs]
    try:
        minimize(
            f,
            x0,
            method="Nelder-Mead",
            bounds=bounds,
            options={
                "maxfev": max_evals,
                "initial_simplex": np.array(simplex),
                "xatol": 1e-3,
                "fatol": 1e-3,
            },  # fmt: skip
        )
    finally:
        bar.close()
    best = min(history, key=lambda h: h["objective"])
    cfg = config_at(best["x"], base, knobs)
    return {
        "x": {k.field: v for k, v in zip(knobs, best["x"], strict=True)},
        "config": cfg.to_dict(),
        "objective": best["objective"],
        "expected": evaluator.expected(cfg),
        "history": history,
        "n_evals": len(history),
    }


def format_figures(expected: dict) -> str:
    """Markdown table: ours (mean ± SE over draws) beside the paper, per env."""

    def cell(ms: tuple, scale: float = 1.0) -> str:
        m, se = ms
        if m is None:
            return "n/a"
        return f"{scale * m:.1f}" + ("" if se is None else f" ± {scale * se:.1f}")

    rows = ["| figure | " + " | ".join(ENV_IDS) + " |", "|---|" + "---|" * len(ENV_IDS)]
    ours = [cell(expected["success"][e], 100) for e in ENV_IDS]
    rows.append("| user-only first success (%), ours | " + " | ".join(ours) + " |")
    rows.append("| paper | " + " | ".join(f"{100 * TARGETS[e]:.0f}" for e in ENV_IDS) + " |")
    for m, name in TABLE1_METRICS.items():
        ours = [cell(expected["table1"][m][e]) for e in ENV_IDS]
        rows.append(f"| {name}, ours | " + " | ".join(ours) + " |")
        paper = [f"{TABLE1_TARGETS[m][e][0]:.1f} ± {TABLE1_TARGETS[m][e][1]:.1f}" for e in ENV_IDS]
        rows.append("| paper (mean ± sd) | " + " | ".join(paper) + " |")
    return "\n".join(rows)


def _json_object(text: str, flag: str) -> dict[str, Any]:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise InvalidArgumentError(f"{flag}: not JSON ({e})") from e
    if not isinstance(value, dict):
        raise InvalidArgumentError(f"{flag}: expected a JSON object, got {value!r}")
    return value


def env_config_arg(text: str) -> dict[str, Any]:
    """``--env-config``: a JSON object, checked by building a core with it (so a bad
    field is named before any draw is flown)."""
    value = _json_object(text, "--env-config")
    try:
        trial_core(next(iter(ENV_IDS)), value)
    except InvalidArgumentError as e:
        raise InvalidArgumentError(f"--env-config: {e}") from e
    return value


def layout_arg(text: str) -> dict[str, Any]:
    """``--layout``: layout fields laid over every preset's, checked by building each
    env's core with them."""
    value = _json_object(text, "--layout")
    for key in ENV_IDS:
        try:
            trial_core(key, None, value)
        except (InvalidArgumentError, LayoutError) as e:
            raise InvalidArgumentError(f"--layout (over the {key} preset): {e}") from e
    return value


def main(argv: Sequence[str] | None = None) -> int:
    """Run (or resume) the calibration, or ``--check`` the defaults; writes DIR/result.json."""
    import argparse

    from sasc.errors import SascError  # noqa: PLC0415
    from sasc.study.executors import make_executor  # noqa: PLC0415
    from sasc.study.storage import atomic_write_bytes  # noqa: PLC0415

    ap = argparse.ArgumentParser(prog="python -m sasc.operators.calibration")
    ap.add_argument("--out", required=True, help="directory: cache/ of draws, result.json")
    ap.add_argument(
        "--draws",
        type=int,
        default=4,
        help=f"population draws: dev seeds 0.. (1 to {len(DEVELOPMENT_SEEDS)})",
    )
    ap.add_argument("--seeds", type=int, nargs="+", help="development seeds (overrides --draws)")
    ap.add_argument("--participants", type=int, default=10, help="per draw (paper group A: 10)")
    ap.add_argument("--trials", type=int, default=10, help="trials per env per participant")
    # None, not 40, so that --check can tell an explicit --max-evals (which it would ignore).
    ap.add_argument("--max-evals", type=int, default=None, help="fit evaluations (default: 40)")
    ap.add_argument(
        "--check",
        action="store_true",
        help="evaluate the base config only (no --knobs/--max-evals)",
    )
    ap.add_argument(
        "--knobs",
        nargs="+",
        default=None,
        help=f"the knobs to fit (default: all of KNOBS); any of {', '.join(ALL_KNOBS)}",
    )
    ap.add_argument(
        "--population",
        default=None,
        help="base config (start of the fit, or what --check evaluates): a name of "
        "POPULATIONS, a JSON object of PopulationConfig fields or a path to one; missing "
        "fields keep their defaults",
    )
    ap.add_argument(
        "--env-config",
        default=None,
        help="the world's physics/reward config as JSON, as sasc.envs.LanderEnv's config "
        '(e.g. \'{"physics": {"initial_random": 0}}\': no initial push); default: '
        "the presets' own",
    )
    ap.add_argument(
        "--layout",
        default=None,
        help="layout fields as JSON laid over every preset's (docs/layouts.md), e.g. "
        "'{\"finish_x\": 32}' for a 2 m shorter crossing; default: the presets",
    )
    ap.add_argument("--executor", choices=("local", "ray"), default="local")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--address", default=None, help="Ray cluster address")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    # Every argument is checked here, before an executor starts or a draw is flown, and
    # a bad one is a usage error naming it rather than a traceback from deep inside.
    try:
        if a.check and (a.knobs is not None or a.max_evals is not None):
            raise InvalidArgumentError(
                "--check evaluates the base config only; --knobs and --max-evals are for a fit"
            )
        max_evals = 40 if a.max_evals is None else a.max_evals
        if max_evals < 1:
            raise InvalidArgumentError(f"--max-evals must be >= 1, got {max_evals}")
        if a.seeds:
            seeds = [require_development(s, "--seeds") for s in a.seeds]
        elif 1 <= a.draws <= len(DEVELOPMENT_SEEDS):
            seeds = list(DEVELOPMENT_SEEDS[: a.draws])
        else:  # a slice would silently clip it (20 -> 10 draws, -2 -> 8)
            raise InvalidArgumentError(
                f"--draws must be between 1 and {len(DEVELOPMENT_SEEDS)} (the development "
                f"seeds), got {a.draws}; use --seeds to name seeds"
            )
        for name, value in (("--participants", a.participants), ("--trials", a.trials)):
            if value < 1:
                raise InvalidArgumentError(f"{name} must be >= 1, got {value}")
        if a.workers is not None and a.workers < 1:
            raise InvalidArgumentError(f"--workers must be >= 1, got {a.workers}")
        if a.env_config is not None:
            a.env_config = env_config_arg(a.env_config)
        if a.layout is not None:
            a.layout = layout_arg(a.layout)
        knobs = knobs_arg(a.knobs)
        base = PopulationConfig() if a.population is None else population_arg(a.population)
        out = Path(a.out)
        ev = Evaluator(
            out / "cache", seeds, a.participants, a.trials, env_config=a.env_config, layout=a.layout
        )
        executor = make_executor(a.executor, a.workers, a.address)  # last: it may start workers
    except (ValueError, SascError) as e:
        ap.error(str(e))
    with executor as ex:
        ev.executor = ex
        if a.check:
            exp = ev.expected(base)
            result: dict[str, Any] = {"config": base.to_dict(), "expected": exp}
            result["objective"] = objective(exp)
        else:
            result = calibrate(ev, base, knobs, max_evals, progress=not a.no_progress)
    result["settings"] = {"seeds": seeds, "participants": a.participants, "trials": a.trials}
    result["settings"]["env_config"] = a.env_config
    result["settings"]["layout"] = a.layout
    if not a.check:  # a check fits no knobs
        result["settings"]["knobs"] = [k.field for k in knobs]
    result["residuals"] = residuals(result["expected"])
    name = "check.json" if a.check else "result.json"
    atomic_write_bytes(out / name, json.dumps(result, indent=1).encode())
    print(f"objective {result['objective']:.3f}; {out / name}")
    if not a.check:
        print("fitted: " + json.dumps({k: round(v, 4) for k, v in result["x"].items()}))
    print(format_figures(result["expected"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = [
    "ALL_KNOBS",
    "KNOBS",
    "SUCCESS_SCALE",
    "TABLE1_TARGETS",
    "TARGETS",
    "Evaluator",
    "Knob",
    "block_rates",
    "calibrate",
    "config_at",
    "draw_figures",
    "expected_figures",
    "env_config_arg",
    "fly_block",
    "fly_draw",
    "knobs_arg",
    "layout_arg",
    "main",
    "naive_user_block",
    "objective",
    "population_arg",
    "residuals",
]
