"""Run-directory storage: atomic files, torn rows, operator states, metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sasc.errors import InvalidArgumentError
from sasc.study import storage as st
from sasc.study.protocol import build_protocol


def _traj(n=4, k=1):
    t = np.arange(n + 1) * 0.5
    states = np.zeros((n + 1, 6))
    states[:, 0] = [0, 3, 3, 3, 6][: n + 1]
    states[:, 1] = [0, 4, 4, 4, 8][: n + 1]
    states[-1, 2] = math.radians(-200.0)  # wraps to 160 deg
    states[-1, 3:5] = [3.0, 4.0]
    obs = np.full((n + 1, k, 5), np.nan)
    if k:
        obs[:, 0, :3] = [10.0, 0.0, 2.0]
    return {
        "t": t,
        "states": states,
        "u_h": np.zeros((n, 2)),
        "u_a": np.zeros((n, 2)),
        "u": np.zeros((n, 2)),
        "mode": np.array([0, 1, 2, 2][:n], dtype=np.int8),
        "obstacles": obs,
    }


def test_trial_metrics_by_hand():
    m = st.trial_metrics(_traj(), "success", clearance=[3.0, 1.5])
    assert set(m) == set(st.RECORD_COLUMNS)
    assert m["success"] == 1 and m["n_steps"] == 4
    assert m["path_length"] == pytest.approx(10.0)  # 5 + 0 + 0 + 5
    assert m["trial_time"] == pytest.approx(2.0)
    assert m["final_speed"] == pytest.approx(5.0)
    assert m["final_heading_deg"] == pytest.approx(160.0)
    assert m["min_clearance"] == 1.5  # the env's per-step clearance, as given
    assert (m["frac_accepted"], m["frac_blocked"], m["frac_replaced"]) == (0.25, 0.25, 0.5)
    assert st.trial_metrics(_traj(), "crash_ground", clearance=[3.0])["success"] == 0
    # With obstacles the clearance cannot be recomputed from the stored hull centre.
    with pytest.raises(InvalidArgumentError, match="clearance"):
        st.trial_metrics(_traj(), "success")
    with pytest.raises(InvalidArgumentError, match="NaN"):
        st.trial_metrics(_traj(), "success", clearance=[np.nan])


def test_min_clearance_is_the_envs_from_the_hull_outline():
    # The study's figure is the core's per-step clearance (hull outline to surface),
    # below the hull centre's distance to the surface by at least the hull's half-size.
    from sasc.operators import SimulatedOperator, make_participant
    from sasc.operators.trial import fly_layout, trial_core

    core = trial_core("passage")
    _, traj = fly_layout(core, SimulatedOperator(make_participant(0, 0)), 3, 8.0)
    clearance = traj.pop("clearance")
    m = st.trial_metrics(traj, "timeout", clearance=clearance)
    assert m["min_clearance"] == float(clearance.min())
    obs, pos = traj["obstacles"], traj["states"][:, None, :2]
    centre = np.nanmin(np.hypot(*(pos - obs[:, :, :2]).transpose(2, 0, 1)) - obs[:, :, 2])
    assert m["min_clearance"] < centre


def test_no_obstacles_and_no_steps():
    tr = _traj(n=1, k=0)
    tr["obstacles"] = np.zeros((2, 0, 5))
    m = st.trial_metrics(tr, "out_of_bounds")
    assert m["min_clearance"] == math.inf and m["n_steps"] == 1
    tr0 = {**_traj(n=1), "t": np.zeros(1), "states": np.zeros((1, 6))}
    tr0.update(u_h=np.zeros((0, 2)), u_a=np.zeros((0, 2)), u=np.zeros((0, 2)))
    tr0.update(mode=np.zeros(0, np.int8), obstacles=np.zeros((1, 0, 5)))
    m0 = st.trial_metrics(tr0, "crash_ground")
    assert m0["frac_accepted"] == 0.0 and m0["path_length"] == 0.0


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("states", np.zeros((5, 5)), "states"),
        ("u", np.zeros((3, 2)), "u"),
        ("mode", np.array([0, 1, 3, 0]), "mode"),
        ("obstacles", np.zeros((5, 4)), "obstacles"),
        ("t", np.zeros((5, 1)), "'t'"),
    ],
)
def test_bad_trajectory_is_rejected(key, value, match):
    tr = _traj()
    tr[key] = value
    with pytest.raises(ValueError, match=match):
        st.validate_trajectory(tr)


def _row(spec, traj):
    return {**spec.to_dict(), **st.trial_metrics(traj, "success", clearance=[1.0])}


def test_store_load_iter_roundtrip(tmp_path):
    specs = build_protocol(n_participants=2, trials_per_cell=2, envs=("open", "moving")).trials()
    st.init_run(tmp_path, {"a": 1})
    for i, s in enumerate(specs[:5]):
        st.store_trial(tmp_path, _row(s, _traj()), _traj(), {"i": i})
    rows = st.load_trials(tmp_path)
    assert [r["trial_id"] for r in rows] == [s.trial_id for s in specs[:5]]
    assert rows[0]["seed"] == specs[0].seed and isinstance(rows[0]["path_length"], float)
    tr = st.load_trajectory(tmp_path, specs[0].trial_id)
    assert tr["mode"].dtype == np.int8
    np.testing.assert_array_equal(tr["states"], _traj()["states"])
    env0 = specs[0].env
    got = list(st.iter_trajectories(tmp_path, env=env0, participant=specs[0].participant))
    assert got and all(r["env"] == env0 for r, _ in got)
    assert list(st.iter_trajectories(tmp_path, outcome="crash_ground")) == []
    assert len(list(st.iter_trajectories(tmp_path, filter=lambda r: r["trial"] == 0))) >= 1
    with pytest.raises(FileNotFoundError):
        st.load_trajectory(tmp_path, "p09-open-user-00")


def test_torn_row_and_missing_trajectory_are_not_done(tmp_path):
    specs = build_protocol(n_participants=2, trials_per_cell=1).trials()
    st.init_run(tmp_path, {})
    for s in specs[:3]:
        st.store_trial(tmp_path, _row(s, _traj()), _traj(), {})
    with open(tmp_path / st.TRIALS_FILE, "ab") as f:
        f.write(b"p01-open-user-00,1,B,op")  # a kill in the middle of a write
    assert len(st.load_trials(tmp_path)) == 3
    st.trajectory_path(tmp_path, specs[2].trial_id).unlink()
    assert len(st.load_trials(tmp_path)) == 2
    kept = st.repair_run(tmp_path)
    assert [r["trial_id"] for r in kept] == [s.trial_id for s in specs[:2]]
    assert (tmp_path / st.TRIALS_FILE).read_bytes().endswith(b"\n")
    assert len((tmp_path / st.TRIALS_FILE).read_text().splitlines()) == 3


def test_operator_state_keeps_previous(tmp_path):
    st.init_run(tmp_path, {})
    assert st.load_operator_state(tmp_path, 0) is None
    assert st.load_operator_state(tmp_path, 0, -1) is None
    st.save_operator_state(tmp_path, 0, 0, "a", {"n": 1})
    st.save_operator_state(tmp_path, 0, 1, "b", {"n": 2})
    assert st.load_operator_state(tmp_path, 0) == {"n": 2}
    assert st.load_operator_state(tmp_path, 0, 1) == {"n": 2}
    assert st.load_operator_state(tmp_path, 0, 0) == {"n": 1}
    st.save_operator_state(tmp_path, 0, 1, "b", {"n": 2})  # rewrite of the same trial
    assert st.load_operator_state(tmp_path, 0, 0) == {"n": 1}
    with pytest.raises(st.StorageError, match="position"):
        st.load_operator_state(tmp_path, 0, 5)


def test_config_mismatch_is_refused(tmp_path):
    st.init_run(tmp_path, {"seed": 1, "envs": ["open"], "created_with": "x"})
    st.init_run(tmp_path, {"seed": 1, "envs": ("open",), "created_with": "y"})
    with pytest.raises(st.ConfigMismatchError, match="seed: stored 1, requested 2"):
        st.init_run(tmp_path, {"seed": 2, "envs": ["open"]})


def test_bad_rows_are_rejected(tmp_path):
    spec = build_protocol(n_participants=2, trials_per_cell=1).trials()[0]
    row = _row(spec, _traj())
    with pytest.raises(ValueError, match="missing columns"):
        st.format_row({k: v for k, v in row.items() if k != "n_steps"})
    with pytest.raises(ValueError, match="unknown columns"):
        st.format_row({**row, "extra": 1})
    with pytest.raises(ValueError, match="must not contain"):
        st.format_row({**row, "outcome": "a,b"})
    with pytest.raises(ValueError, match="JSON"):
        st.store_trial(tmp_path, row, _traj(), {"x": object()})


def test_atomic_write_leaves_no_temp_files(tmp_path):
    st.atomic_write_json(tmp_path / "a.json", {"x": [1, 2]})
    st.atomic_write_json(tmp_path / "a.json", {"x": [3]})
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]
