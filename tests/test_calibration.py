"""Calibration of the population distribution: objective, cache, optimiser, seeds."""

from __future__ import annotations

import hashlib
import json

import pytest
from sasc.errors import InvalidArgumentError
from sasc.operators import PopulationConfig
from sasc.operators.calibration import (
    KNOBS,
    SUCCESS_SCALE,
    TABLE1_TARGETS,
    TARGETS,
    Evaluator,
    Knob,
    calibrate,
    config_at,
    draw_figures,
    expected_figures,
    fly_draw,
    knobs_arg,
    main,
    objective,
    population_arg,
    residuals,
)

TINY = {"n": 2, "trials_per_env": 1, "max_time_s": 30.0}


def test_targets_are_the_papers_user_only_first_block_and_table1():
    assert TARGETS == {"open": 0.67, "moving": 0.35, "passage": 0.0}
    assert TABLE1_TARGETS["final_speed"]["open"] == (23.6, 6.8)
    assert TABLE1_TARGETS["path_length"]["passage"] == (28.3, 0.8)


def test_knobs_set_centres_of_ranges_and_clip_at_zero():
    base = PopulationConfig()
    k = Knob("aim_sd_range", 0.0, 3.0, 0.5)
    assert k.set(base, 2.0).aim_sd_range == (1.5, 2.5)
    assert k.set(base, 0.2).aim_sd_range == (0.0, 0.7)
    assert k.get(k.set(base, 2.0)) == pytest.approx(2.0)
    cfg = config_at([100.0] * len(KNOBS), base)  # far out of bounds: clipped to each high
    assert [kn.get(cfg) for kn in KNOBS if kn.half_width is None] == [
        kn.high for kn in KNOBS if kn.half_width is None
    ]
    assert all(hasattr(base, kn.field) for kn in KNOBS)


def test_residuals_scale_success_and_table1_and_skip_the_unfitted_passage_row():
    exp = {
        "success": {"open": (0.72, 0.01), "moving": (0.35, 0.01), "passage": (0.1, 0.01)},
        "table1": {m: {e: (TABLE1_TARGETS[m][e][0], 0.1) for e in TARGETS} for m in TABLE1_TARGETS},
    }
    exp["table1"]["trial_time"]["open"] = (15.5 + 2 * 3.5, 0.5)
    exp["table1"]["final_speed"]["moving"] = (None, None)
    exp["table1"]["path_length"]["passage"] = (40.0, 0.1)  # paper's first block: 0 successes
    r = residuals(exp)
    assert r["success/open"] == pytest.approx(0.05 / SUCCESS_SCALE)
    assert r["success/passage"] == pytest.approx(2.0)
    assert r["trial_time/open"] == pytest.approx(2.0)
    assert "final_speed/moving" not in r
    assert [k for k in r if k.endswith("/passage")] == ["success/passage"]
    assert objective(exp) == pytest.approx(sum(v * v for v in r.values()))


def test_fly_draw_is_seeded_and_table1_rows_are_the_successes():
    a = fly_draw(None, seed=5, **TINY)
    assert a == fly_draw(None, seed=5, **TINY)
    for p in a:
        for cell in p.values():
            assert len(cell["table1"]) == cell["wins"]
    fig = draw_figures(a, 1)
    assert set(fig["success"]) == set(TARGETS)
    with pytest.raises(ValueError, match="reporting seed"):
        fly_draw(None, seed=101, **TINY)


def test_expected_figures_average_draws_with_standard_errors():
    d1 = {"success": dict.fromkeys(TARGETS, 0.2), "table1": {
        m: dict.fromkeys(TARGETS, 10.0) for m in TABLE1_TARGETS}}  # fmt: skip
    d2 = json.loads(json.dumps(d1))
    d2["success"]["open"] = 0.4
    d2["table1"]["trial_time"]["open"] = None
    exp = expected_figures([d1, d2])
    assert exp["success"]["open"][0] == pytest.approx(0.3)
    assert exp["success"]["open"][1] == pytest.approx(0.1)  # sd 0.1414 / sqrt(2)
    assert exp["table1"]["trial_time"]["open"] == (10.0, None)


def test_evaluator_caches_draws_and_refuses_reporting_seeds(tmp_path):
    ev = Evaluator(tmp_path, [1, 2], 2, 1, 30.0)
    first = ev.expected(PopulationConfig())
    assert ev.n_flown == 2 and len(list(tmp_path.glob("*.json"))) == 2
    again = Evaluator(tmp_path, [1, 2], 2, 1, 30.0)
    assert again.expected(PopulationConfig()) == first and again.n_flown == 0
    # Fields added later are left out of the key at their neutral value (caches made
    # before they existed still match); set, they make a key of their own.
    from dataclasses import replace

    from sasc.operators.population import NEUTRAL_FIELDS

    plain = PopulationConfig().key_dict()
    assert not set(NEUTRAL_FIELDS) & set(plain)
    assert plain == {
        k: v for k, v in PopulationConfig().to_dict().items() if k not in NEUTRAL_FIELDS
    }
    tied = replace(PopulationConfig(), flaw_correlation=0.5).key_dict()
    assert tied["flaw_correlation"] == 0.5 and again._path(tied, 1) != again._path(plain, 1)
    with pytest.raises(ValueError, match="reporting seed"):
        Evaluator(tmp_path, [1, 202], 2, 1)
    with pytest.raises(InvalidArgumentError):
        Evaluator(tmp_path, [], 2, 1)


def test_calibrate_runs_a_bounded_optimiser_and_returns_its_best_point(tmp_path):
    ev = Evaluator(tmp_path / "cache", [3], 2, 1, 30.0)
    knobs = (Knob("lapse_median", 0.03, 0.4), Knob("speed_median", 0.8, 3.5))
    res = calibrate(ev, knobs=knobs, max_evals=6, progress=False)
    assert 3 <= res["n_evals"] <= 7  # scipy may overshoot maxfev by a step
    assert res["objective"] == min(h["objective"] for h in res["history"])
    assert res["objective"] == pytest.approx(objective(res["expected"]))
    for h in res["history"]:
        assert all(k.low <= v <= k.high for k, v in zip(knobs, h["x"], strict=True))
    cfg = PopulationConfig.from_dict(res["config"])
    assert cfg.lapse_median == pytest.approx(res["x"]["lapse_median"])


def test_calibration_command_check_writes_figures(tmp_path, capsys):
    argv = ["--out", str(tmp_path), "--check", "--seeds", "4", "--participants", "2"]
    assert main([*argv, "--trials", "1", "--workers", "1"]) == 0
    out = json.loads((tmp_path / "check.json").read_text())
    assert out["objective"] == pytest.approx(sum(v * v for v in out["residuals"].values()))
    assert "knobs" not in out["settings"]  # a check fits none
    assert "user-only first success" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (["--population", "nosuch"], "--population: cannot read 'nosuch'"),
        (["--draws", "0"], "--draws must be between 1 and 10"),
        (["--draws", "20"], "--draws must be between 1 and 10"),  # was clipped to 10
        (["--draws", "-2"], "--draws must be between 1 and 10"),  # was 8 draws
        (["--workers", "0"], "--workers must be >= 1, got 0"),
        (["--participants", "0"], "--participants must be >= 1, got 0"),
        (["--trials", "0"], "--trials must be >= 1, got 0"),
        (["--max-evals", "0"], "--max-evals must be >= 1, got 0"),
        (["--seeds", "101"], "--seeds=101 is a reporting seed"),
        (["--knobs", "speed"], "knobs must be distinct names"),
        (["--check", "--knobs", "speed_median"], "--check evaluates the base config only"),
        (["--check", "--max-evals", "3"], "--check evaluates the base config only"),
    ],
)
def test_calibration_command_refuses_bad_arguments_before_flying(
    tmp_path, capsys, monkeypatch, bad, message
):
    def no_flight(*args, **kwargs):
        raise AssertionError("flew before the arguments were checked")

    monkeypatch.setattr("sasc.operators.calibration.evaluator.fly_draw", no_flight)
    with pytest.raises(SystemExit) as e:
        main(["--out", str(tmp_path), "--workers", "1", *bad])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "usage:" in err and message in err, err


def test_calibration_command_takes_a_base_population(tmp_path, capsys):
    # --population (a JSON object or a file) is what --check evaluates and where a fit
    # starts; unknown fields and unreadable paths are refused by name.
    base = {"internal_model": True, "tap_threshold": 0.15, "speed_median": 1.2}
    path = tmp_path / "base.json"
    path.write_text(json.dumps(base))
    argv = ["--check", "--seeds", "4", "--participants", "2", "--trials", "1", "--workers", "1"]
    for i, given in enumerate((json.dumps(base), str(path))):
        out_dir = tmp_path / f"run{i}"
        assert main(["--out", str(out_dir), *argv, "--population", given]) == 0
        cfg = json.loads((out_dir / "check.json").read_text())["config"]
        assert {k: cfg[k] for k in base} == base
    assert population_arg(json.dumps(base)) == PopulationConfig.from_dict(base)
    from sasc.operators.population import POPULATIONS

    assert population_arg("view-extrapolation") == POPULATIONS["view-extrapolation"]
    assert population_arg("default") == PopulationConfig()
    with pytest.raises(InvalidArgumentError, match="unknown PopulationConfig keys"):
        population_arg('{"speed": 1.0}')
    with pytest.raises(InvalidArgumentError, match="--population: cannot read"):
        population_arg(str(tmp_path / "missing.json"))
    with pytest.raises(InvalidArgumentError, match="--population: expected a JSON object"):
        population_arg("[1, 2]")
    (tmp_path / "list.json").write_text("[1]")
    with pytest.raises(InvalidArgumentError, match="--population: expected a JSON object"):
        population_arg(str(tmp_path / "list.json"))


def test_calibration_command_fits_the_knobs_it_is_given(tmp_path, capsys):
    # --knobs picks the fitted knobs by name (default: KNOBS), among them the height
    # drift that the default fit leaves out; the others keep the base's values.
    assert knobs_arg(None) == KNOBS == knobs_arg([])
    drift = knobs_arg(["height_drift_range"])[0]
    assert drift.field == "height_drift_range" and drift not in KNOBS
    for k in knobs_arg(["wait_prob_range", "margin_range"]):
        lo, hi = getattr(k.set(PopulationConfig(), k.high), k.field)
        assert hi - lo == pytest.approx(2 * k.half_width) and k not in KNOBS
    (tie,) = knobs_arg(["flaw_correlation"])  # a scalar knob: the field itself
    assert tie.set(PopulationConfig(), 0.4).flaw_correlation == 0.4 and tie.high < 1.0
    argv = ["--out", str(tmp_path), "--seeds", "4", "--participants", "2", "--trials", "1"]
    argv += ["--workers", "1", "--max-evals", "3", "--no-progress"]
    assert main([*argv, "--knobs", "height_drift_range", "speed_median"]) == 0
    res = json.loads((tmp_path / "result.json").read_text())
    assert set(res["x"]) == {"height_drift_range", "speed_median"}
    assert res["settings"]["knobs"] == ["height_drift_range", "speed_median"]
    assert res["config"]["lapse_median"] == PopulationConfig().lapse_median
    for bad in (["speed"], ["speed_median", "speed_median"]):
        with pytest.raises(InvalidArgumentError, match="knobs must be distinct names"):
            knobs_arg(bad)


def test_a_calibration_for_another_world_flies_it_and_keeps_its_draws_apart(tmp_path, capsys):
    # --env-config: the draws are flown in that world and cached under their own keys;
    # the default world's keys are those of caches made before the option existed.
    still = {"physics": {"initial_random": 0.0}}
    assert fly_draw(None, seed=5, **TINY, env_config=still) != fly_draw(None, seed=5, **TINY)
    plain = Evaluator(tmp_path, [1], 2, 1, 30.0)
    other = Evaluator(tmp_path, [1], 2, 1, 30.0, env_config=still)
    cfg = PopulationConfig().to_dict()
    assert plain._path(cfg, 1) != other._path(cfg, 1)
    key = json.dumps([cfg, 1, 2, 1, 30.0], sort_keys=True)
    assert plain._path(cfg, 1).stem == hashlib.sha1(key.encode()).hexdigest()
    argv = ["--out", str(tmp_path / "c"), "--check", "--seeds", "4", "--participants", "2"]
    argv += ["--trials", "1", "--workers", "1"]
    assert main([*argv, "--env-config", json.dumps(still)]) == 0
    out = json.loads((tmp_path / "c" / "check.json").read_text())
    assert out["settings"]["env_config"] == still
    for bad, message in [("[1]", "expected a JSON object"), ("{x", "not JSON"),
                         ('{"physics": {"bogus": 1}}', "bogus")]:  # fmt: skip
        with pytest.raises(SystemExit):
            main([*argv, "--env-config", bad])
        assert message in capsys.readouterr().err


def test_a_calibration_for_a_shorter_crossing_lays_its_fields_over_every_preset(tmp_path, capsys):
    # --layout '{"finish_x": 32}': every env's line 2 m nearer; draws cached apart.
    from sasc.operators.trial_env import trial_core

    shorter = {"finish_x": 32.0}
    assert fly_draw(None, seed=5, **TINY, layout=shorter) != fly_draw(None, seed=5, **TINY)
    for key in TARGETS:
        assert json.loads(trial_core(key, None, shorter).layout_json)["finish_x"] == 32.0
    cfg = PopulationConfig().to_dict()
    plain = Evaluator(tmp_path, [1], 2, 1, 30.0)
    assert Evaluator(tmp_path, [1], 2, 1, 30.0, layout=shorter)._path(cfg, 1) != plain._path(cfg, 1)
    argv = ["--out", str(tmp_path / "c"), "--check", "--seeds", "4", "--participants", "2"]
    argv += ["--trials", "1", "--workers", "1"]
    assert main([*argv, "--layout", json.dumps(shorter)]) == 0
    assert json.loads((tmp_path / "c" / "check.json").read_text())["settings"]["layout"] == shorter
    bad_layouts = [
        ('{"finish_x": 99}', "--layout (over the open preset)"),
        ('{"finish_x": 1}', "finish"),
        ("[2]", "expected a JSON object"),
    ]
    for bad, message in bad_layouts:
        with pytest.raises(SystemExit):
            main([*argv, "--layout", bad])
        assert message in capsys.readouterr().err
