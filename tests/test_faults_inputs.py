"""Regression tests of the input faults found by fuzzing (issue #13, failures 1, 2, 3, 7).

Each test failed on main before the fix: the inputs were accepted (or aborted the
process). Allocation aborts are checked in a child process, so that a regression
kills the child, not the test run.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from sasc import _sasc
from sasc.control import default_model
from sasc.envs import LanderEnv
from sasc.errors import InvalidArgumentError, LayoutError, ModelFormatError

OPEN = _sasc.preset_layout("open")
LIMITS = _sasc.limits()


@pytest.fixture(scope="module")
def model():
    return default_model("open")


@pytest.fixture
def env():
    e = LanderEnv("open")
    e.reset(seed=3)
    return e


# ----------------------------------------------------------------------------- failure 1


@pytest.mark.parametrize(
    "state, argument",
    [
        ([6, 10, 0, 1e300, 0, 0], "vx, vy"),
        ([6, 10, 1e300, 0, 0, 0], "theta"),
        ([6, 10, 0, 0, 2e4, 0], "vx, vy"),  # outside the observation space
        ([6, 10, 0, 0, 0, -2e4], "omega"),
    ],
)
def test_absurd_initial_state_is_refused_naming_the_component(env, state, argument):
    before = env.core.state.copy()
    with pytest.raises(InvalidArgumentError, match=argument):
        env.reset(seed=1, options={"initial_state": state})
    np.testing.assert_array_equal(env.core.state, before)


def test_initial_state_limits_are_the_observation_space(env):
    high = env.observation_space.high
    assert high[3] == high[4] == np.float32(LIMITS["max_speed"])
    assert high[5] == np.float32(LIMITS["max_angular_speed"])
    obs, _ = env.reset(seed=1, options={"initial_state": [6, 10, 3.0, 100.0, -50.0, 9.0]})
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize(
    "config, argument",
    [
        ({"physics": {"gravity": 1e300}}, "gravity"),
        ({"physics": {"main_engine_power": -1.0}}, "main_engine_power"),
        ({"physics": {"wind_power": 1e9}}, "wind_power"),
        ({"reward": {"crash": 1e300}}, "reward"),
    ],
)
def test_absurd_physics_config_is_refused(config, argument):
    with pytest.raises(InvalidArgumentError, match=argument):
        LanderEnv("open", config=config)


# ----------------------------------------------------------------------------- failure 2


def _context(radius):
    return {
        "ground_y": 1.0,
        "bounds": np.array([0.0, 40.0, 0.0, 20.0]),
        "obstacles": np.array([[12.0, 5.0, radius, 0.0, 0.0]]),
    }


def test_negative_obstacle_radius_in_the_controller_is_refused(model):
    ctl = _sasc.SafetyController(model)
    x, u_h = np.array([10.0, 5.0, 0.0, 1.0, 0.0, 0.0]), np.zeros(2)
    assert ctl.decide(x, _context(1.5), u_h)["mode"] == "replaced"
    for bad in (-1.5, 0.0, 1e300):
        with pytest.raises(InvalidArgumentError, match=r"obstacles\[0\]\.radius"):
            ctl.decide(x, _context(bad), u_h)
        with pytest.raises(InvalidArgumentError, match="radius"):
            ctl.autonomy(x, _context(bad))


def test_disordered_context_bounds_are_refused(model):
    ctl = _sasc.SafetyController(model)
    ctx = _context(1.5)
    ctx["bounds"] = np.array([40.0, 0.0, 0.0, 20.0])
    with pytest.raises(InvalidArgumentError, match="context.bounds"):
        ctl.decide(np.array([10.0, 5.0, 0, 0, 0, 0]), ctx, np.zeros(2))


# ----------------------------------------------------------------------------- failure 3

_ABORTS = {
    "batch": "from sasc import _sasc; _sasc.BatchLander(_sasc.preset_layout('open'), 10**7, 0)",
    "record": "from sasc import _sasc; _sasc.LanderCore(_sasc.preset_layout('open'))"
    ".record_start(2**62)",
    # `sasc study run --option max_time_s=1e8` reached record_start and aborted.
    "study_time": "from sasc import _sasc; from sasc.operators.episode import max_steps; "
    "_sasc.LanderCore(_sasc.preset_layout('open')).record_start(max_steps(1e8))",
}


@pytest.mark.parametrize("case", sorted(_ABORTS))
def test_huge_allocations_raise_instead_of_aborting(case):
    code = (
        "import sys\n"
        "from sasc.errors import InvalidArgumentError\n"
        f"try:\n    {_ABORTS[case]}\n"
        "except InvalidArgumentError as e:\n    print('refused:', e); sys.exit(0)\n"
        "sys.exit(3)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, (r.returncode, r.stdout, r.stderr[-2000:])
    assert "refused:" in r.stdout and ("`n`" in r.stdout or "`max_steps`" in r.stdout)
    assert "panic" not in r.stderr.lower()


def test_the_study_default_trial_time_fits_the_record_limit():
    from sasc.operators.episode import max_steps

    _sasc.LanderCore(OPEN).record_start(max_steps(60.0))


# ----------------------------------------------------------------------------- failure 7


@pytest.mark.parametrize(
    "action",
    [
        np.array(["2020-01-01", "2020-01-02"], dtype="datetime64[D]"),
        ["0.5", "0.1"],
        np.array(["0.5", "0.1"]),
        [1 + 2j, 0],
        np.array([0.5 + 0j, 0j]),
        [None, 0.0],
        {"main": 1.0},
    ],
    ids=["datetime64", "str-list", "str-array", "complex-list", "complex-array", "none", "dict"],
)
def test_non_real_actions_are_refused_and_state_unchanged(env, action):
    before = env.core.state.copy()
    t = env.core.time
    with pytest.raises(InvalidArgumentError, match="action"):
        env.step(action)
    np.testing.assert_array_equal(env.core.state, before)
    assert env.core.time == t


def test_real_actions_of_every_real_dtype_still_work(env):
    for a in ([0, 1], [True, False], np.array([1, 0], dtype=np.uint8), (0.5, -0.5)):
        env.step(a)


@pytest.mark.parametrize(
    "option, argument",
    [("w_theta", 1e300), ("search_window", float("nan")), ("barrier_weight", 1e7)],
)
def test_absurd_controller_options_are_refused_naming_them(model, option, argument):
    with pytest.raises(InvalidArgumentError, match=option):
        _sasc.SafetyController(model, **{option: argument})


def test_model_dt_and_terms_are_checked_on_load(model):
    good = json.loads(model.to_json())
    for key, value, match in [
        ("dt", 1e-300, "`dt`"),
        ("dt", 1e6, "`dt`"),
        ("terms", good["terms"][::-1], "terms"),
        ("terms", good["terms"][:-1], "terms"),
    ]:
        with pytest.raises(ModelFormatError, match=match):
            _sasc.KoopmanModel.from_json(json.dumps({**good, key: value}))
    with pytest.raises(InvalidArgumentError, match="`dt`"):
        _sasc.Edmd(dt=1e-300)


def test_misspelt_env_config_keys_are_refused():
    for config, key in [
        ({"physics": {"gravty": -5.0}}, "gravty"),
        ({"phisics": {}}, "phisics"),
        ({"reward": {"sucess": 1.0}}, "sucess"),
    ]:
        with pytest.raises(InvalidArgumentError, match=f"unknown field `{key}`"):
            LanderEnv("open", config=config)


def test_misspelt_layout_keys_and_far_bounds_are_refused():
    d = json.loads(OPEN)
    with pytest.raises(LayoutError, match="unknown field `obstacels`"):
        _sasc.validate_layout(json.dumps({**d, "obstacels": []}))
    with pytest.raises(LayoutError, match="max_coord"):
        _sasc.validate_layout(json.dumps({**d, "bounds": [0.0, 1e300, 0.0, 20.0]}))


def test_non_number_ground_y_names_what_it_got(model):
    ctl = _sasc.SafetyController(model)
    ctx = {**_context(1.5), "ground_y": "low"}
    with pytest.raises(InvalidArgumentError, match="got 'low'"):
        ctl.decide(np.array([10.0, 5.0, 0, 0, 0, 0]), ctx, np.zeros(2))
