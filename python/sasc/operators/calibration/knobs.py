"""The fitted parameters: which :class:`PopulationConfig` fields a fit moves, within
which bounds, and the config at a point of the search."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.operators.population import PopulationConfig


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


__all__ = [
    "ALL_KNOBS",
    "KNOBS",
    "Knob",
    "config_at",
    "knobs_arg",
]
