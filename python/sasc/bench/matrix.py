"""The benchmark's named mappings, each defined once: worlds, operators, configurations.

A *world* builds a Gymnasium env (unwrapped by shared control), names the competent
pilot the surrogate operators degrade, its time limit, and the default Koopman model
``SharedControl`` picks for it. An *operator* is built per episode from the world's
pilot and the episode's seeds. A *configuration* is a set of ``SharedControl`` options.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from sasc.control.options import SharedControlOptions
from sasc.operators.base import Operator

#: Shared-control configurations by name: ``SharedControl(env, **options)``.
#: "paper" is the paper's method (``preset="paper"``); where ``SharedControl`` does not
#: take that option yet its cells are reported as unavailable.
#: "no-retreat", "no-pulse" and "no-standoff" are the defaults without ``dodge_retreat``,
#: ``rescue_pulse`` and ``dodge_standoff``; "wide-standoff" and "rescue-standoff" the
#: defaults with a 1 m standoff everywhere or in the rescue only (docs/control.md); all
#: off the default matrix.
CONFIGS: dict[str, SharedControlOptions] = {
    "sasc": {},
    "paper": {"preset": "paper"},
    "no-retreat": {"dodge_retreat": False},
    "no-pulse": {"rescue_pulse": False},
    "no-standoff": {"dodge_standoff": 0.0},
    "wide-standoff": {"dodge_standoff": 1.0},
    "rescue-standoff": {"rescue_standoff": 1.0},
}
#: The configurations ``sasc bench safety`` flies when ``--configs`` is not given.
DEFAULT_CONFIGS = ("sasc", "paper")
#: Column of the operator flying alone.
ALONE = "alone"


@dataclass(frozen=True)
class World:
    """One world of the benchmark.

    Args:
        make: ``() -> gym.Env``.
        pilot: ``(env) -> pilot`` with ``act(state, info)``: the competent pilot.
        max_time_s: Episode time limit (s).
        model_key: The default model ``SharedControl`` uses (set as the env's
            ``layout_name`` where the env has no default of its own).
        finish_task: Whether the task is crossing a finish line (the simulated
            population flies only those).
        seeded: Whether ``make`` takes the layout generator's seed
            (``make(layout_seed)``; the random layouts).
    """

    make: Callable[..., gym.Env]
    pilot: Callable[[gym.Env], Any]
    max_time_s: float
    model_key: str | None = None
    finish_task: bool = True
    needs: tuple[str, ...] = field(default=())
    seeded: bool = False


def _sasc_env(key: str) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        import sasc.envs

        return gym.make(sasc.envs.ENV_IDS[key])

    return make


def _random_env(index: int) -> Callable[..., gym.Env]:
    def make(layout_seed: int = 0) -> gym.Env:
        from sasc.envs import LanderEnv
        from sasc.envs.random_layouts import random_layout

        # The layouts come from the generator seed `layout_seed` (0 unless
        # `--layout-seed` says otherwise); the benchmark's seed draws the episodes.
        return LanderEnv(random_layout(layout_seed, index))

    return make


def _box2d_env(key: str) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        from sasc.envs import box2d

        return gym.make(box2d.ENV_IDS[key])

    return make


def _pymunk_env(key: str) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        from sasc.envs import pymunk_lander

        return gym.make(pymunk_lander.ENV_IDS[key])

    return make


def _gym_lander() -> gym.Env:
    return gym.make("LunarLanderContinuous-v3")


def _scripted(env: gym.Env) -> Any:
    """The scripted pilot, cruising through the gap where the layout has one."""
    from sasc.envs import ScriptedPilot
    from sasc.envs.random_layouts import gap_centre

    layout = getattr(env.unwrapped, "layout", None)
    if layout is not None and len(layout.obstacles) == 2:
        return ScriptedPilot(height=gap_centre(layout))
    return ScriptedPilot()


def _heuristic(env: gym.Env) -> Any:
    from sasc.operators.surrogates import GymHeuristicPilot

    return GymHeuristicPilot(env)


def _box2d_pilot(env: gym.Env) -> Any:
    from sasc.envs import ScriptedPilot
    from sasc.envs.box2d import GAP_Y

    return ScriptedPilot(height=GAP_Y)  # through the gap world's gap


#: The worlds by key, in table order.
WORLDS: dict[str, World] = {
    "open": World(_sasc_env("open"), _scripted, 40.0),
    "moving": World(_sasc_env("moving"), _scripted, 40.0),
    "passage": World(_sasc_env("passage"), _scripted, 40.0),
    # SharedControl's default for these: the rapier lander's model of the passage.
    **{
        f"random-{i}": World(_random_env(i), _scripted, 40.0, "passage", seeded=True)
        for i in range(3)
    },
    **{
        f"box2d-{k}": World(_box2d_env(k), _box2d_pilot, 30.0, needs=("Box2D",))
        for k in ("open", "moving", "gap")
    },
    "gym-lander": World(_gym_lander, _heuristic, 20.0, finish_task=False, needs=("Box2D",)),
    **{
        f"pymunk-{k}": World(_pymunk_env(k), _scripted, 40.0, needs=("pymunk",))
        for k in ("open", "moving", "passage")
    },
}


# ---------------------------------------------------------------------- operators
#: ``(world, pilot, seed, episode, controller, options) -> Operator``.
OperatorFactory = Callable[[World, Any, int, int, Any, dict], Operator]


def _population(world, pilot, seed, episode, controller, options) -> Operator:
    from sasc.operators import SimulatedOperator, make_participant
    from sasc.operators.population import PopulationConfig

    given = options.get("population")
    config = None if given is None else PopulationConfig.from_dict(json.loads(given))
    return SimulatedOperator(make_participant(episode, seed, config))


def _surrogate(name: str) -> OperatorFactory:
    def make(world, pilot, seed, episode, controller, options) -> Operator:
        from sasc.operators import surrogates as s

        op_seed = seed * 1_000 + episode
        if name == "pilot":
            return s.PilotOperator(pilot)
        if name == "noisy":
            return s.NoisyOperator(pilot, seed=op_seed)
        if name == "laggy":
            return s.LaggyOperator(pilot, seed=op_seed)
        if name == "bangbang":
            return s.BangBangOperator(pilot, seed=op_seed)
        if name == "random":
            return s.RandomOperator(seed=op_seed)
        if name == "adversarial":
            return s.AdversarialOperator()
        if name == "autonomy":
            return s.AutonomyOperator(controller)
        raise KeyError(name)

    return make


def _pi_il(world, pilot, seed, episode, controller, options) -> Operator:
    from sasc.imitation.policy import ILPolicy
    from sasc.operators.surrogates import PolicyOperator

    return PolicyOperator(ILPolicy.load(options["il_policy"]))


#: The operators by key, in table order. "autonomy" flies only under shared control
#: (its stick is the autonomy's own ``u_a``); "pi_il" only with ``--il-policy``.
OPERATORS: dict[str, OperatorFactory] = {
    "population": _population,
    **{k: _surrogate(k) for k in ("pilot", "noisy", "laggy", "bangbang", "random")},
    "adversarial": _surrogate("adversarial"),
    "pi_il": _pi_il,
    "autonomy": _surrogate("autonomy"),
}
#: Operators that need the shared-control wrapper (no "alone" column).
SHARED_ONLY = frozenset({"autonomy"})
#: Operators that need a finish-line task.
FINISH_ONLY = frozenset({"population", "pi_il"})
#: Operators that need an option to be present.
NEEDS_OPTION = {"pi_il": "il_policy"}


#: How ``sasc bench summary`` groups worlds (each world in one group, table order).
WORLD_GROUPS: dict[str, tuple[str, ...]] = {
    "sasc envs": ("open", "moving", "passage"),
    "random layouts": ("random-0", "random-1", "random-2"),
    "Box2D obstacle worlds": ("box2d-open", "box2d-moving", "box2d-gap"),
    "Gymnasium LunarLanderContinuous-v3": ("gym-lander",),
    "pymunk twin of the sasc envs": ("pymunk-open", "pymunk-moving", "pymunk-passage"),
}
#: How ``sasc bench summary`` groups operators; "non-adversarial" is the targets' set.
OPERATOR_GROUPS: dict[str, tuple[str, ...]] = {
    "non-adversarial": ("population", "pilot", "noisy", "laggy", "bangbang", "random"),
    "population": ("population",),
    "adversarial": ("adversarial",),
    "autonomy alone": ("autonomy",),
    "pi_il": ("pi_il",),
}


def columns(configs: list[str] | tuple[str, ...]) -> list[str]:
    """The table's columns: alone, then ``shared:<config>`` per configuration."""
    return [ALONE, *(f"shared:{c}" for c in configs)]


__all__ = [
    "ALONE",
    "CONFIGS",
    "DEFAULT_CONFIGS",
    "FINISH_ONLY",
    "NEEDS_OPTION",
    "OPERATORS",
    "OPERATOR_GROUPS",
    "SHARED_ONLY",
    "WORLDS",
    "WORLD_GROUPS",
    "World",
    "columns",
]
