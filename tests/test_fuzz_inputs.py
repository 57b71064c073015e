"""Fuzzing kept as tests: hostile actions, states, contexts, layouts, configs, files.

Every call either works (finite results inside the documented spaces) or raises a
:class:`sasc.errors.SascError` naming the argument; the env is unchanged after a
refused action; damaged files raise an error naming the file. Never another
exception type, a panic, a hang or a NaN. ``derandomize`` keeps the examples the
same on every run (1600 examples in total).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from sasc import _sasc
from sasc.control import default_model
from sasc.envs import LanderEnv
from sasc.errors import InvalidArgumentError, LayoutError, ModelFormatError, StateError
from sasc.study import storage as sto
from sasc.study.runner import run_study, study_config

FUZZ = settings(
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
OPEN = json.loads(_sasc.preset_layout("open"))
PASSAGE = json.loads(_sasc.preset_layout("passage"))

any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
# width=32: every value is exact in both float32 and float64 arrays (hypothesis refuses
# elements a float32 array would round).
ordinary = st.floats(-1.5, 1.5, width=32)

actions = st.one_of(
    hnp.arrays(st.sampled_from([np.float32, np.float64]), 2, elements=ordinary),
    hnp.arrays(np.float64, 2, elements=any_float),
    hnp.arrays(np.float64, st.integers(0, 4), elements=ordinary),
    hnp.arrays(np.float64, (2, 1), elements=ordinary),
    st.lists(st.one_of(any_float, st.integers(-3, 3), st.booleans()), min_size=0, max_size=3),
    st.lists(st.complex_numbers(max_magnitude=2), min_size=2, max_size=2),
    st.lists(st.text(max_size=4), min_size=2, max_size=2),
    st.just(np.array(["2020-01-01", "2020-01-02"], dtype="datetime64[D]")),
    st.none(),
    st.dictionaries(st.text(max_size=3), ordinary, max_size=2),
)

states = st.tuples(
    st.one_of(st.floats(1, 39), any_float),
    st.one_of(st.floats(2.5, 19.5), any_float),
    st.one_of(st.floats(-3.2, 3.2), any_float),
    st.one_of(st.floats(-50, 50), any_float),
    st.one_of(st.floats(-50, 50), any_float),
    st.one_of(st.floats(-20, 20), any_float),
)


@st.composite
def contexts(draw):
    k = draw(st.integers(0, 3))
    row = st.tuples(
        st.floats(-5, 45), st.floats(-5, 25), st.one_of(st.floats(-2, 5), any_float),
        st.floats(-5, 5), st.one_of(st.just(0.0), any_float),
    )  # fmt: skip
    obstacles = np.array(draw(st.lists(row, min_size=k, max_size=k)), dtype=float).reshape(k, 5)
    four = st.lists(any_float, min_size=4, max_size=4)
    bounds = np.array(draw(st.one_of(st.just([0.0, 40.0, 0.0, 20.0]), four)))
    ground = draw(st.one_of(st.just(1.0), any_float, st.text(max_size=2)))
    return {"ground_y": ground, "bounds": bounds, "obstacles": obstacles}


def _mutations(base: dict):
    """A JSON object with one field replaced by a hostile value or a misspelt key."""
    keys = sorted(base)
    hostile = st.one_of(any_float, st.lists(any_float, max_size=5), st.text(max_size=3), st.none())

    @st.composite
    def build(draw):
        d = json.loads(json.dumps(base))
        key = draw(st.sampled_from(keys))
        how = draw(st.integers(0, 2))
        if how == 0:
            d[key] = draw(hostile)
        elif how == 1:
            d[key + draw(st.sampled_from(["_", "s", "x"]))] = d.pop(key)
        elif isinstance(d[key], dict) and d[key]:
            sub = draw(st.sampled_from(sorted(d[key])))
            d[key][sub] = draw(hostile)
        elif isinstance(d[key], list) and d[key]:
            d[key][draw(st.integers(0, len(d[key]) - 1))] = draw(hostile)
        return d

    return build()


def _finite_obs(obs) -> None:
    assert obs.shape == (6,) and np.all(np.isfinite(obs))


def _fly_a_little(env, action, steps: int = 5) -> None:
    """A few steps with a fixed action: observations and rewards stay finite."""
    for _ in range(steps):
        obs, reward, term, _, _ = env.step(np.array(action))
        _finite_obs(obs)
        assert math.isfinite(reward)
        if term:
            break


# ----------------------------------------------------------------------------- env


@pytest.fixture(scope="module")
def env():
    return LanderEnv("passage")


@settings(FUZZ, max_examples=400)
@given(seq=st.lists(actions, min_size=1, max_size=3), seed=st.integers(0, 99))
def test_fuzzed_actions_step_or_are_refused_cleanly(env, seq, seed):
    env.reset(seed=seed)
    for a in seq:
        before, t = env.core.state.copy(), env.core.time
        try:
            obs, reward, term, trunc, info = env.step(a)
        except InvalidArgumentError as e:
            assert "action" in str(e)
            np.testing.assert_array_equal(env.core.state, before)
            assert env.core.time == t
            continue
        except StateError:
            assert env.core.outcome is not None
            return
        _finite_obs(obs)
        assert math.isfinite(reward) and env.observation_space.contains(obs)


@settings(FUZZ, max_examples=300)
@given(s=states, seed=st.integers(0, 99))
def test_fuzzed_initial_states_start_inside_the_spaces_or_are_refused(env, s, seed):
    try:
        obs, _ = env.reset(seed=seed, options={"initial_state": list(s)})
    except InvalidArgumentError as e:
        assert "initial_state" in str(e)
        return
    assert env.observation_space.contains(obs)
    _fly_a_little(env, [1.0, 0.0])


@settings(FUZZ, max_examples=200)
@given(layout=_mutations(PASSAGE))
def test_fuzzed_layouts_validate_or_are_refused(layout):
    text = json.dumps(layout, allow_nan=True)
    try:
        core = _sasc.LanderCore(text)
    except (LayoutError, InvalidArgumentError):
        return
    core.reset(1)
    for _ in range(5):
        out = core.step(np.array([0.5, 0.0]))
        assert np.all(np.isfinite(out[0]))
        if out[2]:
            break


@settings(FUZZ, max_examples=200)
@given(cfg=_mutations({"physics": {"gravity": -10.0, "main_engine_power": 13.0,
                                   "wind_power": 15.0, "initial_random": 1000.0,
                                   "substeps": 1, "enable_wind": True},
                       "reward": {"crash": -100.0, "progress": 100.0}}))  # fmt: skip
def test_fuzzed_env_configs_build_or_are_refused(cfg):
    try:
        env = LanderEnv("open", config=cfg)
    except InvalidArgumentError as e:
        assert "config" in str(e)
        return
    obs, _ = env.reset(seed=5)
    _finite_obs(obs)
    _fly_a_little(env, [0.3, 0.0])


# ----------------------------------------------------------------------------- controller


@pytest.fixture(scope="module")
def controller():
    return _sasc.SafetyController(default_model("open"))


@settings(FUZZ, max_examples=200)
@given(ctx=contexts(), x=states, u_h=actions)
def test_fuzzed_contexts_decide_or_are_refused(controller, ctx, x, u_h):
    try:
        d = controller.decide(np.array(x, dtype=float), ctx, u_h)
    except InvalidArgumentError:
        return
    assert d["mode"] in ("accepted", "blocked", "replaced")
    assert np.all(np.isfinite(d["u"])) and np.all(np.abs(d["u"]) <= 1.0)


# ----------------------------------------------------------------------------- files


@pytest.fixture(scope="module")
def run_files(tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    cfg = study_config(
        n_participants=2, trials_per_cell=1, envs=("open",),
        trial_fn="synthetic_study:synthetic_trial",
    )  # fmt: skip
    run_study(run, cfg, executor="serial", progress=False)
    model = default_model("open").to_json().encode()
    return run, model


damage = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(
        st.just("flip"),
        st.lists(st.tuples(st.floats(0, 1), st.integers(0, 7)), min_size=1, max_size=8),
    ),
    st.tuples(st.just("insert"), st.tuples(st.floats(0, 1), st.binary(min_size=1, max_size=32))),
    st.tuples(st.just("prefix"), st.binary(min_size=1, max_size=4)),
)


def _damaged(data: bytes, how) -> bytes:
    kind, arg = how
    n = len(data)
    if kind == "truncate":
        return data[: int(arg * n)]
    if kind == "flip":
        b = bytearray(data)
        for pos, bit in arg:
            b[min(int(pos * n), n - 1)] ^= 1 << bit
        return bytes(b)
    if kind == "insert":
        i = int(arg[0] * n)
        return data[:i] + arg[1] + data[i:]
    return arg + data


@settings(FUZZ, max_examples=300)
@given(which=st.sampled_from(["trials", "config", "operator", "trajectory", "model"]), how=damage)
def test_fuzzed_file_damage_is_reported_naming_the_file(run_files, tmp_path_factory, which, how):
    run, model = run_files
    tid = sto.load_trials(run)[0]["trial_id"]
    paths = {
        "trials": run / sto.TRIALS_FILE,
        "config": run / sto.CONFIG_FILE,
        "operator": sto.operator_path(run, 0),
        "trajectory": sto.trajectory_path(run, tid),
    }
    loaders = {
        "trials": lambda: sto.load_trials(run),
        "config": lambda: sto.load_config(run),
        "operator": lambda: sto.load_operator_state(run, 0),
        "trajectory": lambda: sto.load_trajectory(run, tid),
    }
    if which == "model":
        try:
            _sasc.KoopmanModel.from_json(_damaged(model, how).decode("utf-8", "replace"))
        except ModelFormatError:
            pass
        return
    path = paths[which]
    good = path.read_bytes()
    path.write_bytes(_damaged(good, how))
    try:
        loaders[which]()
    except sto.CorruptFileError as e:
        assert e.path == path and str(path) in str(e)
    except sto.StorageError as e:  # a readable file whose content disagrees with the run
        assert str(path.name) in str(e)
    finally:
        path.write_bytes(good)
