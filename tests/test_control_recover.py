"""The recoverability predicate (``recover``): unsafe exactly when the
autonomy's backup, taking over after the action that would be applied, can
no longer keep the hull clear; a slow upright leg touch-down stays allowed."""

from __future__ import annotations

import numpy as np
import pytest
from sasc import InvalidArgumentError
from sasc._sasc import SafetyController
from sasc.control import default_model

# Only the recoverability check: every fixed limit and look-ahead off.
ONLY = {
    "obstacle_clearance": None,
    "ground_distance": None,
    "edge_distance": None,
    "tilt": None,
    "edge_tilt": None,
    "lookahead": None,
    "obstacle_lookahead": None,
}
FREE = {"ground_y": 1.0, "bounds": np.array([0.0, 40.0, 0.0, 20.0]), "obstacles": np.zeros((0, 5))}


@pytest.fixture(scope="module")
def ctrl() -> SafetyController:
    return SafetyController(default_model("open"), recover=0.2, **ONLY)


def test_off_by_default_and_validated():
    m = default_model("open")
    assert SafetyController(m).config["recover"] is None
    with pytest.raises(InvalidArgumentError, match="recover_margin"):
        SafetyController(m, recover=0.2, recover_margin=-1.0)
    with pytest.raises(InvalidArgumentError, match="recover"):
        SafetyController(m, recover=9.0)


def test_hovering_in_free_space_is_recoverable(ctrl):
    d = ctrl.decide(np.array([20.0, 10.0, 0.0, 0.0, 0.0, 0.0]), FREE, [0.2, 0.0])
    assert d["mode"] != "replaced"


def test_diving_at_the_ground_is_not(ctrl):
    # 3.5 m above ground, falling at 6 m/s, engines cut by the operator.
    d = ctrl.decide(np.array([20.0, 4.5, 0.0, 0.0, -6.0, 0.0]), FREE, [-1.0, 0.0])
    assert (d["mode"], d["reason"]) == ("replaced", "unrecoverable_ground")


def test_a_crossing_obstacle_is_seen_before_the_fixed_limits_would(ctrl):
    # An obstacle 5 m away closing at 4 m/s: statically clear by far.
    ctx = {**FREE, "obstacles": np.array([[25.5, 10.0, 1.0, -4.0, 0.0]])}
    x = np.array([20.0, 10.0, 0.0, 0.0, 0.0, 0.0])
    static = SafetyController(default_model("open"), **{**ONLY, "obstacle_clearance": 0.4})
    assert static.decide(x, ctx, [0.2, 0.0])["mode"] != "replaced"
    assert ctrl.decide(x, ctx, [0.2, 0.0])["reason"] == "unrecoverable_obstacle"
    # the same obstacle moving away is no threat
    away = {**FREE, "obstacles": np.array([[25.5, 10.0, 1.0, 4.0, 0.0]])}
    assert ctrl.decide(x, away, [0.2, 0.0])["mode"] != "replaced"


def test_a_slow_upright_touch_down_is_a_landing(ctrl):
    # Feet 0.15 m above ground, sinking at 0.3 m/s, upright, some throttle.
    x = np.array([20.0, 1.0 + 0.71 + 0.15, 0.0, 0.0, -0.3, 0.0])
    assert ctrl.decide(x, FREE, [0.2, 0.0])["mode"] != "replaced"
    # engines cut there, the legs meet the ground too fast: the hull follows
    assert ctrl.decide(x, FREE, [-1.0, 0.0])["reason"] == "unrecoverable_ground"
