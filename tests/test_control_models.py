"""The shipped Koopman models are what `fit_default` fits today: anyone can refit them.

Gymnasium's lander's model (`box2d`) is the exception: today's `fit_default("box2d")`
differs from the shipped file (docs/control.md, "State adapters"), so it is not listed.
"""

from __future__ import annotations

import numpy as np
import pytest
from sasc.control.models import ENV_IDS, default_model, fit_default

REPRODUCED = sorted(set(ENV_IDS) - {"box2d"})


@pytest.mark.slow
@pytest.mark.parametrize("name", REPRODUCED)
def test_a_refit_reproduces_the_shipped_model(name):
    if name == "box2d-obstacle":
        pytest.importorskip("Box2D")
    shipped, refit = default_model(name), fit_default(name)
    same = (refit.input, refit.dt, refit.n_samples)
    assert same == (shipped.input, shipped.dt, shipped.n_samples)
    # Same data, same solver: equal up to the JSON round trip and summation order.
    np.testing.assert_allclose(refit.coefficients, shipped.coefficients, rtol=0, atol=1e-9)
