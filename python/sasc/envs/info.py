"""Fixed-shape, numeric step infos (``numeric_info=True``).

The default env info holds ``None``, strings and a variable number of obstacle
rows; recorders that stack infos over steps and episodes
(``minari.DataCollector(record_infos=True)``, Gymnasium's vector ``_add_info``)
need the same keys, shapes and numeric dtypes at every step. This mode keeps
every key's meaning and changes only its encoding:

============================  ============================================
key                           numeric encoding
============================  ============================================
``outcome_code``              int64: 0 flying, 1..4 = ``OUTCOMES[code]``
``time``, ``clearance``       float64 (``clearance`` inf without obstacles)
``finish_x``                  float64
``obstacles``                 float64 (K, 5), NaN rows past the present ones
``nearest_obstacle``          float64 (5,), NaN when there is none
``leg_contacts``              int8 (2,): 1 touching
``engine``                    float64 (2,)
``ground_y``, ``bounds``      float64, (4,) for ``bounds``
============================  ============================================

K = :func:`max_obstacles` of the layout. ``outcome`` (str), ``layout`` (str)
and ``safety_context`` (a dict of the same numbers) are left out.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sasc.envs.layout import Layout

#: How an env episode ends (its ``info["outcome"]``); the study adds ``timeout`` and
#: ``aborted`` (``sasc.study.outcomes``).
ENV_OUTCOMES: tuple[str, ...] = ("success", "crash_ground", "crash_obstacle", "out_of_bounds")
#: ``info["outcome"]`` by ``outcome_code``: 0 is None (flying).
OUTCOMES: tuple[str | None, ...] = (None, *ENV_OUTCOMES)

#: Keys of a numeric info (every step and reset).
NUMERIC_INFO_KEYS = (
    "outcome_code",
    "time",
    "clearance",
    "finish_x",
    "obstacles",
    "nearest_obstacle",
    "leg_contacts",
    "engine",
    "ground_y",
    "bounds",
)


def max_obstacles(layout: Layout) -> int:
    """Most obstacles present at once: the static ones plus one from the spawner."""
    return len(layout.obstacles) + (1 if layout.spawner is not None else 0)


def pad_obstacles(obstacles: Any, k: int) -> np.ndarray:
    """``obstacles`` (n, 5) as (k, 5) float64, NaN rows past the n present ones."""
    rows = np.asarray(obstacles, dtype=np.float64).reshape(-1, 5)
    if len(rows) > k:
        raise ValueError(f"obstacles: expected at most {k} rows, got {len(rows)}")
    out = np.full((k, 5), np.nan)
    out[: len(rows)] = rows
    return out


def numeric_info(info: dict[str, Any], k: int) -> dict[str, Any]:
    """The fixed-shape numeric form of a sasc env ``info`` (see the module docstring)."""
    nearest = info.get("nearest_obstacle")
    context = info["safety_context"]
    return {
        "outcome_code": OUTCOMES.index(info["outcome"]),
        "time": float(info["time"]),
        "clearance": float(info["clearance"]),
        "finish_x": float(info["finish_x"]),
        "obstacles": pad_obstacles(info["obstacles"], k),
        "nearest_obstacle": np.full(5, np.nan)
        if nearest is None
        else np.asarray(nearest, dtype=np.float64).copy(),
        "leg_contacts": np.asarray(info["leg_contacts"], dtype=np.int8),
        "engine": np.asarray(info["engine"], dtype=np.float64).copy(),
        "ground_y": float(context["ground_y"]),
        "bounds": np.asarray(context["bounds"], dtype=np.float64).copy(),
    }
