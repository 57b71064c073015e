"""The obstacle dodge through the Python API: its retreat out of a walled gap
(`dodge_retreat`), its standoff from static obstacles, its ground limit in a low world."""

from __future__ import annotations

import numpy as np
import pytest
from bench_cells import cell_crashes, crashes_with_and_without
from sasc._sasc import SafetyController
from sasc.control.models import default_model

# The random layout `random-1`: a 3.8 m gap between two static circles at x = 24, and a
# circle coming along the gap at 3.6 m/s.
GAP = {
    "ground_y": 1.0,
    "bounds": np.array([0.0, 40.0, 0.0, 20.0]),
    "obstacles": np.array(
        [[24.0, 2.86, 5.7, 0.0, 0.0], [24.0, 16.48, 4.13, 0.0, 0.0], [31.0, 10.46, 1.3, -3.6, 0.0]]
    ),
}


def test_dodge_retreat_is_on_by_default_off_in_the_paper_and_changes_a_walled_gap():
    model = default_model("passage")
    retreat = SafetyController(model)
    assert retreat.config["dodge_retreat"] is True
    assert SafetyController(model, preset="paper").config["dodge_retreat"] is False
    x = np.array([24.0, 10.46, 0.0, 0.0, 0.0, 0.0])
    plain = SafetyController(model, dodge_retreat=False).autonomy(x, GAP)
    u = retreat.autonomy(x, GAP)
    # The plain dodge only works the main engine (up or down, into a wall); the retreat
    # also fires a side engine to tilt towards the way the circle goes.
    assert plain[1] == 0.0 and abs(u[1]) > 0.5, (plain, u)


@pytest.mark.slow
def test_dodge_retreat_keeps_the_scripted_pilot_out_of_the_gaps_crossing_circle():
    # Development seed 7 (benchmark cell random-1 / pilot): the spawner sends each circle
    # at the lander's height, often while it is in the gap, where neither vertical dodge
    # is free; backing out ahead of the circle avoids most of those crashes.
    with_retreat, without = crashes_with_and_without("random-1", "pilot", "no-retreat", (7,))
    assert with_retreat <= 1 and without >= 3, (with_retreat, without)


def test_dodge_standoff_is_on_by_default_off_in_the_paper():
    model = default_model("passage")
    assert SafetyController(model).config["dodge_standoff"] == 0.5
    assert SafetyController(model, preset="paper").config["dodge_standoff"] == 0.0
    with pytest.raises(ValueError, match="dodge_standoff"):
        SafetyController(model, dodge_standoff=float("nan"))


@pytest.mark.slow
def test_dodge_standoff_keeps_the_adversary_off_the_gaps_lower_wall():
    # Development seeds 2 and 5 (benchmark cell random-1 / adversarial): pushed onto the
    # gap's lower wall, a lander whose backup only braked sank along its flank into it;
    # moving straight off the wall the rescue is certified.
    with_standoff, without = crashes_with_and_without(
        "random-1", "adversarial", "no-standoff", (2, 5)
    )
    assert with_standoff <= 1 and without >= 3, (with_standoff, without)


@pytest.mark.slow
def test_dodge_under_a_circle_crossing_a_low_world():
    # Development seed 15, `box2d-moving` (10 m between ground and top; a circle at the
    # lander's height): the dodge may go down to 3 m above the ground (sac::DODGE_GROUND).
    # With 4 m, down and up were both barred, the shift stopped short in the circle's
    # path: 2 crashes of the autonomy alone and 2 of the population in 10 episodes each.
    ops = ("autonomy", "population")
    crashes = [cell_crashes("box2d-moving", op, "shared:sasc", 10, 15) for op in ops]
    assert crashes == [0, 0], crashes


# The random layout `random-0` (generator seed 0): a gap between a circle sunk into the
# ground and one hanging from the top.
LOW_GAP = {
    "ground_y": 1.0,
    "bounds": np.array([0.0, 40.0, 0.0, 20.0]),
    "obstacles": np.array(
        [[16.4097, 3.5128, 2.9723, 0.0, 0.0], [16.4097, 16.5797, 6.7481, 0.0, 0.0]]
    ),
}


def test_rescue_standoff_is_off_by_default_and_changes_only_the_rescue():
    model = default_model("passage")
    for preset in ("default", "paper"):
        assert SafetyController(model, preset=preset).config["rescue_standoff"] == 0.0
    for bad in (float("nan"), -1.0):
        with pytest.raises(ValueError, match="rescue_standoff"):
            SafetyController(model, rescue_standoff=bad)
    plain, wide = SafetyController(model), SafetyController(model, rescue_standoff=1.0)
    # A lander low beside the sunk circle, drifting at it at 1 m/s (benchmark seed 3,
    # a bang-bang pilot, 1.0 m from it): unsafe, and the rescue stands off sooner.
    near = np.array([12.02, 2.21, 0.0, 1.05, -0.52, 0.43])
    a, b = plain.decide(near, LOW_GAP, np.zeros(2)), wide.decide(near, LOW_GAP, np.zeros(2))
    assert a["mode"] == b["mode"] == "replaced"
    assert not np.allclose(a["u_a"], b["u_a"])
    # Far from both circles (safe: accepted or blocked) the decision is as before.
    free = np.array([6.0, 9.0, 0.0, 1.0, 0.0, 0.0])
    for u_h in ([0.3, 0.0], [0.3, -0.6]):
        a = plain.decide(free, LOW_GAP, np.array(u_h))
        b = wide.decide(free, LOW_GAP, np.array(u_h))
        assert a["mode"] == b["mode"] and a["mode"] in ("accepted", "blocked")
        assert np.array_equal(a["u"], b["u"]) and np.array_equal(a["u_a"], b["u_a"])
