"""``sasc il train`` / ``sasc il eval``: conflicting or ignored options are refused by
name (exit 2) before anything is trained or flown."""

from __future__ import annotations

import pytest
from sasc.cli import main


@pytest.fixture
def run(tmp_path):
    from synthetic_demos import write_run

    return write_run(tmp_path / "run", trials=2, steps=20)


@pytest.fixture
def no_work(monkeypatch):
    def fail(*args, **kwargs):
        raise AssertionError("trained or flew before the options were checked")

    monkeypatch.setattr("sasc.imitation.pipeline.train_run", fail)
    monkeypatch.setattr("sasc.imitation.evaluate.evaluate_run", fail)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "--pooled", "--per-env"], "--pooled: not with --per-env or --env"),
        (["train", "--pooled", "--env", "open"], "--pooled: not with --per-env or --env"),
        (["eval", "--starts", "demonstrations", "--seed", "3"], "--seed: not with --starts"),
        (["eval", "--starts", "demonstrations", "--seed", "0"], "--seed: not with --starts"),
        (["eval", "--max-time", "0"], "--max-time: expected finite seconds > 0, got 0.0"),
        (["eval", "--max-time", "-5"], "--max-time: expected finite seconds > 0"),
        (["eval", "--max-time", "inf"], "--max-time: expected finite seconds > 0"),
    ],
)
def test_il_refuses_conflicting_or_ignored_options(run, no_work, capsys, argv, message):
    action, *rest = argv
    assert main(["il", action, str(run), *rest]) == 2
    assert message in capsys.readouterr().err


def test_il_eval_seed_defaults_to_zero_and_demonstration_starts_take_none(run, monkeypatch):
    seen = []
    monkeypatch.setattr(
        "sasc.imitation.evaluate.evaluate_run", lambda *a, **kw: seen.append(kw) or run
    )
    assert main(["il", "eval", str(run), "--quiet"]) == 0
    assert main(["il", "eval", str(run), "--starts", "demonstrations", "--quiet"]) == 0
    assert main(["il", "eval", str(run), "--seed", "7", "--quiet"]) == 0
    assert [kw["seed"] for kw in seen] == [0, 0, 7]
    assert seen[1]["starts"] == "demonstrations"


def test_train_run_refuses_envs_with_pooled(run):
    from sasc.errors import InvalidArgumentError
    from sasc.imitation.pipeline import train_run

    # envs used to be ignored: the pooled policy was trained on every env
    with pytest.raises(InvalidArgumentError, match="envs: not with pooled"):
        train_run(run, envs=["open"], pooled=True, progress=False, log=None)
