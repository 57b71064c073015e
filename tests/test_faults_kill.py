"""Fault injection: a study killed (SIGKILL) at random points resumes byte-identically.

The kill points are drawn from a development seed: after a random number of stored
rows plus a random sub-trial delay, so kills land between and inside the writes of
a trial (trajectory, operator state, row). After every kill the run is resumed by
the same command; at the end every data file equals the uninterrupted run's.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import sasc
from sasc.study import storage as st
from sasc.study.runner import run_study, study_config

SYNTH = "sasc.study.synthetic:synthetic_trial"
DEV_SEED = 13  # development seed (< 100): the kill schedule
N_KILLS = 3
N_TRIALS = 16


def _files(run_dir: Path) -> dict[str, bytes]:
    out = {"trials.csv": (run_dir / "trials.csv").read_bytes()}
    for sub in (st.TRAJ_DIR, st.OPERATORS_DIR):
        for p in sorted((run_dir / sub).iterdir()):
            out[f"{sub}/{p.name}"] = p.read_bytes()
    return out


def _rows(run_dir: Path) -> int:
    try:
        return max(0, (run_dir / "trials.csv").read_bytes().count(b"\n") - 1)
    except FileNotFoundError:
        return 0


def test_random_kills_then_resume_give_identical_files(tmp_path):
    ref = tmp_path / "ref"
    cfg = study_config(
        n_participants=2, trials_per_cell=2, envs=("open", "passage"), trial_fn=SYNTH,
        options={"synthetic_delay_s": 0.03},
    )  # fmt: skip
    run_study(ref, cfg, executor="serial", progress=False)

    run = tmp_path / "run"
    src = str(Path(sasc.__file__).resolve().parent.parent)
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    # The runner alone (what `sasc study run` calls), without the CLI's report imports.
    child = (
        "import json, sys\n"
        "from sasc.study.runner import run_study\n"
        "run_study(sys.argv[1], json.loads(sys.argv[2]), executor='serial', progress=False)\n"
    )
    cmd = [sys.executable, "-c", child, str(run), json.dumps(cfg)]
    rng = np.random.default_rng(DEV_SEED)
    kills = 0
    for _ in range(N_KILLS):
        target = _rows(run) + int(rng.integers(1, 5))
        extra = float(rng.uniform(0.0, 0.03))
        proc = subprocess.Popen(
            cmd, env=env, start_new_session=True,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        deadline = time.monotonic() + 120
        while proc.poll() is None and _rows(run) < target and time.monotonic() < deadline:
            time.sleep(0.002)
        time.sleep(extra)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            kills += 1
        proc.wait()
    assert kills >= 2, "the study finished before it could be killed"
    assert _rows(run) < N_TRIALS
    res = run_study(run, None, executor="serial", progress=False)  # as the CLI, no report
    assert res.n_skipped + res.n_run == N_TRIALS and res.n_skipped > 0
    assert _files(run) == _files(ref)
    assert not list(run.rglob("*.tmp"))
