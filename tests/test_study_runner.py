"""Runner bookkeeping (not flight): reproducibility, resume after a real kill, refusals.

Uses ``synthetic_study.synthetic_trial`` (tests/synthetic_study.py), a deterministic
trial function that draws outcomes from the trial seed and a practice-count operator state.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import sasc
from sasc.study import storage as st
from sasc.study.runner import TrialFunctionError, run_study, study_config

SYNTH = "synthetic_study:synthetic_trial"


def _config(**kw):
    base = dict(n_participants=4, trials_per_cell=2, envs=("open", "passage"), trial_fn=SYNTH)
    base.update(kw)
    return study_config(**base)


def _snapshot(run_dir: Path) -> dict:
    """Everything a run stores, for exact comparison."""
    out = {"trials.csv": (run_dir / "trials.csv").read_bytes()}
    for p in sorted((run_dir / "operators").glob("*.json")):
        out[p.name] = st.load_operator_state(run_dir, int(p.stem[1:]))
    for row in st.load_trials(run_dir):
        tr = st.load_trajectory(run_dir, row["trial_id"])
        out[row["trial_id"]] = {k: v.tobytes() for k, v in tr.items()}
    return out


def bad_record_trial(spec, state, config):
    """A trial function that forgets columns."""
    return {"outcome": "success"}, {}, {}


def failing_trial(spec, state, config):
    """A trial function that fails on one trial."""
    if spec.position == 1:
        raise RuntimeError("boom")
    from synthetic_study import synthetic_trial

    return synthetic_trial(spec, state, config)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    res = run_study(d, _config(), executor="serial", progress=False)
    assert (res.n_total, res.n_run, res.n_skipped) == (32, 32, 0)
    return d


def test_worker_count_does_not_change_results(reference, tmp_path):
    res = run_study(tmp_path, _config(), workers=2, progress=False)
    assert res.n_run == 32
    assert _snapshot(tmp_path) == _snapshot(reference)


def test_rows_follow_protocol_and_learning_state(reference):
    rows = st.load_trials(reference)
    assert len(rows) == 32 and len({r["trial_id"] for r in rows}) == 32
    assert [(r["participant"], r["position"]) for r in rows] == sorted(
        (p, i) for p in range(4) for i in range(8)
    )
    # The operator state after the last trial counts each env's practice.
    for p in range(4):
        assert st.load_operator_state(reference, p) == {"practice": {"open": 4, "passage": 4}}
    assert sorted(r["group"] for r in rows).count("A") == 16


def test_resume_after_a_real_kill_gives_identical_results(reference, tmp_path):
    src = str(Path(sasc.__file__).resolve().parent.parent)
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    cmd = [
        sys.executable, "-m", "sasc.cli", "study", "run", "--out", str(tmp_path),
        "--participants", "4", "--trials", "2", "--envs", "open", "passage",
        "--trial-fn", SYNTH, "--workers", "2", "--no-progress",
        "--option", "synthetic_delay_s=0.1",
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL)
    csv = tmp_path / "trials.csv"
    deadline = time.monotonic() + 120
    n = 0
    while time.monotonic() < deadline and proc.poll() is None:
        n = len(csv.read_text().splitlines()) - 1 if csv.exists() else 0
        if n >= 6:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the study finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # the study process and its workers
    proc.wait()
    stored = len(st.load_trials(tmp_path))
    assert 6 <= stored < 32
    # The delay option is part of the config, so resume with the same config.
    res = run_study(tmp_path, None, progress=False, workers=2)
    assert res.n_skipped == stored and res.n_run == 32 - stored
    snap = _snapshot(tmp_path)
    ref = _snapshot(reference)
    # Same trials, byte for byte (the delay option changes config only, not results).
    assert snap == ref


def test_resume_when_operator_file_is_ahead_of_rows(reference, tmp_path):
    run_study(tmp_path, _config(), executor="serial", progress=False)
    # Simulate a kill after the trajectory and operator state of a trial were written
    # but before its row: drop the last row of participant 2, and leave a torn line.
    rows = st.load_trials(tmp_path)
    last = max((r for r in rows if r["participant"] == 2), key=lambda r: r["position"])
    keep = [r for r in rows if r["trial_id"] != last["trial_id"]]
    text = ",".join(st.TRIAL_COLUMNS) + "\n" + "".join(st.format_row(r) for r in keep)
    (tmp_path / "trials.csv").write_text(text + "p03-open-us")
    res = run_study(tmp_path, _config(), executor="serial", progress=False)
    assert (res.n_skipped, res.n_run) == (31, 1)
    assert _snapshot(tmp_path) == _snapshot(reference)


def test_same_seed_same_results_other_seed_differs(reference, tmp_path):
    run_study(tmp_path, _config(seed=1), executor="serial", progress=False)
    a = [r["seed"] for r in st.load_trials(reference)]
    b = [r["seed"] for r in st.load_trials(tmp_path)]
    assert a != b


def test_config_mismatch_is_refused(reference):
    with pytest.raises(st.ConfigMismatchError, match="n_participants"):
        run_study(reference, _config(n_participants=6), executor="serial", progress=False)


def test_missing_trial_function_is_named(tmp_path):
    config = study_config(n_participants=2, trials_per_cell=1, trial_fn="sasc.no_such:run_trial")
    with pytest.raises(TrialFunctionError, match="sasc.no_such:run_trial"):
        run_study(tmp_path, config, progress=False)
    assert not (tmp_path / "config.json").exists()


def test_bad_record_and_failing_trial_are_reported(tmp_path):
    with pytest.raises(TrialFunctionError, match="record must have exactly the keys"):
        run_study(tmp_path / "a", _config(), trial_fn=bad_record_trial, executor="serial",
                  progress=False)  # fmt: skip
    with pytest.raises(TrialFunctionError, match=r"trial p\d\d-\w+-\w+-01 failed: .*boom"):
        run_study(tmp_path / "b", _config(), trial_fn=failing_trial, workers=2, progress=False)
    # Trials stored before the failure stay stored and are resumable.
    assert all(r["position"] == 0 for r in st.load_trials(tmp_path / "b"))


def test_ray_executor_missing_is_a_clear_error(tmp_path):
    pytest.importorskip("numpy")
    try:
        import ray  # noqa: F401

        pytest.skip("ray is installed")
    except ImportError:
        pass
    with pytest.raises(RuntimeError, match=r'pip install "sasc\[ray\]"'):
        run_study(tmp_path, _config(), executor="ray", progress=False)


def test_trajectories_are_complete(reference):
    for row, tr in st.iter_trajectories(reference, paradigm="shared"):
        assert tr["states"].shape == (row["n_steps"] + 1, 6)
        assert np.isfinite(tr["states"]).all()


def test_ray_executor_on_a_local_cluster_gives_identical_results(reference, tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        run_study(tmp_path, _config(), executor="ray", progress=False)
    finally:
        ray.shutdown()
    assert _snapshot(tmp_path) == _snapshot(reference)
