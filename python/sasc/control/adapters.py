"""State adapters: from an env's observation/info to the physical state and
the safety context the autonomy sees.

An adapter is any callable ``adapter(obs, info, env) -> (state, context)`` with
``state`` a float64 array ``[x, y, theta, vx, vy, omega]`` (m, rad, s) and
``context`` a dict ``{"ground_y": float, "bounds": (4,), "obstacles": (k, 5)}`` and
optionally ``"legs_crash": bool`` (default False: whether a leg's touch is a crash in
that world; the recoverability check and the ground barrier keep the feet clear then).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from sasc import _sasc
from sasc.control.options import ControllerOptions

StateAdapter = Callable[[Any, dict, Any], "tuple[np.ndarray, dict]"]

#: Gymnasium Box2D lander constants (gymnasium/envs/box2d/lunar_lander.py).
BOX2D_SCALE = 30.0
BOX2D_W = 600 / BOX2D_SCALE  # world width, m
BOX2D_H = 400 / BOX2D_SCALE  # viewport height, m
BOX2D_DT = 1.0 / 50.0
#: Half-width of the window of terrain under the lander taken as "ground" (m): the
#: feet's span (+-0.985 m). A wider window takes a hill beside the pad for the ground
#: under a landed lander (docs/control.md, "State adapters").
BOX2D_GROUND_WINDOW = 1.0


def _no_obstacles() -> np.ndarray:
    return np.zeros((0, 5))


def box2d_lander_adapter(obs: Any, info: dict, env: Any) -> tuple[np.ndarray, dict]:
    """Adapter for Gymnasium's ``LunarLanderContinuous-v3`` (Box2D).

    Reads the hull body directly (``env.unwrapped.lander``): its centre of mass
    and velocity, so the state is exact. The terrain is bumpy: ``ground_y`` is the
    highest terrain point within +-1 m (the feet's span) of the lander. World edges:
    x in [0, 20] (leaving them ends the episode), y in [0, 13.33 + 8] (Gymnasium has
    no top edge and starts near the top moving up, so the ceiling is set well above);
    no obstacles.

    Args:
        obs: the observation (unused; the body is read instead).
        info: the step's info dict (unused).
        env: the (wrapped) Box2D env.

    Returns:
        (state (6,), context dict).
    """
    u = env.unwrapped
    lander = getattr(u, "lander", None)
    if lander is None:
        raise ValueError(
            "env: expected Gymnasium's Box2D LunarLander (no `lander` body; reset first)"
        )
    # The centre of mass, as the sasc state and `cost::BODY_POINTS` use it (Box2D's
    # linearVelocity is already the centre of mass's; `position` is the body
    # origin, 0.10 m below it for this hull).
    p, v = lander.worldCenter, lander.linearVelocity
    state = np.array([p[0], p[1], lander.angle, v[0], v[1], lander.angularVelocity], dtype=float)
    ground = u.helipad_y
    for poly in getattr(u, "sky_polys", []):
        (x1, y1), (x2, y2) = poly[0], poly[1]
        if x2 >= p[0] - BOX2D_GROUND_WINDOW and x1 <= p[0] + BOX2D_GROUND_WINDOW:
            ground = max(ground, y1, y2)
    context = {
        "ground_y": float(ground),
        "bounds": np.array([0.0, BOX2D_W, 0.0, BOX2D_H + 8.0]),
        "obstacles": _no_obstacles(),
    }
    return state, context


def sasc_adapter(obs: Any, info: dict, env: Any) -> tuple[np.ndarray, dict]:
    """Adapter for the sasc lander envs: the physical state (the observation,
    or exactly from ``env.unwrapped.core.state``) and ``info["safety_context"]``.

    Args:
        obs: the observation.
        info: the step's info dict (must hold ``"safety_context"``).
        env: the env (unused).

    Returns:
        (state (6,), context dict).
    """
    if "safety_context" not in info:
        raise ValueError("info: expected a 'safety_context' entry (a sasc lander env)")
    # The observation is the physical state in float32; the Rust core holds
    # it in float64, so read that when the env exposes it.
    core = getattr(env.unwrapped, "core", None)
    exact = getattr(core, "state", None) if core is not None else None
    state = np.asarray(exact if exact is not None else obs, dtype=float)[:6]
    return state, info["safety_context"]


def _is_box2d_lander(env: Any) -> bool:
    """True for Gymnasium's Box2D lander (any of its wrappers)."""
    return type(env.unwrapped).__name__ == "LunarLander"


def adapter_for(env: Any) -> StateAdapter:
    """Picks the adapter for ``env``: the env's own ``state_adapter`` attribute if it
    has one, else the built-in one (sasc envs or Gymnasium's Box2D lander).

    Raises:
        ValueError: if no built-in adapter fits; pass ``state_adapter=``.
    """
    u = env.unwrapped
    own = getattr(u, "state_adapter", None)
    if callable(own):  # a world that brings its own adapter (docs/worlds.md)
        return own
    if type(u).__module__.startswith("sasc."):
        return sasc_adapter
    if _is_box2d_lander(env):
        return box2d_lander_adapter
    raise ValueError(
        f"env: no built-in state adapter for {type(u).__name__}; pass "
        "state_adapter=callable(obs, info, env) -> (state (6,), context dict)"
    )


#: Controller options for Gymnasium's Box2D lander. Its world is 20 m wide and the
#: lander starts in the middle: a wider edge barrier than the library default keeps the
#: hover centred; the sasc worlds (40 m wide, start near the left edge) are best at the
#: default (measured effect: docs/worlds.md; docs/control.md, "Measured effect").
BOX2D_CONFIG: ControllerOptions = {"edge_scale": 6.0}


def default_config_for(env: Any) -> ControllerOptions:
    """Controller options tuned for ``env``'s world (empty if none are needed or
    the env is not a built-in one); ``SharedControl`` puts the caller's options
    over them."""
    if _is_box2d_lander(env):
        return BOX2D_CONFIG.copy()
    return {}


def box2d_engine(action: np.ndarray) -> np.ndarray:
    """The engine command Gymnasium's Box2D lander applies for ``action``
    (main off for a0 <= 0, else (a0 + 1) / 2; side dead for |a1| <= 0.5)."""
    a = np.asarray(action, dtype=float)
    return np.array(_sasc.action_to_engine(float(a[0]), float(a[1])))
