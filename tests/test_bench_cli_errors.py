"""sasc bench safety / counterfactual refuse bad input with a clear message (exit 2),
before anything is flown, and a failing cell is reported, not a traceback."""

from __future__ import annotations

import pytest
from sasc.bench import counterfactual as cf
from sasc.bench import safety
from sasc.cli import main
from sasc.errors import InvalidArgumentError, SascError
from sasc.study.executors import make_executor

SAFETY = ["bench", "safety", "--episodes", "1", "--workers", "1", "--no-progress"]


@pytest.fixture
def no_flights(monkeypatch):
    """Any cell or counterfactual flown fails the test (the refusals come first)."""
    monkeypatch.setattr(safety, "run_cell", lambda cell: pytest.fail(f"flew {cell.key}"))
    monkeypatch.setattr(cf, "counterfactual", lambda *a, **k: pytest.fail("flew"))


def _safety(tmp_path, *extra) -> list[str]:
    return [*SAFETY, "--out", str(tmp_path / "bench"), *extra]


def test_a_missing_il_policy_is_refused_before_any_cell_flies(tmp_path, capsys, no_flights):
    argv = _safety(tmp_path, "--worlds", "open", "--operators", "pilot", "pi_il")
    assert main([*argv, "--il-policy", str(tmp_path / "nonexistent.pt")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sasc: error: il_policy (--il-policy") and "nonexistent" in err
    assert "Traceback" not in err
    assert not (tmp_path / "bench").exists()  # a refused run leaves nothing behind


def test_a_failing_cell_is_named_with_its_error_and_exit_2(tmp_path, capsys, monkeypatch):
    def boom(cell):
        raise RuntimeError(f"engine out in {cell.world}")

    monkeypatch.setattr(safety, "run_cell", boom)
    cells = safety.matrix(["open"], ["pilot"], ["sasc"], 1, 0)
    with pytest.raises(safety.CellError, match="cell open__pilot__alone failed: RuntimeError"):
        safety.run_bench(tmp_path / "lib", cells, executor="serial", progress=False)
    assert main(_safety(tmp_path, "--worlds", "open", "--operators", "pilot")) == 2
    err = capsys.readouterr().err
    assert "sasc: error: cell open__pilot__alone failed: RuntimeError: engine out in open" in err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        # --quick's operators have neither population nor pi_il.
        (["--quick", "--population", "default"], "--population is used by no cell"),
        (["--quick", "--il-policy", "p.pt"], "--il-policy is used by no cell"),
        (["--operators", "pilot", "--il-policy", "p.pt"], "--operators (pilot) leave out pi_il"),
        (["--operators", "pilot", "--population", "default"], "leave out population"),
        # No finish line in gym-lander: the population operator has no cell there.
        (
            [
                "--worlds",
                "gym-lander",
                "--operators",
                "pilot",
                "population",
                "--population",
                "default",
            ],
            "population flies only in worlds with a finish line",
        ),  # fmt: skip
        (["--operators", "pi_il"], "--operators pi_il needs --il-policy"),
        (["--worlds", "gym-lander", "--operators", "population"], "the matrix has no cells"),
    ],
)
def test_options_no_cell_uses_and_empty_matrices_are_refused(
    tmp_path, capsys, no_flights, extra, message
):
    assert main(_safety(tmp_path, *extra)) == 2
    err = capsys.readouterr().err
    assert err.startswith("sasc: error: ") and message in err, err
    assert not (tmp_path / "bench").exists()


def test_address_without_ray_is_refused(tmp_path, capsys, no_flights):
    for name in ("local", "serial"):
        with pytest.raises(InvalidArgumentError, match="--address"):
            make_executor(name, address="10.0.0.1:6379")
    with make_executor("serial") as ex:  # no address: as before
        assert ex.pending() == 0
    argv = _safety(tmp_path, "--worlds", "open", "--operators", "pilot")
    assert main([*argv, "--address", "10.0.0.1:6379"]) == 2
    assert 'needs executor "ray" (--executor ray)' in capsys.readouterr().err
    # Refused even when a resumed run has nothing left to fly (no executor is built).
    with pytest.raises(InvalidArgumentError, match="--address"):
        safety.run_bench(tmp_path, [], executor="local", address="x:1", progress=False)


def test_safety_out_that_is_a_file_is_refused(tmp_path, capsys, no_flights):
    (tmp_path / "bench").write_text("")
    assert main(_safety(tmp_path, "--worlds", "open", "--operators", "pilot")) == 2
    assert "sasc: error: out (" in capsys.readouterr().err


CF = ["bench", "counterfactual", "--world", "open", "--operator", "pilot", "--config", "alone"]
CF += ["--seed", "1", "--at", "2.0", "--horizon", "0.5"]


def test_counterfactual_out_in_a_missing_directory_is_created(tmp_path, capsys):
    out = tmp_path / "some" / "missing" / "dir" / "cf.json"
    assert main([*CF, "--out", str(out)]) == 0
    assert out.stat().st_size > 0


def test_counterfactual_bad_out_and_unread_options_are_refused_first(tmp_path, capsys, no_flights):
    (tmp_path / "file").write_text("")
    for out, message in (
        (tmp_path, "expected a file, got a directory"),
        (tmp_path / "file" / "x.json", "cannot create its directory"),
    ):
        assert main([*CF, "--out", str(out)]) == 2
        assert f"sasc: error: --out {str(out)!r}: " + message in capsys.readouterr().err
    assert main([*CF, "--il-policy", "p.pt"]) == 2
    assert "--il-policy is for --operator pi_il" in capsys.readouterr().err
    assert main([*CF, "--population", "default"]) == 2
    assert "--population is for --operator population" in capsys.readouterr().err
    argv = ["bench", "counterfactual", "--world", "open", "--operator", "pi_il"]
    assert main([*argv, "--il-policy", str(tmp_path / "missing.pt")]) == 2
    assert "sasc: error: il_policy (--il-policy" in capsys.readouterr().err


def test_cell_error_is_a_sasc_error():
    assert issubclass(safety.CellError, SascError)
