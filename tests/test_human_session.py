"""A person's session, driven by scripted input without a display: the protocol's
trials in the group's order, every trial stored in the study's run-directory format,
abort (Escape, Ctrl-C, window close) stored as aborted and resumable."""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pygame
import pytest
from sasc.analysis.report import write_report
from sasc.errors import InvalidArgumentError
from sasc.human.clock import SimulatedClock
from sasc.human.events import ABORT_INTERRUPT, InterruptFlag, ScriptedEvents
from sasc.human.flight import TrialIO
from sasc.human.screens import Screen
from sasc.human.session import events_path, human_study_config, run_session
from sasc.operators.human import ABORT_KEY, ABORT_WINDOW, HumanOperator
from sasc.study.outcomes import ABORTED, analysed_rows
from sasc.study.protocol import build_protocol
from sasc.study.runner import TrialFunctionError, run_study
from sasc.study.storage import TRAJECTORY_KEYS, load_trajectory, load_trials

KEY = pygame.KEYDOWN
# 2 participants x 1 env x 2 paradigms x 1 trial; 1.5 s trials keep the test fast.
CONFIG = human_study_config(2, 1, ("passage",), seed=0, max_time_s=1.5)
CONFIG_OPEN = human_study_config(2, 1, ("open",), seed=0, max_time_s=0.5)


def key(k):
    return pygame.event.Event(KEY, key=k)


def script_with(flight_events=None):
    """Press a key on every waiting screen; hold Up from the first flight frame."""
    flight_events = flight_events or {}

    def script(phase, n):
        if phase in ("ready", "result", "break") and n >= 1:  # pressed until it takes
            return [key(pygame.K_SPACE)]
        if phase == "flight":
            return ([key(pygame.K_UP)] if n == 0 else []) + flight_events.get(n, [])
        return []

    return script


def make_io(script):
    pygame.init()
    return TrialIO(
        Screen("test"), ScriptedEvents(script), SimulatedClock(), InterruptFlag(), HumanOperator()
    )


def test_two_trial_session_stores_the_protocol_in_the_study_format(tmp_path):
    io = make_io(script_with())
    r = run_session(tmp_path, CONFIG, 0, io)
    plan = build_protocol(2, 1, ("passage",), 0).participants[0]
    assert (r.n_run, r.n_before, r.stopped, r.next_trial) == (2, 0, None, None)
    assert io.events.phases == ["ready", "countdown", "flight", "result", "break"] + [
        "ready",
        "countdown",
        "flight",
        "result",
    ]
    rows = load_trials(tmp_path)
    # The group decides the order: A flies user-only first, B shared first.
    assert [row["paradigm"] for row in rows] == list(plan.paradigm_order)
    assert [row["seed"] for row in rows] == [t.seed for t in plan.trials]
    for row in rows:
        traj = load_trajectory(tmp_path, row["trial_id"])
        assert set(TRAJECTORY_KEYS) <= set(traj)
        assert traj["states"].shape == (row["n_steps"] + 1, 6)
        log = json.loads(events_path(tmp_path, row["trial_id"]).read_text())
        assert log["participant_id"] == "P00" and log["device"] == {"kind": "keyboard"}
        assert len(log["frame_times_ms"]) == row["n_steps"]
        assert {"ready_shown", "flight_start", "flight_end"} <= set(log["wall_clock"])
        assert log["software"]["sasc"] and log["software"]["sdl"]
        up = [e for e in log["events"] if e.get("key_name") == "up"]
        assert up and up[0]["t"] == 0.0 and up[0]["phase"] == "flight"
    shared = next(row for row in rows if row["paradigm"] == "shared")
    assert shared["frac_accepted"] < 1.0  # full throttle up: the partner intervenes
    assert (tmp_path / "operators" / "p00.json").exists()
    assert "Trials stored: 2 of 4" in write_report(tmp_path).read_text()


def test_closing_the_window_in_flight_aborts_and_stores_the_trial(tmp_path):
    events = {3: [pygame.event.Event(pygame.QUIT)]}
    r = run_session(tmp_path, CONFIG, 1, make_io(script_with(events)))
    assert r.stopped == ABORT_WINDOW
    (row,) = load_trials(tmp_path)
    assert (row["outcome"], row["n_steps"]) == (ABORTED, 3)


def test_abort_is_stored_and_the_session_resumes_at_the_next_trial(tmp_path):
    reason = ABORT_KEY
    r = run_session(tmp_path, CONFIG, 1, make_io(script_with({10: [key(pygame.K_ESCAPE)]})))
    assert r.n_run == 1 and r.stopped == reason
    (row,) = load_trials(tmp_path)
    assert (row["outcome"], row["success"], row["n_steps"]) == (ABORTED, 0, 10)
    assert json.loads(events_path(tmp_path, row["trial_id"]).read_text())["abort_reason"] == reason
    assert r.next_trial != row["trial_id"]

    again = run_session(tmp_path, CONFIG, 1, make_io(script_with()))
    assert (again.n_before, again.n_run, again.stopped) == (1, 1, None)
    rows = load_trials(tmp_path)
    assert [x["trial_id"] for x in rows] == [row["trial_id"], r.next_trial]
    assert [x["outcome"] for x in analysed_rows(rows)] == [rows[1]["outcome"]]
    report = write_report(tmp_path).read_text()
    assert "1 aborted trial(s) are left out of the statistics" in report


def test_ctrl_c_aborts_the_trial(tmp_path):
    def sigint():
        os.kill(os.getpid(), signal.SIGINT)
        return []

    def script(phase, n):
        if phase == "flight" and n == 5:
            return sigint()
        return script_with()(phase, n)

    # The handler the process started with: Python's default, or SIG_IGN where the
    # test run itself was started in the background (nohup, `&` in a script).
    before = signal.getsignal(signal.SIGINT)
    r = run_session(tmp_path, CONFIG, 0, make_io(script))
    assert r.stopped == ABORT_INTERRUPT
    (row,) = load_trials(tmp_path)
    assert row["outcome"] == ABORTED and row["n_steps"] == 5
    assert signal.getsignal(signal.SIGINT) is before


def test_closing_the_window_at_the_ready_screen_stores_nothing(tmp_path):
    io = make_io(lambda phase, n: [pygame.event.Event(pygame.QUIT)] if phase == "ready" else [])
    r = run_session(tmp_path, CONFIG, 0, io)
    assert (r.n_run, r.stopped, io.events.phases) == (0, ABORT_WINDOW, ["ready"])
    assert load_trials(tmp_path) == []


def test_training_block_is_stored_apart_from_the_protocol(tmp_path):
    config = human_study_config(2, 1, ("open",), seed=0, max_time_s=0.5, training_trials=1)
    r = run_session(tmp_path, config, 0, make_io(script_with()))
    assert r.n_run == 2
    assert sorted(p.name for p in (tmp_path / "training").iterdir()) == [
        "p00-training-00.events.json",
        "p00-training-00.npz",
    ]
    assert len(load_trials(tmp_path)) == 2


def test_a_human_study_refuses_to_run_without_a_person(tmp_path):
    run_session(tmp_path, CONFIG, 0, make_io(lambda p, n: [pygame.event.Event(pygame.QUIT)]))
    with pytest.raises(TrialFunctionError, match="--operator human --participant"):
        run_study(tmp_path, None, executor="serial", progress=False)


class SlowClock(SimulatedClock):
    """Every frame takes three env steps of wall time (a slow machine)."""

    def tick(self, fps):
        super().tick(fps / 3)
        return 3000.0 / fps


def test_slow_drawing_catches_up_and_keeps_real_time():
    from sasc.human.flight import TrialView, fly_trial
    from sasc.operators.trial import make_env

    io = make_io(script_with())
    io.clock = SlowClock()
    env = make_env("open", "user", {"env_kwargs": {"render_mode": "rgb_array"}})
    r = fly_trial(env, io, 0, 1.0, TrialView("Environment 1", "user", "t", []))
    env.close()
    assert r.outcome == "timeout" and len(r.trajectory["mode"]) == 50
    # After the first frame every frame is three steps late: it flies all three, so
    # the flight stays on the wall clock (the last frame only has one step left).
    assert r.steps_per_frame[0] == 1 and set(r.steps_per_frame[1:-1]) == {3}
    assert sum(r.steps_per_frame) == 50 and len(r.frame_times_ms) == 18


def test_cli_session_resumes_the_stored_study(tmp_path, monkeypatch, capsys):
    import sasc.human.cli as human_cli
    from sasc.cli import main

    scripts = iter([script_with({2: [key(pygame.K_ESCAPE)]}), script_with()])
    monkeypatch.setattr(human_cli, "make_io", lambda args, title: make_io(next(scripts)))
    argv = ["study", "run", "--operator", "human", "--participant", "P01", "--out", str(tmp_path)]
    opts = ["--participants", "2", "--trials", "1", "--envs", "open", "--time-limit", "0.5"]
    assert main(argv + opts) == human_cli.EXIT_STOPPED
    assert "resumes at p01-open-" in capsys.readouterr().out
    assert main(argv) == 0  # no protocol options: the stored study goes on
    assert "session complete" in capsys.readouterr().out
    assert [r["outcome"] == ABORTED for r in load_trials(tmp_path)] == [True, False]
    assert main(argv[:-2] + ["--out", str(tmp_path), "--trials", "3"]) == 2  # another study
    assert "different configuration" in capsys.readouterr().err
    assert main(argv[:-3] + ["P02", "--out", str(tmp_path)]) == 2  # the study has P00, P01
    assert "P00 .. P01" in capsys.readouterr().err


def test_sasc_fly_flies_one_practice_trial_and_stores_nothing(tmp_path, monkeypatch, capsys):
    import sasc.human.cli as human_cli
    from sasc.cli import main

    io = make_io(script_with())
    monkeypatch.setattr(human_cli, "make_io", lambda args, title: io)
    monkeypatch.chdir(tmp_path)
    assert main(["fly", "--env", "moving", "--shared", "--max-time", "0.5"]) == 0
    assert "outcome: " in capsys.readouterr().out
    assert io.events.phases == ["ready", "countdown", "flight", "result"]
    assert list(tmp_path.iterdir()) == []


def test_a_human_study_flies_the_world_options_a_simulated_study_takes(tmp_path, monkeypatch):
    # --option env_kwargs=... / shared_kwargs / preset reach the person's env, so people
    # and simulated participants fly one world; a trait option is refused.
    import sasc.human.cli as human_cli
    from sasc.cli import main

    still = {"physics": {"initial_random": 0.0, "dispersion": False}}
    config = human_study_config(
        2, 1, ("open",), seed=0, max_time_s=0.5, options={"env_kwargs": {"config": still}}
    )
    run_session(tmp_path / "a", config, 0, make_io(script_with()))
    for row in load_trials(tmp_path / "a"):
        x = load_trajectory(tmp_path / "a", row["trial_id"])["states"][:, 0]
        assert np.all(x == x[0])  # no push, no dispersion: full main thrust keeps x
    run_session(tmp_path / "b", CONFIG_OPEN, 0, make_io(script_with()))
    x = load_trajectory(tmp_path / "b", load_trials(tmp_path / "b")[0]["trial_id"])["states"][:, 0]
    assert np.ptp(x) > 1e-3  # the default world pushes it
    with pytest.raises(InvalidArgumentError, match="takes only"):
        human_study_config(2, 1, options={"population_seed": 3})
    with pytest.raises(InvalidArgumentError, match="'layout' is not a study option"):
        human_study_config(2, 1, options={"env_kwargs": {"layout": "passage"}})
    import sasc.human.session as session

    seen = []
    real_make_env = session.make_env

    def spy(env_key, paradigm, world):
        seen.append((paradigm, world))
        return real_make_env(env_key, paradigm, world)

    monkeypatch.setattr(session, "make_env", spy)
    monkeypatch.setattr(human_cli, "make_io", lambda args, title: make_io(script_with()))
    argv = ["study", "run", "--operator", "human", "--participant", "P00", "--out"]
    opts = ["--participants", "2", "--trials", "1", "--envs", "open", "--time-limit", "0.5"]
    assert main([*argv, str(tmp_path / "c"), *opts, "--option", "preset=paper"]) == 0
    stored = json.loads((tmp_path / "c" / "config.json").read_text())
    assert stored["options"]["preset"] == "paper"
    assert {p for p, _ in seen} == {"user", "shared"}
    assert all(w["preset"] == "paper" and w["env_kwargs"]["render_mode"] for _, w in seen)


def test_sasc_fly_refuses_flags_it_would_not_use_before_a_window_opens(capsys):
    from sasc.cli import main

    assert main(["fly", "--calibrate", "--env", "passage", "--shared"]) == 2
    assert "--env, --shared not with it" in capsys.readouterr().err
    assert main(["fly", "--max-time", "0"]) == 2
    assert "--max-time: expected finite seconds > 0" in capsys.readouterr().err
