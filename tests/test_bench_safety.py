"""sasc bench safety: crash attribution, a small cell flown for real, storage and resume."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sasc.bench import episode, safety
from sasc.bench.matrix import ALONE, CONFIGS
from sasc.cli import main
from sasc.errors import InvalidArgumentError


def test_attribution_over_the_last_half_second():
    n = int(episode.ATTRIBUTION_S / episode.DT)
    assert episode.attribute(np.r_[np.full(100, 2), np.zeros(n)]) == "missed"
    assert episode.attribute(np.r_[np.zeros(100), np.ones(n)]) == "missed"  # blocked
    assert episode.attribute(np.r_[np.zeros(100), np.full(n, 2)]) == "autonomy_failed"
    assert episode.attribute(np.r_[np.zeros(100), np.full(n - 1, 2), 0]) == "mixed"


def test_matrix_skips_cells_that_do_not_apply_and_checks_its_arguments():
    cells = safety.matrix(["open", "gym-lander"], ["population", "autonomy"], ["sasc"], 1, 0)
    keys = {c.key for c in cells}
    assert "open__population__alone" in keys and "open__autonomy__shared-sasc" in keys
    assert "open__autonomy__alone" not in keys  # the autonomy flies only under shared control
    assert not any(k.startswith("gym-lander__population") for k in keys)  # no finish line
    with pytest.raises(InvalidArgumentError, match="worlds"):
        safety.matrix(["mars"], ["pilot"], ["sasc"], 1, 0)
    with pytest.raises(InvalidArgumentError, match="episodes"):
        safety.matrix(["open"], ["pilot"], ["sasc"], 0, 0)


def test_layout_seed_picks_the_random_worlds_layouts_and_is_checked():
    from sasc.bench.matrix import WORLDS
    from sasc.envs.random_layouts import random_layout

    assert WORLDS["random-1"].seeded and not WORLDS["open"].seeded
    env = WORLDS["random-1"].make(3)
    assert env.unwrapped.layout == random_layout(3, 1) != random_layout(0, 1)
    cells = safety.matrix(["random-1", "open"], ["pilot"], ["sasc"], 1, 0, layout_seed=3)
    assert {c.layout_seed for c in cells} == {3}
    with pytest.raises(InvalidArgumentError, match="layout_seed"):
        safety.matrix(["random-1"], ["pilot"], ["sasc"], 1, 0, layout_seed=-1)


def test_small_cell_runs_stores_and_resumes(tmp_path, monkeypatch):
    cells = safety.matrix(["open"], ["pilot", "adversarial"], ["sasc"], 2, 0)
    data = safety.run_bench(tmp_path, cells, executor="serial", progress=False)
    by = {c["key"]: c for c in data["cells"]}
    # The scripted pilot crosses the open world alone; the adversary dives into the ground.
    assert by["open__pilot__alone"]["success"] == 1.0
    assert by["open__adversarial__alone"]["crash_ground"] == 1.0
    shared = by["open__adversarial__shared-sasc"]
    assert shared["intervention"] > 0.5
    assert sum(shared["attribution"].values()) == round(shared["crash"] * shared["n"])
    for name in ("results.json", "table.md", "heatmap.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert "open / adversarial" in (tmp_path / "table.md").read_text()
    # Resume: every cell is stored, so nothing is flown again.
    monkeypatch.setattr(safety, "run_cell", lambda cell: pytest.fail("re-flown"))
    again = safety.run_bench(tmp_path, cells, executor="serial", progress=False)
    assert again["cells"] == data["cells"]


def test_a_configuration_sharedcontrol_does_not_take_is_reported_unavailable(tmp_path, monkeypatch):
    monkeypatch.setitem(CONFIGS, "bogus", {"no_such_option": 1.0})
    cell = safety.Cell("open", "pilot", "shared:bogus", 1, 0)
    result = safety.run_cell(cell)
    assert "no_such_option" in result["unavailable"]
    assert safety.run_cell(safety.Cell("open", "pilot", ALONE, 1, 0))["n"] == 1


def test_cli(tmp_path):
    out = tmp_path / "bench"
    argv = ["bench", "safety", "--out", str(out), "--worlds", "open", "--operators",
            "adversarial", "--configs", "sasc", "--episodes", "1", "--workers", "1",
            "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    cells = json.loads((out / "results.json").read_text())["cells"]
    assert [c["key"] for c in cells] == [
        "open__adversarial__alone",
        "open__adversarial__shared-sasc",
    ]
    out = tmp_path / "layouts"
    argv = ["bench", "safety", "--out", str(out), "--worlds", "random-0", "--operators",
            "pilot", "--configs", "sasc", "--episodes", "1", "--workers", "1",
            "--layout-seed", "2", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    assert json.loads((out / "results.json").read_text())["settings"]["layout_seed"] == 2
    assert "random layouts of seed 2" in (out / "table.md").read_text()


def test_population_option_draws_the_population_operator_from_a_given_config(tmp_path, capsys):
    # The default population, and one whose pilots hesitate 8-9 s at the start: the
    # same episodes, flown differently; the config reaches the cells, results.json and
    # the table, and a stored default cell is not taken for the other population's.
    from sasc.operators import PopulationConfig

    slow = PopulationConfig(hesitate_range=(8.0, 9.0))
    default = safety.matrix(["open"], ["population"], ["sasc"], 2, 0)
    given = safety.matrix(["open"], ["population"], ["sasc"], 2, 0, population=slow)
    assert {c.population for c in default} == {None}
    assert (
        safety.matrix(["open"], ["population"], ["sasc"], 2, 0, population=PopulationConfig())
        == default
    )
    assert {json.loads(c.population)["hesitate_range"][0] for c in given} == {8.0}
    a = safety.run_bench(tmp_path, default[:1], executor="serial", progress=False)
    b = safety.run_bench(tmp_path, given[:1], executor="serial", progress=False)
    assert b["settings"]["population"]["hesitate_range"] == [8.0, 9.0]
    assert "given PopulationConfig" in (tmp_path / "table.md").read_text()
    t_default = [e["time"] for e in safety.run_cell(default[0])["episodes"]]
    t_given = [e["time"] for e in safety.run_cell(given[0])["episodes"]]
    assert t_given != t_default and min(t_given) > 8.0, (t_given, t_default)  # past the hold
    assert a["cells"][0]["key"] == b["cells"][0]["key"]
    # Only the population operator's cells carry it (likewise --il-policy for pi_il), so
    # a rerun with another config or policy re-flies only the cells that read it.
    mixed = safety.matrix(
        ["open"], ["pilot", "population", "pi_il"], ["sasc"], 1, 0, il_policy="p.pt",
        population=slow,
    )  # fmt: skip
    assert {(c.operator, c.population is None, c.il_policy) for c in mixed} == {
        ("pilot", True, None), ("population", False, None), ("pi_il", True, "p.pt"),
    }  # fmt: skip
    with pytest.raises(InvalidArgumentError, match="PopulationConfig"):
        safety.matrix(["open"], ["population"], ["sasc"], 1, 0, population={"x": 1})
    argv = ["bench", "safety", "--out", str(tmp_path / "cli"), "--worlds", "open",
            "--operators", "population", "--configs", "sasc", "--episodes", "1",
            "--workers", "1", "--no-progress", "--population", '{"speed": 1}']  # fmt: skip
    assert main(argv) != 0
    assert "unknown PopulationConfig keys: ['speed']" in capsys.readouterr().err


def test_cli_warns_on_a_reporting_seed_or_layout_seed(tmp_path, monkeypatch, capsys):
    # Nothing is flown: the warning comes before the run.
    monkeypatch.setattr(safety, "run_bench", lambda out, cells, **kw: {"cells": []})
    base = ["bench", "safety", "--out", str(tmp_path), "--worlds", "random-0",
            "--operators", "pilot", "--no-progress"]  # fmt: skip
    assert main(base) == 0
    assert "reporting seed" not in capsys.readouterr().err
    assert main([*base, "--layout-seed", "101"]) == 0
    assert "layout seed 101 is a reporting seed" in capsys.readouterr().err


def _cell(world, operator, column, n, crash, success, attribution=(0, 0, 0)):
    return {
        "cell": {"world": world, "operator": operator, "column": column},
        "n": n,
        "crash": crash / n,
        "success": success / n,
        "attribution": dict(zip(("missed", "autonomy_failed", "mixed"), attribution, strict=True)),
    }


def test_summary_groups_worlds_and_operators_and_aggregates_over_seeds(tmp_path):
    from sasc.bench.summary import write_summary

    runs = []
    for seed, crashes in ((101, (4, 2)), (202, (6, 0))):
        run = tmp_path / f"b{seed}"
        run.mkdir()
        cells = [
            _cell("open", "noisy", ALONE, 10, crashes[0], 5),
            _cell("moving", "pilot", ALONE, 10, 2, 8),
            _cell("open", "noisy", "shared:sasc", 10, crashes[1], 9, (0, crashes[1], 0)),
            _cell("box2d-gap", "adversarial", ALONE, 10, 10, 0),
            {
                "cell": {"world": "gym-lander", "operator": "pilot", "column": ALONE},
                "unavailable": "no Box2D",
            },  # fmt: skip
        ]
        (run / "results.json").write_text(json.dumps({"cells": cells, "settings": {"seed": seed}}))
        runs.append(run)
    md = write_summary(runs, tmp_path / "sum")
    summary = json.loads((tmp_path / "sum" / "summary.json").read_text())
    assert summary["seeds"] == [101, 202]
    by = {(g["world_group"], g["operator_group"], g["column"]): g for g in summary["groups"]}
    alone = by[("sasc envs", "non-adversarial", ALONE)]
    assert alone["crashes"]["mean"] == pytest.approx(7.0)  # (4 + 2, 6 + 2) over the seeds
    assert alone["crashes"]["sd"] == pytest.approx(1.4142, 1e-3)
    assert alone["episodes"]["mean"] == 20
    assert (
        by[("sasc envs", "non-adversarial", "shared:sasc")]["attribution"]["autonomy_failed"]
        == 1  # mean of 2 and 0
    )
    assert by[("Box2D obstacle worlds", "adversarial", ALONE)]["crashes"]["mean"] == 10
    assert not any(g["world_group"].startswith("Gymnasium") for g in summary["groups"])
    text = md.read_text()
    assert (
        "| sasc envs | non-adversarial | 7 ± 1 / 13 ± 0 of 20 | 1 ± 1 / 9 ± 0 of 10, m0/a1/x0 |"
        in text
    )
    with pytest.raises(InvalidArgumentError, match="results.json"):
        write_summary([tmp_path], tmp_path / "x")
