"""A study run round-trips through a Minari dataset and trains a policy."""

from __future__ import annotations

import numpy as np
import pytest

minari = pytest.importorskip("minari")

from sasc.cli import main  # noqa: E402
from sasc.data.minari_export import INFO_KEYS, ReplayMismatchError, demonstrations, to_minari  # noqa: E402
from sasc.study import storage  # noqa: E402
from sasc.study.runner import run_study, study_config  # noqa: E402


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """Two participants, one real trial per cell in the passage (8 s limit)."""
    d = tmp_path_factory.mktemp("run")
    config = study_config(2, 1, ("passage",), seed=3, options={"max_time_s": 8})
    run_study(d, config, executor="serial", progress=False)
    return d


@pytest.fixture()
def datasets(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    return tmp_path / "minari"


def test_cli_writes_a_dataset_that_minari_loads_with_the_recorded_steps(run_dir, datasets, capsys):
    meta = {"--author": "A. Researcher", "--author-email": "a@lab.example",
            "--code-permalink": "https://example.org/sasc",
            "--description": "two trials"}  # fmt: skip
    argv = ["data", "to-minari", str(run_dir), "--dataset-id", "sasc/passage-shared-v0"]
    assert main([*argv, *(x for kv in meta.items() for x in kv)]) == 0
    assert "episodes" in capsys.readouterr().out
    ds = minari.load_dataset("sasc/passage-shared-v0")
    for flag, value in meta.items():  # Minari's metadata, as given (authors as a set)
        assert ds.storage.metadata[flag[2:].replace("-", "_")] in (value, {value}), flag
    assert ds.storage.metadata["eval_env_spec"] == ds.storage.metadata["env_spec"]
    rows = [r for r in storage.load_trials(run_dir) if r["paradigm"] == "shared"]
    assert ds.total_episodes == len(rows) == 2
    assert ds.spec.env_spec.id == "sasc/LanderPassage-v0"
    for ep, row in zip(ds.iterate_episodes(), rows, strict=True):
        traj = storage.load_trajectory(run_dir, row["trial_id"])
        n = row["n_steps"]
        np.testing.assert_array_equal(ep.observations, traj["states"].astype(np.float32))
        np.testing.assert_array_equal(ep.actions, traj["u"].astype(np.float32))
        assert len(ep.rewards) == n and np.isfinite(ep.rewards).all()
        assert ep.terminations[-1] == (row["outcome"] != "timeout")
        assert ep.truncations[-1] == (row["outcome"] == "timeout")
        assert not ep.terminations[:-1].any()
        assert set(INFO_KEYS) <= set(ep.infos)
        assert np.isnan(ep.infos["u_h"][0]).all() and ep.infos["mode"][0] == -1
        np.testing.assert_array_equal(ep.infos["mode"][1:], traj["mode"])
        np.testing.assert_array_equal(ep.infos["u_h"][1:], traj["u_h"])
        # The file's own rewards and ends, not a replay's.
        np.testing.assert_array_equal(ep.rewards, traj["rewards"])
        np.testing.assert_array_equal(ep.terminations, traj["terminations"])
        np.testing.assert_array_equal(ep.truncations, traj["truncations"])
    # The stored rewards are the env's: the terminal reward of a crash or success.
    last = [ep.rewards[-1] for ep in ds.iterate_episodes()]
    for r, row in zip(last, rows, strict=True):
        if row["outcome"] == "success":
            assert r > 50
        elif row["outcome"] != "timeout":
            assert r < -50


def test_a_minari_dataset_trains_a_policy(run_dir, datasets):
    pytest.importorskip("torch")
    from sasc.imitation.train import TrainConfig, train_policy

    to_minari(run_dir, "sasc/passage-all-v0", paradigm=None)
    demos = demonstrations("sasc/passage-all-v0", "passage")
    assert len(demos) == sum(r["n_steps"] for r in storage.load_trials(run_dir))
    result = train_policy(demos, TrainConfig(epochs=3, val_fraction=0.0), progress=False)
    assert result.policy.act(demos.states[0]).shape == (2,)
    losses = [h["train_loss"] for h in result.history]
    assert losses[-1] < losses[0]


def _old_format_run(run_dir, dest, tamper=False):
    """``run_dir`` as written before trajectory files held rewards and episode ends."""
    storage.init_run(dest, storage.load_config(run_dir))
    for row, traj in storage.iter_trajectories(run_dir):
        old = {k: v for k, v in traj.items() if k not in storage.STEP_KEYS}
        if tamper:
            old["u"][0] = -old["u"][0] + 0.5  # not what was flown
        storage.store_trial(dest, row, old, None)
    return dest


def test_old_runs_without_stored_rewards_are_replayed_to_the_same_dataset(
    run_dir, datasets, tmp_path
):
    old = _old_format_run(run_dir, tmp_path / "old")
    new_ds = to_minari(run_dir, "sasc/passage-new-v0", paradigm=None)
    old_ds = to_minari(old, "sasc/passage-old-v0", paradigm=None)
    pairs = zip(new_ds.iterate_episodes(), old_ds.iterate_episodes(), strict=True)
    for a, b in pairs:
        np.testing.assert_array_equal(a.rewards, b.rewards)
        np.testing.assert_array_equal(a.terminations, b.terminations)
        np.testing.assert_array_equal(a.truncations, b.truncations)
        np.testing.assert_array_equal(a.infos["outcome_code"][-1], b.infos["outcome_code"][-1])


def test_tampered_trajectories_and_bad_arguments_are_refused(run_dir, datasets, tmp_path):
    with pytest.raises(ValueError, match="env"):
        to_minari(run_dir, "sasc/x-v0", env="open")
    row = storage.load_trials(run_dir)[0]
    traj = storage.load_trajectory(run_dir, row["trial_id"])
    for key in storage.STEP_KEYS:  # an old file: the export replays it
        del traj[key]
    traj["u"][0] = -traj["u"][0] + 0.5  # not what was flown
    bad = tmp_path / "bad"
    storage.init_run(bad, storage.load_config(run_dir))
    storage.store_trial(bad, row, traj, None)
    with pytest.raises(ReplayMismatchError, match=row["trial_id"]):
        to_minari(bad, "sasc/bad-v0", paradigm=None)


@pytest.fixture(scope="module")
def open_run(tmp_path_factory):
    """Two skilled participants in the open world: every trial a success (30 s limit)."""
    from sasc.operators.simulated import OperatorParams

    skilled = OperatorParams(
        overgain=1.0, motor_noise=0.0, bang_bang=0.0, lapse_rate=0.0, anticipation=1.0
    ).to_dict()
    d = tmp_path_factory.mktemp("open-run")
    options = {"max_time_s": 30, "participants": [skilled, skilled]}
    run_study(d, study_config(2, 1, ("open",), seed=3, options=options), executor="serial")
    assert {r["outcome"] for r in storage.load_trials(d)} == {"success"}
    return d


def test_il_train_learns_from_a_minari_dataset(open_run, datasets, tmp_path, capsys):
    pytest.importorskip("torch")
    from sasc.imitation import ILPolicy

    assert main(["data", "to-minari", str(open_run), "--dataset-id", "sasc/open-shared-v0"]) == 0
    out = tmp_path / "out"
    args = ["il", "train", "--dataset", "sasc/open-shared-v0", "--out", str(out)]
    assert main([*args, "--epochs", "2", "--seed", "1", "--quiet"]) == 0
    assert "sasc/open-shared-v0 (open): 2 demonstrations" in capsys.readouterr().out
    stem = out / "il" / "policy-open"
    assert stem.with_suffix(".mlp.json").exists()
    meta = ILPolicy.load(stem).metadata
    assert meta["filters"] == {"minari": "sasc/open-shared-v0", "outcome": "success"}
    shared = [r for r in storage.load_trials(open_run) if r["paradigm"] == "shared"]
    assert meta["n_train_steps"] + meta["n_val_steps"] == sum(r["n_steps"] for r in shared)


def test_il_train_refuses_bad_dataset_arguments(run_dir, open_run, datasets, tmp_path, capsys):
    out = ["--out", str(tmp_path / "out")]
    assert main(["il", "train", "--dataset", "sasc/none-v0", *out]) == 2
    assert "no Minari dataset 'sasc/none-v0'" in capsys.readouterr().err
    assert main(["il", "train", str(open_run), "--dataset", "sasc/none-v0", *out]) == 2
    assert "one of them" in capsys.readouterr().err
    assert main(["il", "train", "--dataset", "sasc/none-v0"]) == 2
    assert "--out: required" in capsys.readouterr().err
    assert main(["il", "train", str(open_run), *out]) == 2
    assert "--out: only with --dataset" in capsys.readouterr().err
    # The passage run has no successful shared trial.
    to_minari(run_dir, "sasc/passage-failures-v0")
    assert main(["il", "train", "--dataset", "sasc/passage-failures-v0", *out, "--quiet"]) == 2
    assert "no successful episode" in capsys.readouterr().err


def test_a_dataset_records_the_world_its_run_was_flown_in(datasets, tmp_path):
    # A run flown with --option env_kwargs='{"config": ...}' gives a dataset whose env
    # spec carries that config, so recover_environment() rebuilds the run's world.
    still = {"physics": {"initial_random": 0.0, "dispersion": False}}
    d = tmp_path / "still"
    options = {"max_time_s": 2, "env_kwargs": {"config": still}}
    run_study(d, study_config(2, 1, ("open",), seed=3, options=options), executor="serial")
    ds = to_minari(d, "sasc/open-still-v0", paradigm="user")
    assert ds.spec.env_spec.kwargs["config"] == still
    env = minari.load_dataset("sasc/open-still-v0").recover_environment()
    try:
        env.reset(seed=1)
        obs, *_ = env.step(np.array([0.5, 0.0], dtype=np.float32))
        assert abs(obs[3]) < 1e-6  # no push, no dispersion: no sideways speed
    finally:
        env.close()
