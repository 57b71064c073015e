"""The ``sasc`` command line: help, run + report, clear errors."""

from __future__ import annotations

import pytest
from sasc.cli import build_parser, main


def test_help_lists_study(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    assert "study" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["study", "--help"])
    out = capsys.readouterr().out
    assert "run" in out and "report" in out


def test_run_then_report_then_resume(tmp_path, capsys):
    args = ["study", "run", "--out", str(tmp_path), "--participants", "2", "--trials", "1",
            "--envs", "open", "--trial-fn", "synthetic_study:synthetic_trial",
            "--workers", "1", "--no-progress"]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "4 trials run" in out and "report.md" in out
    # Without protocol options a second run resumes the stored configuration.
    assert main(["study", "run", "--out", str(tmp_path), "--no-progress"]) == 0
    assert "0 trials run, 4 already stored" in capsys.readouterr().out
    assert main(["study", "report", str(tmp_path)]) == 0
    assert (tmp_path / "report" / "report.md").exists()
    # A different protocol on the same directory is refused with the reason.
    assert main([*args[:5], "4", *args[6:]]) == 2
    assert "different configuration" in capsys.readouterr().err


def test_missing_trial_function_and_bad_dir(tmp_path, capsys):
    code = main(["study", "run", "--out", str(tmp_path / "r"), "--participants", "2",
                 "--trial-fn", "sasc.no_such:run_trial", "--no-progress"])  # fmt: skip
    assert code == 2
    assert "sasc.no_such:run_trial" in capsys.readouterr().err
    assert main(["study", "report", str(tmp_path)]) == 2
    assert "not a study run directory" in capsys.readouterr().err
    assert main(["study", "run", "--out", str(tmp_path / "x"), "--participants", "3",
                 "--trial-fn", "a:b"]) == 2  # fmt: skip
    assert "even" in capsys.readouterr().err
    assert build_parser().prog == "sasc"


def test_a_flag_of_the_other_kind_of_study_is_refused_not_dropped(tmp_path, capsys):
    base = ["study", "run", "--out", str(tmp_path / "r"), "--participants", "2", "--trials",
            "1", "--envs", "open", "--no-progress"]  # fmt: skip
    assert main([*base, "--training", "2", "--device", "gamepad"]) == 2
    err = capsys.readouterr().err
    assert "--training, --device are options for a person's session" in err
    human = [*base, "--operator", "human", "--participant", "P00"]
    for flag in (["--workers", "2"], ["--trial-fn", "a:b"], ["--executor", "ray"]):
        assert main([*human, *flag]) == 2
        assert f"{flag[0]} is an option for simulated participants only" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()  # nothing was started


def test_time_limit_sets_a_simulated_studys_trial_limit(tmp_path, capsys):
    from sasc.study.storage import load_config, load_trials

    args = ["study", "run", "--out", str(tmp_path), "--participants", "2", "--trials", "1",
            "--envs", "open", "--workers", "1", "--no-progress"]  # fmt: skip
    assert main([*args, "--time-limit", "1.5"]) == 0
    assert load_config(tmp_path)["options"]["max_time_s"] == 1.5
    assert all(r["n_steps"] <= 75 for r in load_trials(tmp_path))
    assert main([*args, "--time-limit", "1.5", "--option", "max_time_s=2"]) == 2
    assert "differ" in capsys.readouterr().err
    assert main([*args, "--time-limit", "-1"]) == 2
    assert "--time-limit must be > 0" in capsys.readouterr().err
