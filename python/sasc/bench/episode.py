"""One benchmark episode on any world, and who was flying when it crashed.

The loop is :func:`sasc.operators.episode.fly`'s, generalised to worlds whose
observation is not the physical state: the operator sees the state from the world's
state adapter (``sasc.control.adapters.adapter_for``) and the visible scene, plus
``raw_obs`` (the env's own observation, for Gymnasium's heuristic pilot).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sasc.control.adapters import adapter_for
from sasc.envs.info import ENV_OUTCOMES
from sasc.operators.base import DT, Operator, Transition, visible_info
from sasc.operators.episode import max_steps as episode_steps
from sasc.study.outcomes import TIMEOUT
from sasc.study.trajectory import MODE_CODES

#: Outcomes of a benchmark episode ("timeout": the time ran out).
OUTCOMES = (*ENV_OUTCOMES, TIMEOUT)
#: Outcomes that are a crash (contact).
CRASHES = ("crash_ground", "crash_obstacle")
#: Window before contact over which the crash is attributed (s).
ATTRIBUTION_S = 0.5
#: Attribution classes of a shared-control crash.
ATTRIBUTIONS = ("missed", "autonomy_failed", "mixed")
_REPLACED = MODE_CODES["replaced"]


def attribute(modes: np.ndarray, window_s: float = ATTRIBUTION_S) -> str:
    """Who was flying over the last ``window_s`` before a crash.

    Args:
        modes: Allocator mode codes per step (0 accepted, 1 blocked, 2 replaced).
        window_s: The window (s).

    Returns:
        ``"missed"`` (accepted or blocked throughout: the predicate did not fire),
        ``"autonomy_failed"`` (replaced throughout) or ``"mixed"``.
    """
    last = np.asarray(modes)[-max(1, int(round(window_s / DT))) :]
    replaced = last == _REPLACED
    if not replaced.any():
        return "missed"
    if replaced.all():
        return "autonomy_failed"
    return "mixed"


def gym_lander_outcome(env: gym.Env, terminated: bool) -> str | None:
    """The outcome of Gymnasium's own lander: landed (at rest), crashed or left."""
    if not terminated:
        return None
    u: Any = env.unwrapped  # Gymnasium's LunarLander (its Box2D body: lander)
    if getattr(u, "game_over", False):
        return "crash_ground"
    if abs(float(u.lander.position[0]) - 10.0) >= 10.0:
        return "out_of_bounds"
    return "success"  # Gymnasium ends an episode at rest on its legs with +100


def _scene(info: dict, ctx: dict, t: float, obs: Any) -> dict[str, Any]:
    """The operator's view: the env's visible keys, filled from the context if missing."""
    v = visible_info(info)
    v.setdefault("time", t)
    v.setdefault("safety_context", ctx)
    v.setdefault("obstacles", ctx["obstacles"])
    v["raw_obs"] = obs
    return v


def fly_episode(
    env: gym.Env,
    operator: Operator,
    seed: int,
    max_time_s: float,
    trace: list[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """Fly one episode and summarise it.

    Args:
        env: The world's env, optionally wrapped by ``SharedControl``.
        operator: Who flies.
        seed: Episode seed.
        max_time_s: Time limit (s).
        trace: If given, one dict per step is appended to it: ``t`` (s, at the step's
            start), ``state`` (before it), ``u`` (the env action applied), ``mode`` and
            ``reason`` (None alone) and ``clearance`` (m, None where the env has none).

    Returns:
        ``{"seed", "outcome", "time", "intervention", "attribution"}``: outcome one of
        :data:`OUTCOMES`, intervention the share of steps not accepted, attribution
        (shared-control crashes only, else None) as :func:`attribute`.
    """
    adapter = getattr(env, "adapter", None) or adapter_for(env)
    obs, info = env.reset(seed=int(seed))
    state, ctx = adapter(obs, info, env)
    operator.reset(_scene(info, ctx, 0.0, obs))
    max_steps = episode_steps(max_time_s)
    modes = np.zeros(max_steps, dtype=np.int8)
    outcome, n = None, 0
    for k in range(max_steps):
        a = operator.act(state, _scene(info, ctx, k * DT, obs))
        obs, _, terminated, truncated, info = env.step(np.asarray(a, dtype=np.float32))
        modes[k] = MODE_CODES.get(info.get("mode", "accepted"), 0)
        s1, ctx = adapter(obs, info, env)
        u = info.get("u", a)
        if trace is not None:
            trace.append(
                {
                    "t": k * DT,
                    "state": [float(v) for v in state],
                    "u": [float(u[0]), float(u[1])],
                    "mode": info.get("mode"),
                    "reason": info.get("reason"),
                    "clearance": None if "clearance" not in info else float(info["clearance"]),
                }
            )
        legs = info.get("leg_contacts", (False, False))
        operator.observe(
            Transition(tuple(state), (float(u[0]), float(u[1])), tuple(s1), DT, not any(legs))
        )
        state, n = s1, k + 1
        if terminated or truncated:
            outcome = info["outcome"] if "outcome" in info else gym_lander_outcome(env, terminated)
            break
    operator.end_trial(outcome)
    outcome = outcome or TIMEOUT
    shared = "mode" in info
    return {
        "seed": int(seed),
        "outcome": outcome,
        "time": n * DT,
        "intervention": float(np.mean(modes[:n] != 0)) if shared and n else 0.0,
        "attribution": attribute(modes[:n]) if shared and outcome in CRASHES else None,
    }


__all__ = ["ATTRIBUTIONS", "ATTRIBUTION_S", "CRASHES", "OUTCOMES", "attribute", "fly_episode"]
