"""``python -m sasc.operators.calibration``: run (or resume) a fit, or ``--check`` a
config, on development draws (docs/operators.md)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sasc.envs import ENV_IDS
from sasc.errors import InvalidArgumentError, LayoutError
from sasc.operators.calibration.evaluator import Evaluator
from sasc.operators.calibration.figures import format_figures, objective, residuals
from sasc.operators.calibration.knobs import ALL_KNOBS, knobs_arg
from sasc.operators.calibration.optimise import calibrate
from sasc.operators.population import PopulationConfig, population_arg
from sasc.operators.trial_env import trial_core
from sasc.seeds import DEVELOPMENT_SEEDS, require_development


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


__all__ = [
    "env_config_arg",
    "layout_arg",
    "main",
]
