"""The keyword options of ``SafetyController``, typed (docs/control.md).

The Rust binding owns the option names (``crates/sasc-py/src/control.rs``: every
name it accepts, and ``SafetyController(model).config`` reports each with its
value); :class:`ControllerOptions` gives them types, so that a misspelt or
mistyped option fails at type-check in every ``**config`` that ends in a
``SafetyController`` (``SharedControl``, ``SharedControlVector``,
``SafetyAutonomy``, ``SharedPolicy``). ``tests/test_control_options.py`` checks
the keys against the binding's. At run time the binding refuses an unknown name
with ``InvalidArgumentError`` listing the accepted ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, TypedDict

#: ``preset`` names (``SafetyController.presets()``).
Preset = Literal["default", "paper"]
#: SAC's nominal action between decisions.
Nominal = Literal["zero", "hover", "operator", "stabilize"]
#: What Sa-MDA applies when the operator's command disagrees with the autonomy.
OnDisagree = Literal["zero", "autonomy", "project"]


class ControllerOptions(TypedDict, total=False):
    """``SafetyController(model, preset, **options)``: meanings and defaults in
    docs/control.md. ``None`` turns a predicate term or look-ahead off."""

    # SAC
    horizon: float
    gamma: float
    r: Sequence[float]  # two weights (main, side)
    beta: float
    max_duration: float
    backtracks: int
    omega: float
    nominal: Nominal
    search_window: float
    # safety-only cost
    w_theta: float
    w_vx: float
    w_vy: float
    w_omega: float
    barrier_weight: float
    order: int
    obstacle_scale: float
    obstacle_speed_scale: float
    ground_scale: float
    ground_speed_scale: float
    edge_scale: float
    body_radius: float
    ground_margin: float
    min_clearance: float
    hull: bool
    # unsafe-state predicate
    obstacle_distance: float | None
    obstacle_clearance: float | None
    ground_distance: float | None
    edge_distance: float | None
    tilt: float | None
    edge_tilt: float | None
    edge_tilt_distance: float
    lookahead: float | None
    obstacle_lookahead: float | None
    recover: float | None
    recover_horizon: float
    recover_margin: float
    # allocator
    on_disagree: OnDisagree


class SharedControlOptions(ControllerOptions, total=False):
    """``SharedControl(env, **options)``'s controller options: a ``preset`` too."""

    preset: Preset


__all__ = ["ControllerOptions", "Nominal", "OnDisagree", "Preset", "SharedControlOptions"]
