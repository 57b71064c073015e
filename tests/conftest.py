"""Shared pytest configuration."""

from __future__ import annotations

import os
from pathlib import Path

# The fixtures beside the tests (synthetic_study, synthetic_demos, reference_loop) are
# imported by name, also in the processes a test starts (workers, Ray, `python -c`).
_HERE = str(Path(__file__).resolve().parent)
os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (_HERE, os.environ.get("PYTHONPATH")) if p)

# Tests must not open windows or need a display.
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")
