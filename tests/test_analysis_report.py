"""Tables and the report on a small synthetic run directory written through storage."""

from __future__ import annotations

import json

import numpy as np
from sasc.analysis.report import write_report
from sasc.analysis.tables import fig4, table1, table2
from sasc.study import storage as st
from sasc.study.protocol import build_protocol
from sasc.study.runner import study_config


def _traj(length: float, steps: int = 3):
    states = np.zeros((steps + 1, 6))
    states[:, 0] = np.linspace(0.0, length, steps + 1)
    return {
        "t": np.arange(steps + 1) * 1.0,
        "states": states,
        "u_h": np.zeros((steps, 2)),
        "u_a": np.zeros((steps, 2)),
        "u": np.zeros((steps, 2)),
        "mode": np.zeros(steps, np.int8),
        "obstacles": np.zeros((steps + 1, 0, 5)),
    }


def _write_run(run_dir):
    """4 participants, 1 trial per cell, envs open/passage.

    Shared always succeeds (path length 10 in open, 20 in passage); user succeeds only
    in open and only for group B (path length 30). No user success in passage.
    """
    cfg = study_config(n_participants=4, trials_per_cell=1, envs=("open", "passage"))
    st.init_run(run_dir, cfg)
    protocol = build_protocol(4, 1, ("open", "passage"), 0)
    for spec in protocol.trials():
        if spec.paradigm == "shared":
            ok, length = True, 10.0 if spec.env == "open" else 20.0
        else:
            ok, length = spec.group == "B" and spec.env == "open", 30.0
        tr = _traj(length)
        rec = st.trial_metrics(tr, "success" if ok else "crash_ground")
        st.store_trial(run_dir, {**spec.to_dict(), **rec}, tr, {})
    return protocol


def test_tables_match_hand_computation(tmp_path):
    protocol = _write_run(tmp_path)
    rows = st.load_trials(tmp_path)
    envs = ("open", "passage")
    f = fig4(rows, envs)
    assert f["all"]["user"] == 2 / 8 and f["all"]["shared"] == 1.0
    assert f["per_env"]["open"]["user"] == 0.5 and f["per_env"]["passage"]["user"] == 0.0
    # Every participant: shared 1.0 vs user 0 or 0.5 -> 4 positive differences with ties.
    assert f["all"]["wilcoxon"]["n_nonzero"] == 4
    t1 = table1(rows, envs)
    assert t1["path_length"]["open"]["shared"] == {"n": 4, "mean": 10.0, "sd": 0.0}
    assert t1["path_length"]["open"]["user"]["mean"] == 30.0
    assert t1["path_length"]["passage"]["user"]["mean"] is None
    t2 = table2(rows, envs)
    assert t2["open"]["first"] == 0.0 and t2["open"]["second"] == 1.0
    # Complete separation of 2 vs 2 participants with ties only within groups.
    assert t2["open"]["mann_whitney"]["statistic"] == 0.0
    assert t2["passage"]["mann_whitney"]["pvalue"] == 1.0
    assert t2["all"]["n_first"] == len(protocol.group("A")) == 2


def test_report_has_paper_numbers_na_cells_and_figures(tmp_path):
    _write_run(tmp_path)
    (tmp_path / "il").mkdir()
    summary = {
        "per_env": {"passage": {"pi_il": {"success_rate": 0.2}, "pi_il_sc": {"success_rate": 1.0}}}
    }
    (tmp_path / "il" / "summary.json").write_text(json.dumps(summary))
    path = write_report(tmp_path)
    text = path.read_text()
    assert "38.5%" in text and "96.0%" in text  # the paper's Fig. 4 numbers
    assert "30.0 ± 2.4" in text  # paper Table 1, env 1 user path length
    assert "n/a (no successful trials)" in text
    assert "nan" not in text.lower()
    assert "## Imitation learning" in text and "pi_il_sc" in text
    for png in ("success_rates.png", "trajectories_open.png", "trajectories_passage.png"):
        assert (path.parent / png).stat().st_size > 1000
        assert png in text


def test_report_of_empty_run(tmp_path):
    st.init_run(tmp_path, study_config(n_participants=2, trials_per_cell=1))
    text = write_report(tmp_path).read_text()
    assert "No trials are stored yet" in text
    assert "## Imitation learning" not in text
