"""The study sweep: one resumable study per population seed, figures as mean +- sd."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sasc.cli import main
from sasc.errors import InvalidArgumentError
from sasc.study.storage import load_trials
from sasc.study.sweep import findings, run_sweep, seed_dir, summarise

SYNTH = "synthetic_study:synthetic_trial"
SMALL = {"n_participants": 4, "trials_per_cell": 2, "trial_fn": SYNTH, "workers": 1}


def test_sweep_writes_mean_sd_over_seeds_of_each_seed_figure(tmp_path):
    summary = run_sweep(tmp_path, [1, 2, 3], progress=False, **SMALL)
    assert summary["seeds"] == [1, 2, 3]
    for s in (1, 2, 3):
        assert len(load_trials(seed_dir(tmp_path, s))) == 4 * 3 * 2 * 2
    per = [summary["per_seed"][str(s)]["fig4"]["all"]["user"] for s in (1, 2, 3)]
    cell = summary["figures"]["fig4"]["all"]["user"]
    assert cell["n"] == 3
    assert cell["mean"] == pytest.approx(np.mean(per))
    assert cell["sd"] == pytest.approx(np.std(per, ddof=1))
    on_disk = json.loads((tmp_path / "sweep.json").read_text())
    assert on_disk["figures"] == summary["figures"]
    md = (tmp_path / "sweep.md").read_text()
    assert "Population seeds: 1 2 3 (3)" in md and "Table 1" in md and "Mann-Whitney" in md
    assert "23.6 ± 6.8" in md  # the paper's Table 1 user-only final speed, open


def test_sweep_resumes_and_refuses_another_protocol(tmp_path):
    first = run_sweep(tmp_path, [4, 5], progress=False, **SMALL)
    csv = seed_dir(tmp_path, 4) / "trials.csv"
    before = csv.read_bytes()
    again = run_sweep(tmp_path, [4, 5], progress=False, **SMALL)
    assert again["figures"] == first["figures"]
    assert csv.read_bytes() == before
    with pytest.raises(ValueError, match="trials_per_cell"):
        run_sweep(tmp_path, [4], progress=False, **{**SMALL, "trials_per_cell": 3})


def test_findings_count_only_seeds_where_the_figure_exists():
    envs = ("open",)
    base = _one_seed_summary()
    worse = json.loads(json.dumps(base))
    worse["fig4"]["open"]["p"] = 0.2
    worse["table1"]["trial_time"]["open"]["shared"] = None
    out = summarise({10: base, 11: worse}, envs)["findings"]
    assert out["fig4_shared_gt_user_open"]["holds"] == 1
    assert out["fig4_shared_gt_user_open"]["of"] == 2
    assert out["table1_shared_slower_open"] == {
        "statement": findings(envs)["table1_shared_slower_open"][0],
        "holds": 1,
        "of": 1,
        "per_seed": {"10": True, "11": None},
    }
    assert out["table2_verdict_open"]["holds"] == 2  # paper: p > 0.05, ours 0.3
    assert out["table1_shared_lands_slower_open"]["holds"] == 0  # shared 20 > user 10


@pytest.mark.parametrize("seeds", [[], [3, 3], [-1]])
def test_sweep_rejects_bad_seeds(tmp_path, seeds):
    with pytest.raises(InvalidArgumentError, match="seed"):
        run_sweep(tmp_path, seeds, progress=False, **SMALL)


def test_cli_sweep_real_flight_small(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["study", "sweep", "--seeds", "7", "8", "--out", str(out), "--participants", "2"]
    argv += ["--trials", "1", "--envs", "open", "--workers", "1", "--no-progress"]
    assert main(argv) == 0
    assert "sweep over 2 seeds" in capsys.readouterr().out
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["envs"] == ["open"]
    assert summary["config"]["trial_fn"] == "sasc.operators.trial:run_trial"
    assert main([*argv[:-1]]) == 0  # resumes (with progress shown)


def test_imitation_is_summarised_only_when_every_seed_has_it():
    envs = ("open",)
    base = _one_seed_summary()
    il = {"open": {"pi_il": {"success": 0.5}, "pi_il_sc": {"success": 0.9}}}
    il2 = {"open": {"pi_il": {"success": 0.7}, "pi_il_sc": {"success": 1.0}}}
    both = summarise({1: base, 2: _one_seed_summary()}, envs, {1: il, 2: il2})
    assert both["imitation"]["open"]["pi_il"]["success"]["mean"] == pytest.approx(0.6)
    assert both["imitation"]["open"]["pi_il_sc"]["success"]["sd"] == pytest.approx(0.0707, 1e-3)
    one = summarise({1: base, 2: _one_seed_summary()}, envs, {1: il})
    assert "imitation" not in one


def _one_seed_summary() -> dict:
    return {
        "fig4": {k: {"user": 0.4, "shared": 0.9, "p": 0.001} for k in ("all", "open")},
        "table2": {k: {"first": 0.6, "second": 0.7, "p": 0.3} for k in ("all", "open")},
        "table1": {
            m: {"open": {"user": 10.0, "shared": 20.0}}
            for m in ("path_length", "trial_time", "final_speed", "final_heading_deg")
        },
    }
