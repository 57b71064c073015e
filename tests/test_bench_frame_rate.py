"""The frame-rate bench's statistics (the bench itself runs on the wall clock, not here)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

BENCH = Path(__file__).parents[1] / "benches" / "human_frame_rate.py"


def test_frame_stats_of_a_flight_with_one_late_frame():
    spec = importlib.util.spec_from_file_location("human_frame_rate", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    # Nine frames on time, one 40 ms frame that catches up a second step; 0.2 s of wall.
    s = bench.frame_stats([20.0] * 9 + [40.0], [1] * 9 + [2], 0.2)
    assert (s["frames"], s["steps"], s["median_ms"], s["max_ms"]) == (10, 11, 20.0, 40.0)
    assert s["share_over_budget"] == s["share_late"] == pytest.approx(0.1)
    assert s["share_one_step"] == pytest.approx(0.9)
    assert s["drawn_fps"] == pytest.approx(50.0) and s["drawn_ratio"] == pytest.approx(1.0)
    assert s["sim_over_wall"] == pytest.approx(1.1)  # 11 steps of 20 ms in 0.2 s
