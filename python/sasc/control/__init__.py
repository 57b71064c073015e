"""Safety autonomy and shared control (paper Sections 3 and 4.2).

- :class:`SafetyAutonomy` (pi_sa-a) and :class:`SharedPolicy` (pi_sa-sc):
  controller objects with ``act``;
- :class:`SharedControl`: the Gymnasium wrapper;
- :func:`default_model`: a fitted Koopman model per environment;
- :mod:`sasc.control.collect`: exploratory data collection and fitting;
- :mod:`sasc.control.adapters`: state adapters (sasc envs, Gymnasium Box2D).
"""

from __future__ import annotations

from sasc._sasc import Edmd, KoopmanModel, SafetyController
from sasc.control.adapters import box2d_lander_adapter, sasc_adapter
from sasc.control.collect import Trajectory, collect, fit
from sasc.control.controllers import SafetyAutonomy, SharedPolicy
from sasc.control.models import default_model
from sasc.control.options import ControllerOptions
from sasc.control.wrapper import SharedControl

__all__ = [
    "ControllerOptions",
    "Edmd",
    "KoopmanModel",
    "SafetyAutonomy",
    "SafetyController",
    "SharedControl",
    "SharedPolicy",
    "Trajectory",
    "box2d_lander_adapter",
    "collect",
    "default_model",
    "fit",
    "sasc_adapter",
]
