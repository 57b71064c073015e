"""Benchmarks of sasc run from the command line: ``sasc bench safety`` (docs/benchmark.md)."""

from __future__ import annotations

from sasc.bench.episode import attribute, fly_episode
from sasc.bench.matrix import CONFIGS, OPERATORS, WORLDS
from sasc.bench.safety import matrix, run_bench, run_cell

__all__ = [
    "CONFIGS",
    "OPERATORS",
    "WORLDS",
    "attribute",
    "fly_episode",
    "matrix",
    "run_bench",
    "run_cell",
]
