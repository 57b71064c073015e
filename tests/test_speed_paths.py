"""The study's fast paths change no result: the fused Rust stepping
(``LanderCore.step_record``) flies bit for bit the flight of the two-crossing loop,
and a study stored through them (worker-side npz encoding, one fsync per trial) has
the same ``trials.csv`` and trajectory bytes as one flown by the reference loop and
stored the plain way (every file fsynced, encoded in the parent)."""

from __future__ import annotations

import numpy as np
import pytest
import sasc.operators.trial as trial_mod
from reference_loop import fly_layout_reference
from sasc.errors import StateError
from sasc.operators import SimulatedOperator, make_participant
from sasc.operators.episode import fly_layout
from sasc.operators.trial_env import trial_controller, trial_core
from sasc.study import storage as st
from sasc.study.runner import run_study, study_config


@pytest.mark.parametrize(
    "env,paradigm,seed", [("open", "user", 4), ("moving", "shared", 4), ("passage", "shared", 3)]
)
def test_fused_loop_is_bit_identical_to_the_reference(env, paradigm, seed):
    outs = []
    for fly_fn in (fly_layout_reference, fly_layout):
        op = SimulatedOperator(make_participant(seed, 0))
        ctrl = trial_controller(env) if paradigm == "shared" else None
        outcome, traj = fly_fn(trial_core(env), op, seed, 12.0, ctrl)
        outs.append((outcome, traj, op.get_state()))
    (o_ref, ref, s_ref), (o_new, new, s_new) = outs
    assert o_new == o_ref
    assert s_new == s_ref  # the operator learnt the same from the same transitions
    assert list(new) == list(ref)
    for k in ref:
        assert new[k].dtype == ref[k].dtype and new[k].shape == ref[k].shape, k
        assert np.array_equal(new[k], ref[k], equal_nan=True), k
    if paradigm == "shared":
        assert ref["mode"].size and not np.isnan(ref["u_a"]).all()


def test_step_record_refuses_misuse():
    core = trial_core("open")
    core.reset(1)
    with pytest.raises(ValueError, match="max_steps"):
        core.record_start(0)
    core.record_start(1)
    core.step_record(0.0, 0.0)
    with pytest.raises(StateError, match="full"):
        core.step_record(0.0, 0.0)
    rec = core.record_finish()
    assert rec["states"].shape == (2, 6) and rec["mode"].dtype == np.int8
    assert np.isnan(rec["u_a"]).all() and rec["obstacles"].shape[0] == 2


def _plain_store_trial(run_dir, row, traj, operator_state):
    # The storage path before the speed work: every file fsynced, npz written here.
    st.save_trajectory(run_dir, row["trial_id"], traj)
    st.save_operator_state(
        run_dir, row["participant"], row["position"], row["trial_id"], operator_state
    )
    st.append_row(run_dir, row)


def test_fast_study_stores_the_same_bytes(tmp_path, monkeypatch):
    config = study_config(n_participants=2, trials_per_cell=1, options={"max_time_s": 15.0})
    run_study(tmp_path / "fast", config, executor="serial", progress=False)

    import sasc.study.runner as runner_mod

    def plain_run_one(trial_fn, spec, state, cfg):
        return trial_fn(spec, state, cfg)

    monkeypatch.setattr(trial_mod, "fly_layout", fly_layout_reference)
    monkeypatch.setattr(runner_mod, "store_trial", _plain_store_trial)
    monkeypatch.setattr(runner_mod, "_run_one", plain_run_one)
    run_study(tmp_path / "plain", config, executor="serial", progress=False)

    fast, plain = tmp_path / "fast", tmp_path / "plain"
    assert (fast / "trials.csv").read_bytes() == (plain / "trials.csv").read_bytes()
    rows = st.load_trials(fast)
    assert len(rows) == 12
    for r in rows:
        a = st.trajectory_path(fast, r["trial_id"]).read_bytes()
        b = st.trajectory_path(plain, r["trial_id"]).read_bytes()
        assert a == b, r["trial_id"]
    for p in (0, 1):
        assert st.load_operator_state(fast, p) == st.load_operator_state(plain, p)
