"""``python -m sasc.envs.figure [OUT]``: one output path, checked before anything flies."""

from __future__ import annotations

import pytest

figure = pytest.importorskip("sasc.envs.figure")


@pytest.fixture
def drawn(monkeypatch, tmp_path):
    """The paths ``draw`` is called with (no flight is flown)."""
    calls: list[str] = []
    monkeypatch.setattr(figure, "draw", calls.append)
    monkeypatch.chdir(tmp_path)
    return calls


def test_help_prints_usage_and_writes_no_file(drawn, tmp_path, capsys):
    # It used to draw the figure to a file called "--help.png".
    with pytest.raises(SystemExit) as e:
        figure.main(["--help"])
    assert e.value.code == 0 and "usage:" in capsys.readouterr().out
    assert drawn == [] and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["a.png", "b.png"], "unrecognized arguments: b.png"),  # was ignored
        (["layouts.xyz"], "out: expected a file name ending in one of"),
        (["missing/layouts.png"], "out: directory 'missing' does not exist"),
    ],
)
def test_bad_arguments_are_usage_errors(drawn, capsys, argv, message):
    with pytest.raises(SystemExit) as e:
        figure.main(argv)
    assert e.value.code == 2 and message in capsys.readouterr().err
    assert drawn == []


def test_the_output_path_is_the_one_positional_argument(drawn, tmp_path):
    (tmp_path / "docs").mkdir()
    assert figure.main(["out.png"]) == 0
    assert figure.main(["layouts"]) == 0  # no suffix: savefig appends .png, as before
    assert figure.main([]) == 0
    assert drawn == ["out.png", "layouts", "docs/layouts.png"]
