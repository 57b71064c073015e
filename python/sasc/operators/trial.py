"""One study trial: a participant flies one env under one paradigm.

:func:`run_trial` is what the study runner calls. It restores the participant's
learning state, flies the trial's layout (seeded) under user-only or safety-aware
shared control until an outcome or the time limit, and returns the trial record, the
trajectory arrays of ``docs/CONTRACTS.md`` and the operator's new learning state.

Two loops fly an operator:

* :func:`fly_layout` (used by the study) drives the Rust core
  (``sasc._sasc.LanderCore``) directly with its own step limit, and for the shared
  paradigm calls ``sasc._sasc.SafetyController.decide`` itself — the same decisions the
  ``sasc.control.SharedControl`` wrapper makes, without Gymnasium's wrapper stack and
  its per-step dicts;
* :func:`fly` flies any Gymnasium env with the sasc info contract (a window for a
  person, a wrapped env, a custom layout).

Both reset the core from the same seed derivation as ``LanderEnv.reset(seed=...)``, so
a user-only trial is the same flight through either loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

from sasc.envs.reward import DEFAULT_WEIGHTS, RewardWeights, episode_ends, trajectory_rewards
from sasc.errors import InvalidArgumentError
from sasc.operators.base import DT, Operator, Transition, visible_info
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
_NO_OBSTACLES = np.zeros((0, 5))


def _check_keys(env_key: str, paradigm: str) -> None:
    if env_key not in ENV_IDS:
        raise InvalidArgumentError(f"env must be one of {sorted(ENV_IDS)}, got {env_key!r}")
    if paradigm not in PARADIGMS:
        raise InvalidArgumentError(f"paradigm must be one of {PARADIGMS}, got {paradigm!r}")


def _max_steps(max_time_s: float) -> int:
    if not (math.isfinite(max_time_s) and max_time_s > 0.0):
        raise InvalidArgumentError(f"max_time_s must be finite and > 0, got {max_time_s}")
    return max(1, int(math.ceil(max_time_s / DT - 1e-9)))


def core_seed(seed: int) -> int:
    """The Rust core's episode seed for a Gymnasium reset seed (as ``LanderEnv.reset``)."""
    rng, _ = seeding.np_random(int(seed))
    return int(rng.integers(0, 2**63 - 1))


def make_env(env_key: str, paradigm: str, config: Mapping[str, Any] | None = None) -> gym.Env:
    """Build the Gymnasium env of one trial, wrapped with shared control when asked.

    The study itself flies the core directly (:func:`fly_layout`); this is for people
    at a window and for anything that wants the Gymnasium interface.

    Args:
        env_key: "open", "moving" or "passage".
        paradigm: "user" or "shared".
        config: Optional ``env_kwargs`` (passed to ``gymnasium.make``) and
            ``shared_kwargs`` (passed to ``sasc.control.SharedControl``).

    Returns:
        The env.
    """
    _check_keys(env_key, paradigm)
    config = config or {}
    import sasc.envs  # noqa: F401  (registers the ids)

    env = gym.make(ENV_IDS[env_key], **dict(config.get("env_kwargs", {})))
    if paradigm == "shared":
        from sasc.control import SharedControl

        env = SharedControl(env, **shared_options(config))
    return env


def shared_options(config: Mapping[str, Any] | None) -> dict[str, Any]:
    """``SafetyController`` options of a study config: its ``shared_kwargs`` over its
    ``preset`` (``--option preset=paper``), if any."""
    config = config or {}
    opts = dict(config.get("shared_kwargs") or {})
    if config.get("preset") is not None:
        opts.setdefault("preset", config["preset"])
    return opts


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


class _Recorder:
    """Preallocated trajectory arrays of one episode (CONTRACTS.md) plus clearance."""

    def __init__(self, max_steps: int, state0: np.ndarray, obstacles0: np.ndarray, clear0: float):
        self.states = np.empty((max_steps + 1, 6))
        self.t = np.empty(max_steps + 1)
        self.u_h = np.empty((max_steps, 2))
        self.u_a = np.full((max_steps, 2), np.nan)
        self.u = np.empty((max_steps, 2))
        self.mode = np.zeros(max_steps, dtype=np.int8)
        self.rewards = np.empty(max_steps)
        self.clear = np.empty(max_steps + 1)
        self.obstacles = [obstacles0]
        self.states[0] = state0
        self.t[0] = 0.0
        self.clear[0] = clear0

    def finish(self, n: int, outcome: str | None) -> dict[str, np.ndarray]:
        kmax = max(o.shape[0] for o in self.obstacles[: n + 1])
        obs = np.full((n + 1, kmax, 5), np.nan)
        if kmax:
            for i, o in enumerate(self.obstacles[: n + 1]):
                if o.shape[0]:
                    obs[i, : o.shape[0]] = o
        return {
            "t": self.t[: n + 1].copy(),
            "states": self.states[: n + 1].copy(),
            "u_h": self.u_h[:n].copy(),
            "u_a": self.u_a[:n].copy(),
            "u": self.u[:n].copy(),
            "mode": self.mode[:n].copy(),
            "obstacles": obs,
            "rewards": self.rewards[:n].copy(),
            **episode_ends(n, outcome),
            "clearance": self.clear[: n + 1].copy(),
        }


class _Learner(Protocol):
    # SkillState.learn_raw(s0, main, side, s1, dt, airborne)
    @property
    def learn_raw(
        self,
    ) -> Callable[[Sequence[float], float, float, Sequence[float], float, bool], None]: ...


class CorePilot(Protocol):
    """Who flies :func:`fly_layout`: a :class:`SimulatedOperator`, or pi_il
    (``sasc.imitation.evaluate``). The loop calls ``command`` every step, reads the
    scene only when ``next_decides()``, and feeds each transition to
    ``skill.learn_raw``."""

    @property
    def skill(self) -> _Learner: ...

    def reset(self, episode_info: dict[str, Any]) -> None: ...

    def command(self, s: Sequence[float], obstacles: Any, t: float) -> tuple[float, float]: ...

    def next_decides(self) -> bool: ...

    def end_trial(self, outcome: str | None) -> None: ...


def _scene_info(core: Any, layout: Mapping[str, Any], obstacles: np.ndarray) -> dict[str, Any]:
    """What a person sees at the start of a trial (the visible keys of the env's info)."""
    b = layout["bounds"]
    return {
        "time": 0.0,
        "obstacles": obstacles,
        "finish_x": float(layout["finish_x"]),
        "safety_context": {
            "ground_y": float(layout["ground_y"]),
            "bounds": np.asarray(b, dtype=float),
            "obstacles": obstacles,
        },
        "leg_contacts": tuple(core.leg_contacts),
        "outcome": None,
        "layout": layout.get("name"),
    }


def fly_layout(
    core: Any,
    operator: CorePilot,
    seed: int,
    max_time_s: float,
    controller: Any | None = None,
    reward_weights: RewardWeights = DEFAULT_WEIGHTS,
) -> tuple[str | None, dict[str, np.ndarray]]:
    """Fly one episode on a Rust lander core, optionally under shared control.

    One crossing into Rust per step: ``core.step_record`` decides (shared
    paradigm), steps and records the trajectory in Rust; ``core.record_finish``
    hands the arrays back. Bit-identical to :func:`fly_layout_reference`.

    Args:
        core: A ``sasc._sasc.LanderCore`` (reused across trials; reset here).
        operator: The simulated participant.
        seed: Episode seed (the same flight as ``LanderEnv.reset(seed=seed)``).
        max_time_s: Time limit (s).
        controller: A ``sasc._sasc.SafetyController`` for the shared paradigm, None
            for user-only. Each step it decides on the state and scene before the
            step, exactly as ``sasc.control.SharedControl`` does.
        reward_weights: The reward weights ``core`` was built with (its env config's
            ``reward`` section; the core does not report them). Default: the env's.

    Returns:
        ``(outcome, trajectory)``: outcome is None when the time ran out; trajectory
        holds ``t, states, u_h, u_a, u, mode, obstacles, rewards, terminations,
        truncations`` plus ``clearance`` (T+1,), the env's per-step hull-to-obstacle
        clearance (inf without obstacles).
    """
    import json

    max_steps = _max_steps(max_time_s)
    layout = json.loads(core.layout_json)
    core.reset(core_seed(seed))
    st = core.state
    operator.reset(_scene_info(core, layout, core.obstacles()))
    core.record_start(max_steps)
    command, learn = operator.command, operator.skill.learn_raw
    decides, step, scene = operator.next_decides, core.step_record, core.obstacle_list
    s = tuple(st.tolist())
    t = 0.0
    outcome = None
    for _ in range(max_steps):
        # The obstacles are only read on the operator's control ticks.
        m, sd = command(s, scene() if decides() else None, t)
        s1, t, outcome, airborne, a0, a1 = step(m, sd, controller)
        learn(s, a0, a1, s1, DT, airborne)
        s = s1
        if outcome is not None:
            break
    operator.end_trial(outcome)
    traj = core.record_finish()
    # step_record does not hand back the env's rewards: the same rule, in Python,
    # from the recorded states (bit-identical; fly_layout_reference records the core's).
    clearance = traj.pop("clearance")
    traj["rewards"] = trajectory_rewards(
        traj["states"], traj["u"], outcome, core.layout_json, reward_weights
    )
    traj.update(episode_ends(len(traj["u"]), outcome))
    traj["clearance"] = clearance
    return outcome, traj


def fly_layout_reference(
    core: Any,
    operator: CorePilot,
    seed: int,
    max_time_s: float,
    controller: Any | None = None,
) -> tuple[str | None, dict[str, np.ndarray]]:
    """:func:`fly_layout` as two crossings per step (``decide``, then ``step``).

    The loop the study used before the fused ``LanderCore.step_record``; kept as the
    reference the fused loop is tested (bit for bit) and benchmarked against.

    Args:
        core: A ``sasc._sasc.LanderCore`` (reused across trials; reset here).
        operator: The simulated participant.
        seed: Episode seed (the same flight as ``LanderEnv.reset(seed=seed)``).
        max_time_s: Time limit (s).
        controller: A ``sasc._sasc.SafetyController`` for the shared paradigm, None
            for user-only. Each step it decides on the state and scene before the
            step, exactly as ``sasc.control.SharedControl`` does.

    Returns:
        ``(outcome, trajectory)``: outcome is None when the time ran out; trajectory
        holds ``t, states, u_h, u_a, u, mode, obstacles`` plus ``clearance`` (T+1,),
        the env's per-step hull-to-obstacle clearance (inf without obstacles).
    """
    import json

    max_steps = _max_steps(max_time_s)
    layout = json.loads(core.layout_json)
    core.reset(core_seed(seed))
    st = core.state
    obstacles = core.obstacles()
    operator.reset(_scene_info(core, layout, obstacles))
    rec = _Recorder(max_steps, st, obstacles, core.clearance)
    states, ts, u_h, u_a, u, mode, clear, rewards = (
        rec.states,
        rec.t,
        rec.u_h,
        rec.u_a,
        rec.u,
        rec.mode,
        rec.clear,
        rec.rewards,
    )
    obs_log = rec.obstacles
    ctx: dict[str, Any] = {}
    if controller is not None:
        ctx = {
            "ground_y": float(layout["ground_y"]),
            "bounds": np.asarray(layout["bounds"], dtype=float),
            "obstacles": obstacles,
        }
    command, learn, step = operator.command, operator.skill.learn_raw, core.step
    act = np.empty(2)
    s: list[float] = st.tolist()
    t = 0.0
    outcome = None
    n = 0
    for k in range(max_steps):
        m, sd = command(s, obstacles, t)
        uh = u_h[k]
        uh[0] = m
        uh[1] = sd
        if controller is None:
            act[0] = m
            act[1] = sd
            u[k] = act
        else:
            ctx["obstacles"] = obstacles
            d = controller.decide(st, ctx, uh)
            act = d["u"]
            u[k] = act
            u_a[k] = d["u_a"]
            mode[k] = MODE_CODES[d["mode"]]
        _, rewards[k], _, info = step(act)
        st, outcome, t = core.state, info["outcome"], info["time"]
        legs, c, obstacles = info["leg_contacts"], info["clearance"], info["obstacles"]
        states[k + 1] = st
        ts[k + 1] = t
        clear[k + 1] = c
        obs_log.append(obstacles)
        s1 = st.tolist()
        learn(s, float(act[0]), float(act[1]), s1, DT, not (legs[0] or legs[1]))
        s = s1
        n = k + 1
        if outcome is not None:
            break
    operator.end_trial(outcome)
    return outcome, rec.finish(n, outcome)


def fly(
    env: gym.Env,
    operator: Operator,
    seed: int,
    max_time_s: float,
    on_step: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[str | None, dict[str, np.ndarray]]:
    """Fly one episode of a Gymnasium env with ``operator`` and record its trajectory.

    Args:
        env: A sasc lander env (any layout), optionally wrapped by ``SharedControl``.
        operator: Who flies.
        seed: Episode seed.
        max_time_s: Time limit (s); the episode also ends on the env's own truncation.
        on_step: Called with each step's info (e.g. to render).

    Returns:
        As :func:`fly_layout`.
    """
    max_steps = _max_steps(max_time_s)
    obs, info = env.reset(seed=int(seed))
    operator.reset(visible_info(info))
    rec = _Recorder(
        max_steps,
        np.asarray(obs, dtype=float),
        np.asarray(info.get("obstacles", _NO_OBSTACLES), dtype=float),
        float(info.get("clearance", math.inf)),
    )
    s = tuple(float(v) for v in obs)
    outcome = None
    n = 0
    for k in range(max_steps):
        a = operator.act(obs, visible_info(info))
        obs, reward, terminated, truncated, info = env.step(a)
        rec.rewards[k] = float(reward)
        rec.u_h[k] = a
        applied = info.get("u")
        if applied is not None:
            rec.u[k] = applied
            if info.get("u_a") is not None:
                rec.u_a[k] = info["u_a"]
            rec.mode[k] = MODE_CODES.get(info.get("mode", "accepted"), 0)
        else:
            rec.u[k] = np.clip(a, -1.0, 1.0)
        rec.states[k + 1] = obs
        rec.t[k + 1] = float(info.get("time", (k + 1) * DT))
        rec.clear[k + 1] = float(info.get("clearance", math.inf))
        rec.obstacles.append(np.asarray(info.get("obstacles", _NO_OBSTACLES), dtype=float))
        s1 = tuple(float(v) for v in obs)
        legs = info.get("leg_contacts", (False, False))
        operator.observe(
            Transition(s, (float(rec.u[k, 0]), float(rec.u[k, 1])), s1, DT, not any(legs))
        )
        s = s1
        n = k + 1
        if on_step is not None:
            on_step(info)
        if terminated or truncated:
            outcome = info.get("outcome")
            break
    operator.end_trial(outcome)
    return outcome, rec.finish(n, outcome)


def _options(config: Mapping[str, Any] | None) -> dict[str, Any]:
    """The study config with its ``options`` (the trial function's settings) on top."""
    config = dict(config or {})
    opts = dict(config.pop("options", None) or {})
    if "population_seed" not in opts and "seed" in config:
        opts["population_seed"] = config["seed"]
    return {**config, **opts}


# Per-process caches: a worker flies many trials; cores and controllers are reusable
# (a core is reset per trial; the controller keeps no state between decisions).
_CORES: dict[str, Any] = {}
_CONTROLLERS: dict[tuple[str, str], Any] = {}


def trial_core(env_key: str) -> Any:
    """The (cached, per process) Rust core of a study env."""
    core = _CORES.get(env_key)
    if core is None:
        from sasc import _sasc

        core = _sasc.LanderCore(_sasc.preset_layout(env_key))
        _CORES[env_key] = core
    return core


def trial_controller(env_key: str, shared_kwargs: Mapping[str, Any] | None = None) -> Any:
    """The (cached) safety controller of a study env: ``sasc.control``'s default model.

    Args:
        env_key: "open", "moving" or "passage".
        shared_kwargs: ``SafetyController`` options (docs/control.md).
    """
    import json

    kwargs = dict(shared_kwargs or {})
    key = (env_key, json.dumps(kwargs, sort_keys=True))
    ctrl = _CONTROLLERS.get(key)
    if ctrl is None:
        from sasc._sasc import SafetyController
        from sasc.control import default_model

        ctrl = SafetyController(default_model(env_key), **kwargs)
        _CONTROLLERS[key] = ctrl
    return ctrl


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
            study ``seed``), ``max_time_s``, ``preset`` and ``shared_kwargs``.

    Returns:
        ``(record, trajectory, new_operator_state)``; the record has exactly
        ``sasc.study.storage.RECORD_COLUMNS``, outcome ``"timeout"`` when time ran out.
    """
    from sasc.study.storage import trial_metrics

    def get(name: str, default: Any = None) -> Any:
        if isinstance(spec, Mapping):
            return spec.get(name, default)
        return getattr(spec, name, default)

    config = _options(config)
    participant = int(get("participant", 0))
    env_key, paradigm = str(get("env")), str(get("paradigm"))
    _check_keys(env_key, paradigm)
    seed = int(get("seed", 0))
    max_time = float(get("max_time_s") or config.get("max_time_s", DEFAULT_MAX_TIME_S))
    params = participant_params(participant, config)
    skill = None
    if operator_state is not None:
        skill = operator_state.get("skill", operator_state)
    operator = SimulatedOperator(params, skill)
    controller = None
    if paradigm == "shared":
        controller = trial_controller(env_key, shared_options(config))
    outcome, traj = fly_layout(trial_core(env_key), operator, seed, max_time, controller)
    clearance = traj.pop("clearance")
    record = trial_metrics(traj, outcome or "timeout", clearance=clearance)
    return record, traj, {"params": params.to_dict(), "skill": operator.get_state()}


__all__ = [
    "CorePilot",
    "DEFAULT_MAX_TIME_S",
    "ENV_IDS",
    "MODE_CODES",
    "PARADIGMS",
    "core_seed",
    "fly",
    "fly_layout",
    "fly_layout_reference",
    "make_env",
    "participant_params",
    "run_trial",
    "shared_options",
    "trial_controller",
    "trial_core",
]
