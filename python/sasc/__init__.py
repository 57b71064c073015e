"""sasc: safety-aware shared control of dynamic systems, and imitation learning
from the demonstrations it makes possible (Broad, Murphey, Argall)."""

from __future__ import annotations

from sasc.errors import *  # noqa: F403  (the error classes are the package's API)
from sasc.errors import __all__ as _errors_all

__version__ = "0.1.0"

import sasc.envs  # noqa: E402,F401  (registers the sasc/Lander*-v0 gym ids)

__all__ = ["__version__", *_errors_all]
