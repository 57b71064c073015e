"""Regression tests of the storage faults (issue #13, failures 4, 5, 6), and fault injection.

Each regression test failed on main before the fix: an emptied table made the run
unrecoverable, damaged files gave tracebacks without the file name, a killed parent
left its workers running, temp files stayed, and two writers ran the same trials.

Fault injection: a study killed (SIGKILL) at random points resumes byte-identically.
The kill points are drawn from a development seed: after a random number of stored
rows plus a random sub-trial delay, so kills land between and inside the writes of a
trial (trajectory, operator state, row).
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
import pytest
import sasc
from sasc.study import storage as st
from sasc.study.runner import run_study, study_config

SYNTH = "synthetic_study:synthetic_trial"
N_TRIALS = 16
DEV_SEED = 13  # development seed (< 100): the kill schedule
N_KILLS = 3


def _config(**options):
    return study_config(
        n_participants=2, trials_per_cell=2, envs=("open", "passage"), trial_fn=SYNTH,
        options=options,
    )  # fmt: skip


def _files(run_dir: Path) -> dict[str, bytes]:
    """Every data file of a run (table, trajectories, operator states) as bytes."""
    out = {"trials.csv": (run_dir / "trials.csv").read_bytes()}
    for sub in (st.TRAJ_DIR, st.OPERATORS_DIR):
        for p in sorted((run_dir / sub).iterdir()):
            out[f"{sub}/{p.name}"] = p.read_bytes()
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    assert run_study(d, _config(), executor="serial", progress=False).n_run == N_TRIALS
    return d


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


# ----------------------------------------------------------------------------- failure 4


def test_emptied_trials_table_is_refused_without_rerun(reference, tmp_path):
    run = _copy(reference, tmp_path / "run")
    (run / "trials.csv").write_bytes(b"")
    traj_before = _files(run)
    with pytest.raises(st.CorruptFileError, match=r"trials\.csv.*no rows but 16 trajectory"):
        run_study(run, None, executor="serial", progress=False)
    assert (run / "trials.csv").read_bytes() == b""  # nothing appended, nothing rerun
    assert _files(run) == traj_before


def test_headerless_rows_are_repaired(reference, tmp_path):
    run = _copy(reference, tmp_path / "run")
    lines = (run / "trials.csv").read_bytes().splitlines(keepends=True)
    (run / "trials.csv").write_bytes(b"".join(lines[1:]))  # rows appended to an emptied file
    assert len(st.load_trials(run)) == N_TRIALS  # readers accept them
    res = run_study(run, None, executor="serial", progress=False)
    assert res.n_run == 0 and res.n_skipped == N_TRIALS
    assert _files(run) == _files(reference)


def test_empty_table_without_trajectories_is_repaired(tmp_path):
    st.init_run(tmp_path, _config())
    (tmp_path / "trials.csv").write_bytes(b"")
    st.repair_run(tmp_path)
    assert (tmp_path / "trials.csv").read_text().split(",")[0] == "trial_id"


def test_garbage_table_names_file_and_line(reference, tmp_path):
    run = _copy(reference, tmp_path / "run")
    text = (run / "trials.csv").read_text().splitlines()
    text[3] = text[3].replace(",", ";", 2)
    (run / "trials.csv").write_text("\n".join(text) + "\n")
    with pytest.raises(st.CorruptFileError, match=r"trials\.csv: line 4"):
        st.load_trials(run)
    (run / "trials.csv").write_bytes(b"\xff\xfe garbage\n")
    with pytest.raises(st.CorruptFileError, match="unexpected header|not UTF-8"):
        st.load_trials(run)


# ----------------------------------------------------------------------------- failure 5


def test_truncated_trajectory_names_the_file(reference, tmp_path, capsys):
    run = _copy(reference, tmp_path / "run")
    row = st.load_trials(run)[0]
    path = st.trajectory_path(run, row["trial_id"])
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(st.CorruptFileError, match=f"{path.name}.*truncated or damaged"):
        st.load_trajectory(run, row["trial_id"])
    for p in (run / st.TRAJ_DIR).iterdir():  # the report reads a few of them
        p.write_bytes(p.read_bytes()[:100])
    code, err = _cli(capsys, "study", "report", str(run))
    assert code == 2 and "truncated or damaged" in err, err[-2000:]


def test_truncated_config_names_the_file(reference, tmp_path, capsys):
    run = _copy(reference, tmp_path / "run")
    cfg = run / "config.json"
    cfg.write_bytes(cfg.read_bytes()[:40])
    with pytest.raises(st.CorruptFileError, match=r"config\.json: the study configuration"):
        st.load_config(run)
    code, err = _cli(capsys, "study", "run", "--out", str(run), "--no-progress")
    assert code == 2 and "config.json: the study configuration is not valid JSON" in err


def test_il_eval_does_not_ignore_a_truncated_config(reference, tmp_path):
    pytest.importorskip("torch")
    from sasc.imitation.evaluate import _run_options

    run = _copy(reference, tmp_path / "run")
    assert _run_options(run)["trial_fn"] == SYNTH
    (run / "config.json").write_text('{"n_participants": 2, "seed"')
    with pytest.raises(st.CorruptFileError, match="config.json"):
        _run_options(run)


def test_damaged_operator_state_names_the_file(reference, tmp_path):
    run = _copy(reference, tmp_path / "run")
    path = st.operator_path(run, 0)
    path.write_bytes(b'{"participant": 0, "pos')
    with pytest.raises(st.CorruptFileError, match=f"{path.name}: the operator state"):
        st.load_operator_state(run, 0)


def test_damaged_policy_files_name_the_file(tmp_path):
    pytest.importorskip("torch")
    from sasc.errors import ModelFormatError
    from sasc.imitation.export import export_mlp, load_mlp
    from sasc.imitation.policy import BCNet, ILPolicy, PolicyConfig

    cfg = PolicyConfig(hidden=(8,))
    policy = ILPolicy(net=BCNet(cfg), config=cfg)
    pt, js = policy.save(tmp_path / "pol")
    mlp = export_mlp(policy, tmp_path / "pol.mlp.json")
    load_mlp(mlp)
    ILPolicy.load(pt)
    cases = [
        (mlp, b"\xff\xfe\x00 not utf-8", load_mlp, "not UTF-8"),
        (mlp, mlp.read_bytes()[:50], load_mlp, "not valid JSON"),
        (js, b"\xc3\x28", ILPolicy.load, "not UTF-8"),
        (js, js.read_bytes()[:30], ILPolicy.load, "not valid JSON"),
        (pt, pt.read_bytes()[:100], ILPolicy.load, "truncated or damaged"),
    ]
    for path, data, load, problem in cases:
        good = path.read_bytes()
        path.write_bytes(data)
        with pytest.raises(ModelFormatError, match=f"{path.name}.*{problem}"):
            load(path if load is load_mlp else pt)
        path.write_bytes(good)


# ----------------------------------------------------------------------------- failure 6


def _cli(capsys, *args) -> tuple[int, str]:
    """``sasc`` in this process (errors must be a message and exit code 2, no traceback)."""
    from sasc.cli import main

    code = main(list(args))
    return code, capsys.readouterr().err


def _child(run: Path, cfg: dict, workers: int) -> list[str]:
    """A command running the study into ``run`` as `sasc study run` does, minus the report."""
    code = (
        "import json, sys\n"
        "from sasc.study.runner import run_study\n"
        "run_study(sys.argv[1], json.loads(sys.argv[2]), workers=int(sys.argv[3]), "
        "progress=False)\n"
    )
    return [sys.executable, "-c", code, str(run), json.dumps(cfg), str(workers)]


def _child_env() -> dict:
    src = str(Path(sasc.__file__).resolve().parent.parent)
    return {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}


def _children(pid: int) -> set[int]:
    """Pids whose parent is ``pid`` (Linux /proc)."""
    out = set()
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.add(int(d))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux")
def test_lock_refuses_second_writer_and_workers_die_with_a_killed_parent(reference, tmp_path):
    run = tmp_path / "run"
    cmd = _child(run, _config(synthetic_delay_s=0.15), workers=2)
    proc = subprocess.Popen(cmd, env=_child_env(), stdout=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if (run / "trials.csv").exists() and len(_children(proc.pid)) >= 3:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the study ended before the test could interfere"
    # A second writer is refused and told who holds the lock.
    with pytest.raises(st.RunLockedError, match=f"in use by process {proc.pid}"):
        run_study(run, None, executor="serial", progress=False)
    children = _children(proc.pid)  # two workers and the resource tracker
    assert len(children) >= 3
    (run / st.TRAJ_DIR / ".p00-open-user-00.npz.stale.tmp").write_bytes(b"torn")
    os.kill(proc.pid, signal.SIGKILL)  # the parent only, not its process group
    proc.wait()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(_alive(c) for c in children):
        time.sleep(0.05)
    assert not [c for c in children if _alive(c)], "children outlived their parent"
    # The dead writer's lock is taken over; its temp files are removed; same bytes.
    res = run_study(run, None, executor="serial", progress=False)
    assert res.n_skipped + res.n_run == N_TRIALS
    assert not list(run.rglob("*.tmp"))
    assert _files(run) == _files(reference)


# ----------------------------------------------------------------------------- fault injection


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
    env, cmd = _child_env(), _child(run, cfg, workers=1)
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
