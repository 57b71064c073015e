"""The keyword options of ``SafetyController``, typed (docs/control.md).

The Rust core owns the options: they are the serde fields of its four config
structs (``crates/sasc-core/src/options.rs``), listed with their defaults by
``SafetyController.options()``. :class:`ControllerOptions` gives them types, so
that a misspelt or mistyped option fails at type-check in every ``**config``
that ends in a ``SafetyController`` (``SharedControl``, ``SharedControlVector``,
``SafetyAutonomy``, ``SharedPolicy``). ``tests/test_control_options.py`` checks
its keys, order and value types against the core's list, and docs/control.md's
option table against :func:`markdown_table`. At run time the binding refuses an
unknown name with ``InvalidArgumentError`` listing the accepted ones.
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
#: What the autonomy applies when the state is unsafe.
OnUnsafe = Literal["autonomy", "certified"]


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
    dodge_retreat: bool
    dodge_standoff: float
    rescue_standoff: float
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
    top_scale: float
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
    recover_feasible: bool
    recover_tilt: float | None
    # allocator
    on_disagree: OnDisagree
    on_unsafe: OnUnsafe
    rescue_pulse: bool


class SharedControlOptions(ControllerOptions, total=False):
    """``SharedControl(env, **options)``'s controller options: a ``preset`` too."""

    preset: Preset


def markdown_table() -> str:
    """docs/control.md's option table, from the core's list: every option with its
    value in the ``default`` and ``paper`` presets (``None``: off)."""
    from sasc._sasc import SafetyController

    default, paper = SafetyController.options(), SafetyController.options("paper")
    rows = ["| option | default | paper |", "|---|---|---|"]
    rows += [f"| {k} | {default[k]!r} | {paper[k]!r} |" for k in default]
    return "\n".join(rows)


__all__ = [
    "ControllerOptions",
    "Nominal",
    "OnDisagree",
    "OnUnsafe",
    "Preset",
    "SharedControlOptions",
    "markdown_table",
]
