"""The top edge's own barrier (`top_scale`): its default, the paper's, and what it does in
a low world."""

from __future__ import annotations

import pytest
from bench_cells import crashes_with_and_without
from sasc._sasc import SafetyController
from sasc.bench import CONFIGS
from sasc.control.models import default_model


def test_top_barrier_default_is_wider_than_the_sides_and_off_in_the_paper():
    model = default_model("passage")
    config = SafetyController(model).config
    assert (config["top_scale"], config["edge_scale"]) == (6.0, 4.0)
    assert SafetyController(model, preset="paper").config["top_scale"] == 0.0
    with pytest.raises(ValueError, match="top_scale"):
        SafetyController(model, top_scale=-1.0)


@pytest.mark.slow
def test_top_barrier_keeps_the_autonomy_under_a_crossing_circle_in_a_low_world(monkeypatch):
    # Development seeds 2 and 6, `box2d-moving` (10 m between ground and top), the
    # autonomy alone: with the sides' 4 m at the top the climb over a circle crossing at
    # the lander's height stops halfway, in its path; with 6 m the lander passes under it.
    monkeypatch.setitem(CONFIGS, "top-4", {"top_scale": 4.0})
    wide, narrow = crashes_with_and_without("box2d-moving", "autonomy", "top-4", (2, 6))
    assert wide <= 1 and narrow >= 3, (wide, narrow)
