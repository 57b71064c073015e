"""Could a crash have been avoided from a given moment, and by what?

A benchmark episode is flown again exactly (the cell's world, operator, seed and
configuration) with a per-step trace. At a branch time the same world is replayed
alone on the actions that were applied, which puts it in exactly the recorded state,
obstacles included; from there each of a few fixed manoeuvres (:data:`MANOEUVRES`) flies
the real physics for ``horizon_s``. A manoeuvre that stays clear where the episode
crashed says the state was still recoverable at the branch, and how (brake, retreat,
climb); none staying clear says only that these simple rescues were too late.

The manoeuvres are an expert's simple rescues, not the library's backup controller: a
cascade (height or climb rate -> thrust, horizontal speed -> tilt within a bound -> side
engine fired full or not at all, since Gymnasium's side engine gives at least half
power when it fires).

Command: ``sasc bench counterfactual --world W --seed S --episode E`` (docs/benchmark.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from sasc.bench.episode import fly_episode
from sasc.bench.matrix import ALONE, WORLDS
from sasc.bench.safety import Cell, cell_env, cell_operator, episode_seed
from sasc.control.adapters import adapter_for
from sasc.envs.lander import GRAVITY
from sasc.errors import InvalidArgumentError
from sasc.operators.base import DT
from sasc.operators.simulated import TRUE_A_MAIN, TRUE_B_SIDE


@dataclass(frozen=True)
class Manoeuvre:
    """A fixed rescue: hold the branch height (``climb`` 0) or climb at ``climb`` m/s,
    fly at ``vx`` m/s (``retreat``: away from the nearest obstacle), tilt at most
    ``tilt`` rad."""

    vx: float
    tilt: float
    climb: float = 0.0
    retreat: bool = False


#: The manoeuvres flown from a branch, by name. (The tilt bound hardly binds at the
#: speeds where the layer takes over, so each is flown at one bound.)
MANOEUVRES: dict[str, Manoeuvre] = {
    "brake": Manoeuvre(vx=0.0, tilt=0.5),
    "retreat": Manoeuvre(vx=1.5, tilt=0.5, retreat=True),
    "climb": Manoeuvre(vx=0.0, tilt=0.5, climb=2.0),
    "climb and retreat": Manoeuvre(vx=1.5, tilt=0.5, climb=2.0, retreat=True),
}
#: Seconds each manoeuvre flies from the branch.
HORIZON_S = 4.0
# Cascade gains (1/s) of the manoeuvres: height -> climb rate, speed -> acceleration,
# tilt -> spin rate, spin rate -> angular acceleration.
_K_Y, _K_V, _K_TH, _K_OM = 1.0, 1.5, 3.0, 5.0
# Share of a full side command below which the side engine is left off (a push that
# small is better skipped than fired at the engine's half-power minimum).
_SIDE_FIRE = 0.25


def manoeuvre_action(m: Manoeuvre, s: Any, y_hold: float, away: float) -> np.ndarray:
    """The env action of ``m`` at state ``s`` (6 floats): ``y_hold`` the height it holds, ``away``
    the sign of x pointing away from the nearest obstacle."""
    _, y, th, vx, vy, om = (float(v) for v in s)
    vy_ref = m.climb if m.climb > 0.0 else _K_Y * (y_hold - y)
    vx_ref = m.vx * away if m.retreat else m.vx
    ax = _K_V * (vx_ref - vx)
    ay = max(0.5, _K_V * (vy_ref - vy) + GRAVITY)
    th_ref = max(-m.tilt, min(m.tilt, math.atan2(-ax, ay)))
    c = math.cos(th)
    power = math.hypot(ax, ay) / (TRUE_A_MAIN * max(c, 0.4))
    main = 2.0 * power - 1.0 if power > 0.25 and c > 0.2 else -1.0
    side = _K_OM * (_K_TH * (th_ref - th) - om) / TRUE_B_SIDE
    side = math.copysign(1.0, side) if abs(side) > _SIDE_FIRE else 0.0
    return np.array([min(1.0, max(-1.0, main)), side], dtype=np.float32)


def record_episode(cell: Cell, episode: int) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Fly episode ``episode`` of ``cell`` again, as the benchmark does, with its trace.

    Returns the episode summary and the trace (:func:`sasc.bench.episode.fly_episode`).
    """
    env = cell_env(cell)
    op = cell_operator(cell, env, WORLDS[cell.world].pilot(env), episode)
    trace: list[dict[str, Any]] = []
    seed = episode_seed(cell.seed, cell.world, episode)
    summary = fly_episode(env, op, seed, WORLDS[cell.world].max_time_s, trace)
    env.close()
    return summary, trace


def takeover_time(trace: Sequence[dict[str, Any]]) -> float | None:
    """Start (s) of the run of steps the layer did not accept that ends the episode:
    when it took over for good. None if the last step was accepted (or flown alone)."""
    k = len(trace)
    while k > 0 and trace[k - 1]["mode"] not in (None, "accepted"):
        k -= 1
    return None if k == len(trace) else float(trace[k]["t"])


def branch(
    cell: Cell,
    episode: int,
    trace: Sequence[dict[str, Any]],
    at_s: float,
    horizon_s: float = HORIZON_S,
) -> dict[str, Any]:
    """Each manoeuvre flown alone from the recorded state at ``at_s`` (s into the episode).

    Returns ``{"at", "state", "manoeuvres": {name: {"outcome", "time", "min_clearance",
    "speed"}}}``: outcome an env outcome or "clear" (none within ``horizon_s``), time (s)
    from the branch, min_clearance (m, None where the env reports none), speed (m/s) at
    the end.

    Raises:
        InvalidArgumentError: ``at_s`` outside the trace, ``horizon_s`` not positive, or
            the replay does not reach the recorded state (a world that is not
            deterministic on its actions cannot be branched).
    """
    end = len(trace) * DT
    if not (isinstance(at_s, (int, float)) and math.isfinite(at_s) and 0.0 <= at_s < end):
        raise InvalidArgumentError(
            f"at: expected a time in [0, {end:.2f}) s of the episode, got {at_s}"
        )
    if not (isinstance(horizon_s, (int, float)) and math.isfinite(horizon_s) and horizon_s > 0.0):
        raise InvalidArgumentError(f"horizon: expected seconds > 0, got {horizon_s}")
    k_at = min(int(round(at_s / DT)), len(trace) - 1)
    alone = replace(cell, column=ALONE)
    results: dict[str, Any] = {}
    for name, m in MANOEUVRES.items():
        env = cell_env(alone)
        adapter = adapter_for(env)
        obs, info = env.reset(seed=episode_seed(cell.seed, cell.world, episode))
        for step in trace[:k_at]:
            obs, _, _, _, info = env.step(np.asarray(step["u"], dtype=np.float32))
        state, ctx = adapter(obs, info, env)
        if not np.allclose(state, trace[k_at]["state"], rtol=0.0, atol=1e-6):
            raise InvalidArgumentError(
                f"world {cell.world}: replaying the applied actions does not reach the "
                "recorded state, so it cannot be branched"
            )
        y_hold = float(state[1])
        outcome, n, clear = "clear", 0, []
        while n < int(round(horizon_s / DT)):
            n += 1
            action = manoeuvre_action(m, state, y_hold, _away(state, ctx))
            obs, _, term, trunc, info = env.step(action)
            state, ctx = adapter(obs, info, env)
            if "clearance" in info:
                clear.append(float(info["clearance"]))
            if term or trunc:
                outcome = str(info.get("outcome", "ended"))
                break
        env.close()
        results[name] = {
            "outcome": outcome,
            "time": round(n * DT, 2),
            "min_clearance": round(min(clear), 2) if clear else None,
            "speed": round(math.hypot(float(state[3]), float(state[4])), 2),
        }
    return {"at": round(k_at * DT, 2), "state": trace[k_at]["state"], "manoeuvres": results}


def _away(state: Any, ctx: dict[str, Any]) -> float:
    """+1 or -1: the x direction away from the nearest obstacle's centre (+1 if none)."""
    obs = np.asarray(ctx.get("obstacles", ()), dtype=float).reshape(-1, 5)
    if not len(obs):
        return 1.0
    d = np.hypot(obs[:, 0] - state[0], obs[:, 1] - state[1]) - obs[:, 2]
    return 1.0 if state[0] >= obs[int(np.argmin(d)), 0] else -1.0


def counterfactual(
    cell: Cell,
    episode: int,
    at: Sequence[float] | None = None,
    horizon_s: float = HORIZON_S,
) -> dict[str, Any]:
    """Episode ``episode`` of ``cell`` as flown, and the manoeuvres from each branch time
    in ``at`` (s; None: 1 s before the takeover and at it, :func:`takeover_time`; the
    last 2 s and 1 s where the layer did not take over)."""
    if isinstance(episode, bool) or not isinstance(episode, int) or episode < 0:
        raise InvalidArgumentError(f"episode must be a non-negative integer, got {episode!r}")
    summary, trace = record_episode(cell, episode)
    took = takeover_time(trace)
    if at is None:
        end = len(trace) * DT
        t0 = end - 1.0 if took is None else took
        at = sorted({round(max(0.0, t0 - 1.0), 2), round(max(0.0, t0), 2)})
    return {
        "cell": asdict(cell),
        "episode": {**summary, "index": episode},
        "takeover": took,
        "branches": [branch(cell, episode, trace, float(t), horizon_s) for t in at],
    }


def markdown(result: dict[str, Any]) -> str:
    """A table per branch: each manoeuvre's outcome, time, least clearance, end speed."""
    ep = result["episode"]
    lines = [
        f"episode {ep['index']} as flown: {ep['outcome']} at {ep['time']:.2f} s; "
        + (
            "the layer did not take over at the end"
            if result["takeover"] is None
            else f"the layer took over for good at {result['takeover']:.2f} s"
        ),
    ]
    for b in result["branches"]:
        s = ", ".join(f"{v:.2f}" for v in b["state"])
        lines += ["", f"branch at {b['at']:.2f} s, state ({s}):", ""]
        lines += ["| manoeuvre | outcome | after (s) | least clearance (m) | end speed (m/s) |"]
        lines += ["|---|---|---|---|---|"]
        for name, r in b["manoeuvres"].items():
            c = "-" if r["min_clearance"] is None else f"{r['min_clearance']:.2f}"
            lines += [f"| {name} | {r['outcome']} | {r['time']:.2f} | {c} | {r['speed']:.2f} |"]
    return "\n".join(lines)


__all__ = [
    "HORIZON_S",
    "MANOEUVRES",
    "Manoeuvre",
    "branch",
    "counterfactual",
    "manoeuvre_action",
    "markdown",
    "record_episode",
    "takeover_time",
]
