"""The study's core loop as two crossings per step (``decide``, then ``step``).

The loop the study flew before the fused ``LanderCore.step_record``; kept (for tests
and ``benches/bench_study.py`` only) as the reference the fused
:func:`sasc.operators.episode.fly_layout` is checked bit for bit and benchmarked
against. Not part of the package.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from sasc.operators.base import DT, CoreOperator
from sasc.operators.episode import TrajectoryRecorder, core_seed, max_steps, scene_info
from sasc.study.trajectory import MODE_CODES


def fly_layout_reference(
    core: Any,
    operator: CoreOperator,
    seed: int,
    max_time_s: float,
    controller: Any | None = None,
) -> tuple[str | None, dict[str, np.ndarray]]:
    """As ``fly_layout`` (same arguments and result), stepping ``core.step``."""
    n_max = max_steps(max_time_s)
    layout = json.loads(core.layout_json)
    core.reset(core_seed(seed))
    st = core.state
    obstacles = core.obstacles()
    operator.reset(scene_info(core, layout, obstacles))
    rec = TrajectoryRecorder(n_max, st, {"obstacles": obstacles, "clearance": core.clearance})
    ctx: dict[str, Any] = {}
    if controller is not None:
        ctx = {
            "ground_y": float(layout["ground_y"]),
            "bounds": np.asarray(layout["bounds"], dtype=float),
            "obstacles": obstacles,
        }
    command, learn, step = operator.command, operator.step_learner(), core.step
    act = np.empty(2)
    s: list[float] = st.tolist()
    t = 0.0
    outcome = None
    for k in range(n_max):
        m, sd = command(s, obstacles, t)
        uh = rec.u_h[k]
        uh[0] = m
        uh[1] = sd
        if controller is None:
            act[0] = m
            act[1] = sd
            rec.u[k] = act
        else:
            ctx["obstacles"] = obstacles
            d = controller.decide(st, ctx, uh)
            act = d["u"]
            rec.u[k] = act
            rec.u_a[k] = d["u_a"]
            rec.mode[k] = MODE_CODES[d["mode"]]
        _, rec.rewards[k], _, info = step(act)
        st, outcome, t = core.state, info["outcome"], info["time"]
        legs, c, obstacles = info["leg_contacts"], info["clearance"], info["obstacles"]
        rec.states[k + 1] = st
        rec.t[k + 1] = t
        rec.clear[k + 1] = c
        rec.obstacles.append(obstacles)
        s1 = st.tolist()
        learn(s, float(act[0]), float(act[1]), s1, DT, not (legs[0] or legs[1]))
        s = s1
        rec.n = k + 1
        if outcome is not None:
            break
    operator.end_trial(outcome)
    return outcome, rec.finish(outcome)
