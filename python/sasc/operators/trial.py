"""One study trial: a participant flies one env under one paradigm.

:func:`run_trial` is what the study runner calls. It builds the env for the trial's
layout (seeded), wraps it with safety-aware shared control for the ``"shared"``
paradigm, restores the participant's learning state, flies until an outcome or the
time limit, and returns the trial record, the trajectory arrays of
``docs/CONTRACTS.md`` and the operator's new learning state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.operators.base import Operator, Transition, visible_info
from sasc.operators.population import PopulationConfig, make_participant
from sasc.operators.simulated import OperatorParams, SimulatedOperator

#: Gymnasium id of each study env key (paper Env 1, 2, 3).
ENV_IDS = {
    "open": "sasc/LanderOpen-v0",
    "moving": "sasc/LanderMovingObstacles-v0",
    "passage": "sasc/LanderPassage-v0",
}
PARADIGMS = ("user", "shared")
MODE_CODES = {"accepted": 0, "blocked": 1, "replaced": 2}
#: Default trial time limit (s) when neither the spec nor the config sets one.
DEFAULT_MAX_TIME_S = 60.0


def _spec_get(spec: Any, name: str, default: Any = None) -> Any:
    if isinstance(spec, Mapping):
        return spec.get(name, default)
    return getattr(spec, name, default)


def make_env(env_key: str, paradigm: str, config: Mapping[str, Any] | None = None) -> gym.Env:
    """Build the env of one trial, wrapped with shared control when asked.

    Args:
        env_key: "open", "moving" or "passage".
        paradigm: "user" or "shared".
        config: Optional ``env_kwargs`` (passed to ``gymnasium.make``) and
            ``shared_kwargs`` (passed to ``sasc.control.SharedControl``).

    Returns:
        The env.
    """
    if env_key not in ENV_IDS:
        raise InvalidArgumentError(f"env must be one of {sorted(ENV_IDS)}, got {env_key!r}")
    if paradigm not in PARADIGMS:
        raise InvalidArgumentError(f"paradigm must be one of {PARADIGMS}, got {paradigm!r}")
    config = config or {}
    import sasc.envs  # noqa: F401  (registers the ids)

    env = gym.make(ENV_IDS[env_key], **dict(config.get("env_kwargs", {})))
    if paradigm == "shared":
        from sasc.control import SharedControl

        env = SharedControl(env, **dict(config.get("shared_kwargs", {})))
    return env


def participant_params(participant: int, config: Mapping[str, Any] | None) -> OperatorParams:
    """The traits of a participant: from ``config["participants"]`` or drawn from the seed.

    Args:
        participant: Participant index.
        config: May hold ``participants`` (list of :class:`OperatorParams` dicts),
            ``population_seed`` (int, default 0) and ``population`` (a
            :class:`PopulationConfig` dict).

    Returns:
        The participant's traits.
    """
    config = config or {}
    listed = config.get("participants")
    if listed is not None:
        if not 0 <= participant < len(listed):
            raise InvalidArgumentError(
                f"participant {participant} not in config['participants'] (len {len(listed)})"
            )
        p = listed[participant]
        return p if isinstance(p, OperatorParams) else OperatorParams.from_dict(dict(p))
    pop = config.get("population")
    pcfg = None if pop is None else PopulationConfig.from_dict(dict(pop))
    return make_participant(participant, int(config.get("population_seed", 0)), pcfg)


def fly(
    env: gym.Env,
    operator: Operator,
    seed: int,
    max_time_s: float,
    on_step: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[str | None, dict[str, np.ndarray]]:
    """Fly one episode of ``env`` with ``operator`` and record its trajectory.

    Args:
        env: A sasc lander env, optionally wrapped by ``SharedControl``.
        operator: Who flies.
        seed: Episode seed.
        max_time_s: Time limit (s); the episode also ends on the env's own truncation.
        on_step: Called with each step's info (e.g. to render).

    Returns:
        ``(outcome, trajectory)``: outcome is None when the time ran out; trajectory
        holds the arrays ``t, states, u_h, u_a, u, mode, obstacles`` of CONTRACTS.md
        plus ``clearance`` (T+1,) from the env's info (inf without obstacles).
    """
    obs, info = env.reset(seed=int(seed))
    operator.reset(visible_info(info))
    dt = float(getattr(env.unwrapped, "dt", 0.02))
    max_steps = max(1, int(math.ceil(max_time_s / dt)))
    states = np.empty((max_steps + 1, 6))
    ts = np.empty(max_steps + 1)
    u_h = np.empty((max_steps, 2))
    u_a = np.full((max_steps, 2), np.nan)
    u = np.empty((max_steps, 2))
    mode = np.zeros(max_steps, dtype=np.int8)
    clear = np.full(max_steps + 1, np.inf)
    clear[0] = float(info.get("clearance", math.inf))
    obstacles = [np.asarray(info.get("obstacles", np.zeros((0, 5))), dtype=float)]
    states[0] = obs
    ts[0] = float(info.get("time", 0.0))
    s = tuple(obs.tolist())
    outcome = None
    n = 0
    for k in range(max_steps):
        a = operator.act(obs, visible_info(info))
        obs, _, terminated, truncated, info = env.step(a)
        u_h[k] = a
        applied = info.get("u")
        if applied is not None:
            u[k] = applied
            ua = info.get("u_a")
            if ua is not None:
                u_a[k] = ua
            mode[k] = MODE_CODES.get(info.get("mode", "accepted"), 0)
        else:
            u[k] = np.clip(a, -1.0, 1.0)
        states[k + 1] = obs
        ts[k + 1] = float(info.get("time", (k + 1) * dt))
        clear[k + 1] = info.get("clearance", math.inf)
        obstacles.append(np.asarray(info.get("obstacles", np.zeros((0, 5))), dtype=float))
        s1 = tuple(obs.tolist())
        legs = info.get("leg_contacts", (False, False))
        operator.observe(Transition(s, (float(u[k, 0]), float(u[k, 1])), s1, dt, not any(legs)))
        s = s1
        n = k + 1
        if on_step is not None:
            on_step(info)
        if terminated or truncated:
            outcome = info.get("outcome")
            break
    operator.end_trial(outcome)
    kmax = max((o.shape[0] for o in obstacles), default=0)
    obs_arr = np.full((n + 1, kmax, 5), np.nan)
    for i, o in enumerate(obstacles[: n + 1]):
        if o.size:
            obs_arr[i, : o.shape[0]] = o
    traj = {
        "t": ts[: n + 1].copy(),
        "states": states[: n + 1].copy(),
        "u_h": u_h[:n].copy(),
        "u_a": u_a[:n].copy(),
        "u": u[:n].copy(),
        "mode": mode[:n].copy(),
        "obstacles": obs_arr,
        "clearance": clear[: n + 1].copy(),
    }
    return outcome, traj


def _options(config: Mapping[str, Any] | None) -> dict[str, Any]:
    """The study config with its ``options`` (the trial function's settings) on top."""
    config = dict(config or {})
    opts = dict(config.pop("options", None) or {})
    if "population_seed" not in opts and "seed" in config:
        opts["population_seed"] = config["seed"]
    return {**config, **opts}


def run_trial(
    spec: Any, operator_state: dict[str, Any] | None, config: Mapping[str, Any] | None
) -> tuple[dict[str, Any], dict[str, np.ndarray], dict[str, Any]]:
    """Run one study trial (the study runner's contract).

    Args:
        spec: A ``sasc.study.protocol.TrialSpec`` (or mapping) with ``participant``,
            ``env``, ``paradigm``, ``trial``, ``seed`` and optionally ``max_time_s``.
        operator_state: The participant's state from its previous trial (None: naive).
        config: Study config; its ``options`` (or top level) may set the participant
            traits (see :func:`participant_params`; ``population_seed`` defaults to the
            study ``seed``), ``max_time_s``, ``env_kwargs``, ``shared_kwargs``.

    Returns:
        ``(record, trajectory, new_operator_state)``.
    """
    config = _options(config)
    participant = int(_spec_get(spec, "participant", 0))
    env_key = str(_spec_get(spec, "env"))
    paradigm = str(_spec_get(spec, "paradigm"))
    seed = int(_spec_get(spec, "seed", 0))
    max_time = float(
        _spec_get(spec, "max_time_s", None) or config.get("max_time_s", DEFAULT_MAX_TIME_S)
    )
    params = participant_params(participant, config)
    skill = None
    if operator_state is not None:
        skill = operator_state.get("skill", operator_state)
    operator = SimulatedOperator(params, skill)
    env = make_env(env_key, paradigm, config)
    try:
        outcome, traj = fly(env, operator, seed, max_time)
    finally:
        env.close()
    clearance = traj.pop("clearance", None)
    record = trial_record(outcome, traj, clearance)
    return record, traj, {"params": params.to_dict(), "skill": operator.get_state()}


def trial_record(
    outcome: str | None, traj: dict[str, np.ndarray], clearance: np.ndarray | None = None
) -> dict[str, Any]:
    """The trial's metric columns (``sasc.study.storage.RECORD_COLUMNS``).

    Uses ``sasc.study.storage.trial_metrics`` when the study room provides it; until then
    :func:`_provisional_metrics` (the same columns; to be deleted then).

    Args:
        outcome: The env's outcome, None when the time ran out (stored as "timeout").
        traj: The trajectory arrays.
        clearance: Per-step clearance from the env's info (optional).
    """
    out = outcome if outcome is not None else "timeout"
    try:
        from sasc.study.storage import trial_metrics
    except ImportError:
        return _provisional_metrics(traj, out, clearance)
    return trial_metrics(traj, out, clearance=clearance)


def _provisional_metrics(
    traj: dict[str, np.ndarray], outcome: str, clearance: np.ndarray | None
) -> dict[str, Any]:
    """Paper Table 1 metrics until the study room's function lands (same columns)."""
    st = traj["states"]
    last = st[-1]
    n = len(traj["mode"])
    counts = np.bincount(traj["mode"].astype(np.int64), minlength=3) if n else np.zeros(3)
    heading = (float(last[2]) + math.pi) % (2.0 * math.pi) - math.pi
    finite = clearance[np.isfinite(clearance)] if clearance is not None else np.zeros(0)
    return {
        "outcome": outcome,
        "success": int(outcome == "success"),
        "path_length": float(np.hypot(np.diff(st[:, 0]), np.diff(st[:, 1])).sum()),
        "trial_time": float(traj["t"][-1] - traj["t"][0]),
        "final_speed": float(math.hypot(last[3], last[4])),
        "final_heading_deg": abs(math.degrees(heading)),
        "min_clearance": float(finite.min()) if finite.size else math.inf,
        "frac_accepted": float(counts[0] / n) if n else 0.0,
        "frac_blocked": float(counts[1] / n) if n else 0.0,
        "frac_replaced": float(counts[2] / n) if n else 0.0,
        "n_steps": n,
    }


__all__ = [
    "DEFAULT_MAX_TIME_S",
    "ENV_IDS",
    "MODE_CODES",
    "PARADIGMS",
    "fly",
    "make_env",
    "participant_params",
    "run_trial",
    "trial_record",
]
