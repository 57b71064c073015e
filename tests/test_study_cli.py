"""The ``sasc`` command line: help, run + report, clear errors."""

from __future__ import annotations

import re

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
    assert "--time-limit: expected finite seconds > 0" in capsys.readouterr().err


def test_an_option_the_trial_function_cannot_use_is_refused_before_the_study(tmp_path, capsys):
    out = tmp_path / "r"
    base = ["study", "run", "--out", str(out), "--participants", "2", "--trials", "1",
            "--envs", "open", "--no-progress"]  # fmt: skip
    bad = [
        (["populaton=x"], "['populaton'] not read by the trial function"),
        (["operator=human"], "['operator'] not read"),  # would relabel the participants
        (['env_kwargs={"max_episode_steps": 5}'], "['max_episode_steps'] not study options"),
        (["shared_kwargs=5"], "shared_kwargs: expected a JSON object"),
        (['shared_kwargs={"bogus": 1}'], "shared_kwargs / preset: invalid argument `bogus`"),
        (["preset=paper", 'shared_kwargs={"preset": "default"}'], "differ"),
        (["max_time_s=NaN"], "max_time_s: expected finite seconds > 0"),
        (["population=nosuch"], "unknown population 'nosuch'"),
    ]
    for options, message in bad:
        argv = [*base, *[a for o in options for a in ("--option", o)]]
        assert main(argv) == 2, options
        assert message in capsys.readouterr().err, options
    assert not out.exists()
    sweep = ["study", "sweep", "--seeds", "1", "2", "--out", str(out), "--participants", "2"]
    assert main([*sweep, "--option", "population_seed=3"]) == 2
    assert "same participants" in capsys.readouterr().err


def test_il_flags_without_with_il_are_refused_and_bad_ones_before_the_study(tmp_path, capsys):
    pytest.importorskip("torch")
    out = tmp_path / "r"
    base = ["study", "run", "--out", str(out), "--participants", "2", "--trials", "1",
            "--envs", "open", "--no-progress"]  # fmt: skip
    assert main([*base, "--il-epochs", "3", "--il-seed", "4"]) == 2
    assert "--il-seed, --il-epochs: only with --with-il" in capsys.readouterr().err
    # Every --il-* flag `study run` has (read from its --help) is refused on its own.
    every = {"--il-episodes": "3", "--il-seed": "1", "--il-epochs": "2", "--il-batch-size": "8",
             "--il-patience": "2", "--il-lr": "0.1", "--il-val-fraction": "0.3",
             "--il-head": "joint"}  # fmt: skip
    with pytest.raises(SystemExit):
        main(["study", "run", "--help"])
    assert set(re.findall(r"--il-[a-z-]+", capsys.readouterr().out)) == set(every)
    for flag, value in every.items():
        assert main([*base, flag, value]) == 2, flag
        assert f"{flag}: only with --with-il" in capsys.readouterr().err
    assert main([*base, "--with-il", "--il-epochs", "0"]) == 2
    assert "--il-* options: epochs" in capsys.readouterr().err
    assert main([*base, "--with-il", "--il-episodes", "0"]) == 2
    assert "--il-episodes: expected >= 1" in capsys.readouterr().err
    assert not out.exists()
