"""The optimiser: bounded Nelder-Mead over the knobs, with common random numbers (every
evaluation flies the same draws)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.operators.calibration.evaluator import Evaluator
from sasc.operators.calibration.figures import objective
from sasc.operators.calibration.knobs import KNOBS, Knob, _clip_x, config_at
from sasc.operators.population import PopulationConfig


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


__all__ = [
    "calibrate",
]
