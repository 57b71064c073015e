"""The shipped schemas describe what a study run stores, and the readers check them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sasc.data.schema import check_config, check_trajectory, check_trials, load_schema
from sasc.errors import InvalidArgumentError
from sasc.study import load_trials, storage
from sasc.study.runner import run_study, study_config

SYNTH = "synthetic_study:synthetic_trial"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    run_study(d, study_config(2, 1, ("open", "passage"), trial_fn=SYNTH), progress=False)
    return d


def test_trial_schema_names_exactly_the_stored_columns_in_order():
    schema = load_schema("trials")
    assert tuple(schema["properties"]) == storage.TRIAL_COLUMNS
    assert tuple(schema["required"]) == storage.TRIAL_COLUMNS
    assert tuple(load_schema("trajectory")["required"]) == storage.TRAJECTORY_KEYS


def test_a_run_passes_its_schemas(run_dir):
    rows = storage.load_trials(run_dir)
    check_trials(rows)
    check_config(storage.load_config(run_dir))
    for row in rows:
        check_trajectory(storage.load_trajectory(run_dir, row["trial_id"]), row["trial_id"])


def test_schema_violations_name_the_row_column_or_array(run_dir):
    row = dict(storage.load_trials(run_dir)[0])
    with pytest.raises(InvalidArgumentError, match="column 'env'"):
        check_trials([{**row, "env": "cave"}])
    with pytest.raises(InvalidArgumentError, match="frac_blocked"):
        check_trials([{**row, "frac_blocked": 1.5}])
    check_trials([{**row, "min_clearance": math.inf}])  # inf = no obstacle
    with pytest.raises(InvalidArgumentError, match="n_participants"):
        check_config({**storage.load_config(run_dir), "n_participants": 3})
    traj = storage.load_trajectory(run_dir, row["trial_id"])
    with pytest.raises(InvalidArgumentError, match="'u_h'"):
        check_trajectory({**traj, "u_h": traj["u_h"][:-1]})
    with pytest.raises(InvalidArgumentError, match="'mode'"):
        check_trajectory({**traj, "mode": traj["mode"].astype(np.float64)})


@pytest.mark.parametrize("kind", ["pandas", "polars"])
def test_load_trials_gives_typed_frames(run_dir, kind):
    lib = pytest.importorskip(kind)
    frame = load_trials(run_dir, as_=kind)
    rows = load_trials(run_dir)
    assert list(frame.columns) == list(storage.TRIAL_COLUMNS)
    assert len(frame) == len(rows) == 8
    if kind == "pandas":
        assert str(frame["seed"].dtype) == "int64" and str(frame["env"].dtype) == "category"
        assert str(frame["min_clearance"].dtype) == "float64"
        assert frame["trial_id"].tolist() == [r["trial_id"] for r in rows]
    else:
        assert frame.schema["seed"] == lib.Int64 and frame.schema["env"] == lib.Categorical
        assert frame["trial_id"].to_list() == [r["trial_id"] for r in rows]
    with pytest.raises(InvalidArgumentError, match="as_"):
        load_trials(run_dir, as_="arrow")
