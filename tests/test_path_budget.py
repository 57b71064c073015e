"""The path-length budget: phases of a trajectory, flaws switched off, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from sasc.errors import InvalidArgumentError
from sasc.operators.path_budget import DASH_ONSET_SPEED, EARLY_S, main, path_budget, trial_budget


def test_trial_budget_splits_the_excess_by_phase_and_sums_to_path_minus_progress():
    # 0-3 s: 1 m back and 1 m forth along x while climbing 1 m; then a cruise that bobs
    # 0.5 m up and down over 4 m; then a fast, straight dash of 10 m.
    t = np.arange(0.0, 20.0, 0.02)
    x = np.where(t <= 1.5, -t / 1.5, -1.0 + (t - 1.5) / 1.5)
    y = np.minimum(t / EARLY_S, 1.0)
    cruise = (t > EARLY_S) & (t <= 10.0)
    x = np.where(cruise, (t - EARLY_S) * 4.0 / 7.0, x)
    y = np.where(cruise, 1.0 + 0.5 * np.abs(np.sin(np.pi * (t - EARLY_S) / 3.5)), y)
    dash = t > 10.0
    x = np.where(dash, 4.0 + (t - 10.0), x)
    y = np.where(dash, 1.0, y)
    vx = np.gradient(x, t)
    vx[dash] = DASH_ONSET_SPEED + 1.0  # the dash begins where the speed first passes it
    states = np.zeros((len(t), 6))
    states[:, 0], states[:, 1], states[:, 3] = x, y, vx
    b = trial_budget(states, t)
    assert b["progress"] == pytest.approx(x[-1] - x[0])
    parts = b["excess/start"] + b["excess/cruise"] + b["excess/dash"]
    assert parts == pytest.approx(b["path"] - b["progress"])
    assert b["excess/start"] > 2.0  # 2 m flown to stay put, plus the climb
    assert b["excess/cruise"] > 0.3  # the bobbing
    assert b["excess/dash"] == pytest.approx(0.0, abs=0.1)
    assert b["vertical"] == pytest.approx(3.0, abs=0.05)  # the 1 m climb, 2 bobs of 0.5 m
    assert b["slow"] == pytest.approx(0.5, abs=0.01)  # start and cruise, 10 of 20 s
    assert b["vertical/start"] == pytest.approx(1.0, abs=0.05)  # the climb
    assert b["vertical/cruise"] == pytest.approx(2.0, abs=0.05)
    assert b["vertical/dash"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.slow
def test_switching_flaws_off_shortens_the_open_path_and_refuses_bad_input():
    # Development seed 20, 3 participants: with no lapses, noise, bang-bang, drift or
    # hesitation the same pilots fly shorter paths in the open world.
    flawed = path_budget("open", [20], n=3)
    off = ("lapse_rate", "motor_noise", "bang_bang", "height_drift", "hesitate_s")
    calm = path_budget("open", [20], n=3, without=off)
    assert flawed["successes"] > 0 and calm["successes"] >= flawed["successes"]
    assert calm["path"] < flawed["path"], (calm, flawed)
    with pytest.raises(InvalidArgumentError, match="unknown flaws"):
        path_budget("open", [20], without=["courage"])
    with pytest.raises(InvalidArgumentError, match="env must be one of"):
        path_budget("moon", [20])
    with pytest.raises(ValueError, match="reporting seed"):
        path_budget("open", [101])


def test_path_budget_command_prints_one_row_per_flight_set(capsys):
    assert main(["--seeds", "21", "--participants", "1", "--without", "lapse_rate"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("| flights | successes | path")
    assert [r.split(" | ")[0] for r in out[2:]] == ["| all flaws", "| without lapse_rate"]


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (["--without", "lapse_rate", "courage"], "--without: unknown flaws ['courage']"),
        (["--participants", "0"], "--participants must be >= 1, got 0"),
        (["--population", "nosuch"], "--population: cannot read 'nosuch'"),
        (["--seeds", "20", "101"], "--seeds=101 is a reporting seed"),
    ],
)
def test_path_budget_command_refuses_bad_arguments_before_any_row_flies(
    capsys, monkeypatch, bad, message
):
    # --without used to be refused only after the "all flaws" row had flown.
    def no_flight(*args, **kwargs):
        raise AssertionError("flew before the arguments were checked")

    monkeypatch.setattr("sasc.operators.path_budget.fly_block", no_flight)
    with pytest.raises(SystemExit) as e:
        main(bad)
    assert e.value.code == 2
    captured = capsys.readouterr()
    assert "usage:" in captured.err and message in captured.err, captured.err
    assert captured.out == ""  # not even the table's header
