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
