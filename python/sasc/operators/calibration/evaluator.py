"""Evaluating population configs over fixed development draws, each draw cached on disk
(so a rerun resumes) and flown as an independent task (local or Ray executor)."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sasc.errors import InvalidArgumentError
from sasc.operators.calibration.block import fly_draw
from sasc.operators.calibration.figures import draw_figures, expected_figures
from sasc.operators.population import PopulationConfig
from sasc.seeds import require_development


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


__all__ = [
    "Evaluator",
]
