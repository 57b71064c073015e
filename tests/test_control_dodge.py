"""The obstacle dodge's opt-in retreat (`dodge_retreat`) through the Python API."""

from __future__ import annotations

import numpy as np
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


def test_dodge_retreat_is_off_by_default_and_changes_the_autonomy_in_a_walled_gap():
    model = default_model("passage")
    assert SafetyController(model).config["dodge_retreat"] is False
    assert SafetyController(model, preset="paper").config["dodge_retreat"] is False
    x = np.array([24.0, 10.46, 0.0, 0.0, 0.0, 0.0])
    plain = SafetyController(model).autonomy(x, GAP)
    retreat = SafetyController(model, dodge_retreat=True)
    assert retreat.config["dodge_retreat"] is True
    u = retreat.autonomy(x, GAP)
    # The plain dodge only works the main engine (up or down, into a wall); the retreat
    # also fires a side engine to tilt towards the way the circle goes.
    assert plain[1] == 0.0 and abs(u[1]) > 0.5, (plain, u)
