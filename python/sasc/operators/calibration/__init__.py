"""Calibrating the population distribution against the paper's user-only figures.

Only the *naive user-only* arm is fitted: Group A ("user-only first") flew each env
under user-only control before any shared control. The targets are the paper's
Table 2 *first* success per env (67 / 35 / 0 %) and Table 1's user-only path length,
trial time, final speed and final heading per env, read from
:mod:`sasc.analysis.paper`. The shared arm, the second block and the training effect
are predictions of the model, never fitted; only development seeds are flown
(:func:`sasc.seeds.require_development`).

The objective is an *expected value over population draws*: every evaluation flies
the same development draws (seeds) of ``n`` participants through Group A's block, and
averages each draw's figures. Draws share their random numbers between evaluations
(common random numbers: a trait's standard-normal or uniform draw is fixed, only its
distribution's parameters move), so a derivative-free optimiser
(:func:`scipy.optimize.minimize`, Nelder-Mead with bounds) can follow differences far
smaller than one evaluation's standard error. Each draw's flights are cached on disk,
so a rerun resumes; draws are independent tasks for the local or Ray executor.

``python -m sasc.operators.calibration --out DIR`` (docs/operators.md).

Modules: :mod:`~.figures` (targets, figures, objective), :mod:`~.block` (flying Group
A's block), :mod:`~.knobs` (the fitted parameters), :mod:`~.evaluator` (cached draws),
:mod:`~.optimise` (the optimiser) and :mod:`~.cli` (the command); every public name is
re-exported here.
"""

from __future__ import annotations

from sasc.operators.calibration.block import fly_block, fly_draw, naive_user_block
from sasc.operators.calibration.cli import env_config_arg, layout_arg, main
from sasc.operators.calibration.evaluator import Evaluator
from sasc.operators.calibration.figures import (
    SUCCESS_SCALE,
    TABLE1_TARGETS,
    TARGETS,
    block_rates,
    draw_figures,
    expected_figures,
    format_figures,
    objective,
    residuals,
)
from sasc.operators.calibration.knobs import ALL_KNOBS, KNOBS, Knob, config_at, knobs_arg
from sasc.operators.calibration.optimise import calibrate
from sasc.operators.population import population_arg

__all__ = [
    "ALL_KNOBS",
    "Evaluator",
    "KNOBS",
    "Knob",
    "SUCCESS_SCALE",
    "TABLE1_TARGETS",
    "TARGETS",
    "block_rates",
    "calibrate",
    "config_at",
    "draw_figures",
    "env_config_arg",
    "expected_figures",
    "fly_block",
    "fly_draw",
    "format_figures",
    "knobs_arg",
    "layout_arg",
    "main",
    "naive_user_block",
    "objective",
    "population_arg",
    "residuals",
]
