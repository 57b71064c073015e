"""Every extension class pickles (through its JSON state or constructor
arguments), and the copy decides and steps exactly like the original; the
paper preset is one named configuration and "off" is None."""

from __future__ import annotations

import copy
import multiprocessing as mp
import pickle

import gymnasium as gym
import numpy as np
import pytest
from sasc import InvalidArgumentError
from sasc._sasc import BatchLander, KoopmanModel, LanderCore, SafetyController, preset_layout
from sasc.control import SharedControl, default_model
from sasc.operators.trial import shared_options

CTX = {
    "ground_y": 1.0,
    "bounds": np.array([0.0, 40.0, 0.0, 20.0]),
    "obstacles": np.array([[12.0, 9.0, 1.2, -3.0, 0.0], [9.0, 5.0, 1.5, 0.0, 0.0]]),
}


def _states(n: int, seed: int) -> np.ndarray:
    r = np.random.default_rng(seed)
    lo, hi = [4, 3, -0.5, -3, -3, -1], [16, 15, 0.5, 3, 2, 1]
    return r.uniform(lo, hi, size=(n, 6))


def _decisions(c: SafetyController, xs: np.ndarray) -> list:
    uh = np.tile([0.6, -0.7], (len(xs), 1))
    d = c.decide_batch(xs, CTX, uh)
    return [d["u"].tolist(), d["u_a"].tolist(), d["mode"].tolist(), d["reason"]]


def _decide_in_child(c: SafetyController, xs: np.ndarray) -> list:
    return _decisions(c, xs)


@pytest.fixture(scope="module")
def model() -> KoopmanModel:
    return default_model("moving")


def test_model_round_trips_bit_exactly(model):
    back = pickle.loads(pickle.dumps(model))
    assert isinstance(back, KoopmanModel) and back.to_json() == model.to_json()
    assert copy.deepcopy(model).to_json() == model.to_json()


@pytest.mark.parametrize("preset", [None, "paper"])
def test_controller_copy_decides_identically(model, preset):
    c = SafetyController(model, preset=preset, tilt=0.5, lookahead=None)
    xs = _states(40, 3)
    for back in (pickle.loads(pickle.dumps(c)), copy.deepcopy(c)):
        assert back.config == c.config and back.preset == c.preset
        assert _decisions(back, xs) == _decisions(c, xs)


def test_controller_pickles_into_another_process(model):
    c = SafetyController(model, obstacle_lookahead=0.8)
    xs = _states(10, 4)
    with mp.get_context("spawn").Pool(1) as pool:
        got = pool.apply(_decide_in_child, (c, xs))
    assert got == _decisions(c, xs)


def test_cores_copy_as_fresh_episodes_that_step_identically():
    core = LanderCore(preset_layout("moving"))
    back = pickle.loads(pickle.dumps(core))
    assert back.layout_json == core.layout_json
    a, b = core.reset(11), back.reset(11)
    np.testing.assert_array_equal(a[0], b[0])
    for k in range(30):
        main, side = np.sin(0.3 * k), np.cos(0.2 * k)
        act = np.array([main, side])
        sa, sb = core.step(act), back.step(act)
        np.testing.assert_array_equal(sa[0], sb[0])
    batch = BatchLander(preset_layout("open"), 3, 5, None, 50)
    twin = copy.deepcopy(batch)
    np.testing.assert_array_equal(batch.reset(2), twin.reset(2))
    acts = np.tile([0.5, 0.0], (3, 1))
    for _ in range(60):  # past the time limit: auto-reset streams agree too
        np.testing.assert_array_equal(batch.step(acts)[0], twin.step(acts)[0])


def test_mlp_policy_round_trips():
    torch = pytest.importorskip("torch")
    from sasc.imitation.export import to_rust
    from sasc.imitation.policy import BCNet, ILPolicy, PolicyConfig

    torch.manual_seed(0)
    rust = to_rust(ILPolicy(BCNet(PolicyConfig()), PolicyConfig()))
    back = pickle.loads(pickle.dumps(rust))
    xs = _states(50, 5)
    np.testing.assert_array_equal(back.logits(xs), rust.logits(xs))


def test_shared_control_takes_a_custom_model(model):
    env = SharedControl(gym.make("sasc/LanderMovingObstacles-v0"), model=model)
    assert env.model.to_json() == model.to_json()
    env.reset(seed=3)
    assert env.step(np.array([0.5, 0.0]))[4]["mode"] in ("accepted", "blocked", "replaced")


def test_paper_preset_is_the_papers_method(model):
    c = SafetyController(model, preset="paper")
    cfg = c.config
    assert SafetyController.presets() == ["default", "paper"]
    assert (cfg["w_theta"], cfg["w_vx"], cfg["w_vy"], cfg["w_omega"]) == (15, 1, 1, 10)
    assert cfg["obstacle_distance"] == 1.5 and cfg["lookahead"] is None
    for off in ("obstacle_clearance", "ground_distance", "edge_distance", "tilt", "edge_tilt"):
        assert cfg[off] is None
    assert (cfg["ground_scale"], cfg["edge_scale"], cfg["hull"]) == (0, 0, False)
    assert cfg["nominal"] == "hover"
    # options lay over a preset; the default preset is the library's defaults
    assert SafetyController(model, preset="paper", tilt=0.6).config["tilt"] == 0.6
    assert SafetyController(model, preset="default").config == SafetyController(model).config
    with pytest.raises(InvalidArgumentError, match="preset"):
        SafetyController(model, preset="textbook")
    # only the obstacle distance makes the state unsafe
    far = {**CTX, "obstacles": np.zeros((0, 5))}
    tilted = np.array([10.0, 1.5, 1.0, 0.0, -4.0, 0.0])
    assert c.decide(tilted, far, [1.0, 0.0])["mode"] != "replaced"
    near = np.array([12.0, 11.5, 0.0, 0.0, 0.0, 0.0])
    assert c.decide(near, CTX, [1.0, 0.0])["reason"] == "obstacle_near"


def test_lookaheads_can_be_switched_off(model):
    off = SafetyController(model, lookahead=None, obstacle_lookahead=None)
    assert off.config["lookahead"] is None and off.config["obstacle_lookahead"] is None
    zero = SafetyController(model, lookahead=0, obstacle_lookahead=0)
    xs = _states(20, 6)
    assert _decisions(off, xs) == _decisions(zero, xs)


def test_study_option_preset_reaches_the_controller():
    assert shared_options({"preset": "paper"}) == {"preset": "paper"}
    both = shared_options({"preset": "paper", "shared_kwargs": {"tilt": 0.5}})
    assert both == {"preset": "paper", "tilt": 0.5}
    assert shared_options({}) == {}
    env = SharedControl(gym.make("LunarLanderContinuous-v3"), preset="paper")
    assert env.controller.preset == "paper"
    assert env.controller.config["edge_scale"] == 0  # the env's defaults stay off
