"""Counterfactual rescues: an episode flown again exactly, branched, and flown on by
fixed manoeuvres (development seeds only)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sasc.bench import counterfactual as cf
from sasc.bench import safety
from sasc.cli import main
from sasc.errors import InvalidArgumentError


def _cell(world: str, operator: str, column: str, seed: int = 1):
    configs = [] if column == "alone" else [column.split(":", 1)[1]]
    cells = safety.matrix([world], [operator], configs, 1, seed)
    return next(c for c in cells if c.column == column)


def test_recorded_episode_is_the_benchmarks_own_flight():
    cell = _cell("moving", "population", "shared:sasc")
    summary, trace = cf.record_episode(cell, 0)
    flown = safety.run_cell(cell)["episodes"][0]
    assert summary == flown
    assert len(trace) == round(summary["time"] / 0.02)
    assert {s["mode"] for s in trace} <= {"accepted", "blocked", "replaced"}


def test_a_branch_replays_to_the_recorded_state_with_the_obstacles_moved():
    # branch() raises if the replay misses the recorded state; the moving world has
    # circles that must be where they were at the branch too.
    cell = _cell("moving", "population", "shared:sasc")
    _, trace = cf.record_episode(cell, 0)
    b = cf.branch(cell, 0, trace, 5.0)
    assert b["at"] == 5.0 and b["state"] == trace[250]["state"]
    assert set(b["manoeuvres"]) == set(cf.MANOEUVRES)
    for r in b["manoeuvres"].values():
        assert r["outcome"] in (
            "clear",
            "success",
            "crash_ground",
            "crash_obstacle",
            "out_of_bounds",
        )
        assert 0.0 < r["time"] <= cf.HORIZON_S


def test_braking_in_open_sky_stops_the_lander_and_stays_clear():
    cell = _cell("open", "pilot", "alone")
    _, trace = cf.record_episode(cell, 0)
    b = cf.branch(cell, 0, trace, 3.0)
    assert abs(trace[150]["state"][3]) > 1.0  # the pilot was cruising
    brake = b["manoeuvres"]["brake"]
    assert brake["outcome"] == "clear" and brake["speed"] < 0.5


def test_manoeuvre_action_brakes_against_the_drift_and_climbs_upright():
    hover = [10.0, 8.0, 0.0, 2.0, 0.0, 0.0]
    a = cf.manoeuvre_action(cf.MANOEUVRES["brake"], hover, 8.0, 1.0)
    # Moving +x: it tilts to theta > 0 (thrust towards -x); a side command < 0 spins
    # the hull that way (TRUE_B_SIDE < 0), fired in full.
    assert a[1] == -1.0 and a[0] > 0.0
    climb = cf.manoeuvre_action(cf.MANOEUVRES["climb"], [10.0, 8.0, 0.0, 0.0, 0.0, 0.0], 8.0, 1.0)
    assert climb[1] == 0.0 and climb[0] > a[0] and climb.dtype == np.float32


def test_takeover_is_the_last_run_of_steps_not_accepted():
    modes = ["accepted", "replaced", "accepted", "blocked", "replaced"]
    trace = [{"t": 0.02 * k, "mode": m} for k, m in enumerate(modes)]
    assert cf.takeover_time(trace) == pytest.approx(0.06)
    assert cf.takeover_time(trace[:3]) is None
    assert cf.takeover_time([{"t": 0.0, "mode": None}]) is None


def test_bad_branch_arguments_are_named():
    cell = _cell("open", "pilot", "alone")
    _, trace = cf.record_episode(cell, 0)
    for at in (-1.0, 1e6, float("nan")):
        with pytest.raises(InvalidArgumentError, match="at: expected a time"):
            cf.branch(cell, 0, trace, at)
    with pytest.raises(InvalidArgumentError, match="horizon"):
        cf.branch(cell, 0, trace, 1.0, horizon_s=0.0)
    with pytest.raises(InvalidArgumentError, match="episode"):
        cf.counterfactual(cell, -1)


def test_cli_prints_the_tables_and_writes_json(tmp_path, capsys):
    out = tmp_path / "cf.json"
    argv = ["bench", "counterfactual", "--world", "open", "--operator", "pilot"]
    argv += [
        "--config",
        "alone",
        "--seed",
        "1",
        "--at",
        "2.0",
        "--horizon",
        "1.0",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "branch at 2.00 s" in text and "| brake |" in text
    data = json.loads(out.read_text())
    assert data["cell"]["column"] == "alone" and data["branches"][0]["at"] == 2.0
    with pytest.raises(SystemExit):
        main(["bench", "counterfactual", "--world", "nowhere"])
    # The autonomy alone has no unshielded column: said, not a traceback.
    argv = ["bench", "counterfactual", "--world", "open", "--operator", "autonomy"]
    assert main([*argv, "--config", "alone"]) == 2
    assert "no autonomy x alone cell" in capsys.readouterr().err
