"""Evaluation of pi_il and pi_il-sc in the paper's environments (Section 5.4).

- **pi_il**: the learnt policy alone flies the env (no shared control).
- **pi_il-sc**: the learnt policy's command takes the operator's place in front
  of the same Sa-MDA allocator the demonstrations were flown with (``u_h`` is
  replaced by ``u_il``): the env is built exactly as for a shared-control trial
  (:func:`sasc.operators.trial_env.make_env` with the run's configuration) and
  flown by :class:`ILOperator`.

Episodes start from the demonstrations' start distribution: the same layouts,
reset with the seeds of the environment's demonstrations (cycled), or fresh
seeds when there are none. Per env and policy the summary reports the outcome
shares, the clearance to obstacles, and how close the reproductions stay to the
demonstrations (:func:`path_deviation`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sasc.envs.info import ENV_OUTCOMES
from sasc.errors import InvalidArgumentError
from sasc.imitation.dataset import Demonstrations, load_demonstrations
from sasc.imitation.operator import ILOperator
from sasc.imitation.scores import (
    PathIndex,
    allocator_violations,
    path_deviation,
)
from sasc.study.outcomes import TIMEOUT
from sasc.study.trajectory import MODE_BLOCKED, MODE_REPLACED

POLICIES = ("pi_il", "pi_il_sc")


@dataclass
class Episode:
    """One evaluation rollout.

    Attributes:
        env: environment key; policy: ``"pi_il"`` or ``"pi_il_sc"``; seed: reset seed.
        outcome: the env's outcome, ``"timeout"`` when the time ran out.
        traj: the trajectory arrays (``t, states, u_h, u_a, u, mode, obstacles,
            rewards, terminations, truncations, clearance``) as
            :func:`sasc.operators.episode.fly` records them; under pi_il-sc ``u_h``
            holds ``u_il``.
    """

    env: str
    policy: str
    seed: int
    outcome: str
    traj: dict[str, np.ndarray]
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def min_clearance(self) -> float:
        c = self.traj.get("clearance")
        if c is None or not np.size(c):
            return math.inf
        return float(np.min(c))


def summarise(episodes: list[Episode], demo_paths: list[np.ndarray] | PathIndex) -> dict[str, Any]:
    """The summary metrics of one env and policy.

    Returns:
        ``success``, ``crash_ground``, ``crash_obstacle``, ``out_of_bounds``,
        ``timeout`` (shares of episodes), ``min_clearance`` (mean over episodes of
        the episode's smallest clearance; ``None`` without obstacles),
        ``min_clearance_worst``, ``path_deviation_m`` (mean over episodes),
        ``allocator_violations`` (pi_il-sc only) and ``n``.
    """
    n = len(episodes)
    out: dict[str, Any] = {}
    for o in (*ENV_OUTCOMES, TIMEOUT):
        out[o] = sum(e.outcome == o for e in episodes) / n if n else math.nan
    clear = [e.min_clearance for e in episodes]
    finite = [c for c in clear if math.isfinite(c)]
    out["min_clearance"] = float(np.mean(finite)) if finite else None
    out["min_clearance_worst"] = float(np.min(finite)) if finite else None
    index = demo_paths if isinstance(demo_paths, PathIndex) else PathIndex(list(demo_paths))
    devs = [index.deviation(e.traj["states"][:, :2]) for e in episodes]
    out["path_deviation_m"] = float(np.mean(devs)) if devs else math.nan
    if episodes and episodes[0].policy == "pi_il_sc":
        out["allocator_violations"] = int(sum(allocator_violations(e.traj) for e in episodes))
        modes = np.concatenate([e.traj["mode"] for e in episodes])
        out["frac_blocked"] = float(np.mean(modes == MODE_BLOCKED)) if modes.size else 0.0
        out["frac_replaced"] = float(np.mean(modes == MODE_REPLACED)) if modes.size else 0.0
    out["n"] = n
    return out


def _run_options(run_dir: Path) -> dict[str, Any]:
    """The trial function's settings of a run (as ``sasc.operators.trial`` reads them)."""
    from sasc.operators.trial import trial_options
    from sasc.study.storage import load_config

    try:
        config = load_config(run_dir)
    except FileNotFoundError:  # not a run directory; a damaged config.json is an error
        return {}
    return trial_options(config)


BACKENDS = ("core", "gym")


def time_limit(max_time_s: float | None, options: dict[str, Any] | None = None) -> float:
    """The episode time limit (s): ``max_time_s``, else the run's, else the study default.

    Raises:
        InvalidArgumentError: the limit is not finite and > 0.
    """
    from sasc.operators.episode import check_time_limit
    from sasc.operators.trial import DEFAULT_MAX_TIME_S

    # `is None`, not `or`: an explicit 0 is a bad limit to refuse, not "unset".
    if max_time_s is None:
        max_time_s = (options or {}).get("max_time_s")
    return check_time_limit(DEFAULT_MAX_TIME_S if max_time_s is None else max_time_s)


def rollout(
    env_key: str,
    policy: Any,
    *,
    shared: bool,
    seed: int,
    options: dict[str, Any] | None = None,
    max_time_s: float | None = None,
    backend: str = "core",
) -> Episode:
    """Flies one episode of pi_il (``shared=False``) or pi_il-sc (``shared=True``).

    Args:
        env_key: ``"open"``, ``"moving"`` or ``"passage"``.
        policy: ``act(state) -> (2,)`` (Rust ``MlpPolicy`` or ``ILPolicy``).
        shared: pass the policy's command through the shared-control allocator.
        seed: reset seed (a Gymnasium reset seed, as the study's trial seeds).
        options: the run's trial options (``env_kwargs``, ``preset``, ``shared_kwargs``,
            ``max_time_s``).
        max_time_s: time limit; default the run's, else the study default.
        backend: ``"core"`` (default) flies the Rust lander core with the Rust
            ``SafetyController``, the loop the study's trials are flown with
            (:func:`sasc.operators.episode.fly_layout`); ``"gym"`` flies the
            Gymnasium env (wrapped with ``sasc.control.SharedControl`` for
            pi_il-sc), the same flight at a higher per-step cost (docs/imitation.md).
    """
    from sasc.operators.episode import fly, fly_layout
    from sasc.operators.trial_env import (
        env_config,
        make_env,
        shared_options,
        trial_controller,
        trial_core,
    )

    if backend not in BACKENDS:
        raise InvalidArgumentError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    options = options or {}
    limit = time_limit(max_time_s, options)
    if backend == "core":
        controller = trial_controller(env_key, shared_options(options)) if shared else None
        outcome, traj = fly_layout(
            trial_core(env_key, env_config(options)),
            ILOperator(policy),
            int(seed),
            limit,
            controller,
        )
    else:
        env = make_env(env_key, "shared" if shared else "user", options)
        try:
            outcome, traj = fly(env, ILOperator(policy), int(seed), limit)
        finally:
            env.close()
    return Episode(
        env=env_key,
        policy="pi_il_sc" if shared else "pi_il",
        seed=int(seed),
        outcome=outcome if outcome is not None else "timeout",
        traj=traj,
    )


START_SOURCES = ("fresh", "demonstrations")


def start_seeds(
    demos: Demonstrations,
    n: int,
    seed: int,
    source: str = "fresh",
    exclude: set[int] | None = None,
) -> list[int]:
    """Reset seeds of the evaluation episodes.

    Args:
        demos: the env's demonstrations.
        n: number of seeds.
        seed: seeds the fresh draw.
        source: ``"fresh"`` (default): new draws from the env's start distribution
            (the study's trial seeds are 63-bit draws, so the start states and the
            moving obstacles' schedule are held out from training); any seed in
            ``exclude`` is redrawn. ``"demonstrations"``: the successful
            demonstrations' own seeds, cycled (the same starts the policy was
            trained on, selected for success: flattering, but pairs every
            reproduction with a demonstration of the same start).
        exclude: seeds not to use (e.g. every trial seed of the run).

    Returns:
        ``n`` seeds.
    """
    if source not in START_SOURCES:
        raise InvalidArgumentError(f"starts: expected one of {START_SOURCES}, got {source!r}")
    if source == "demonstrations":
        seeds = [t.seed for t in demos.trajectories if t.seed is not None]
        if not seeds:
            raise InvalidArgumentError("starts: the demonstrations carry no reset seeds")
        return [seeds[i % len(seeds)] for i in range(n)]
    exclude = exclude or set()
    rng = np.random.default_rng(seed)
    out: list[int] = []
    while len(out) < n:
        s = int(rng.integers(0, 2**63 - 1))
        if s not in exclude and s not in out:
            out.append(s)
    return out


def find_policy(run_dir: Path, env_key: str, pooled: bool = False) -> Path | None:
    """``il/policy-<env>`` if trained, else ``il/policy-all``, else None (stems).

    With ``pooled`` only ``il/policy-all`` (the one policy for every env) is used.
    """
    for name in ("policy-all",) if pooled else (f"policy-{env_key}", "policy-all"):
        stem = run_dir / "il" / name
        if stem.with_suffix(".mlp.json").exists():
            return stem
    return None


def evaluate_run(
    run_dir: str | Path,
    *,
    episodes: int = 10,
    seed: int = 0,
    envs: list[str] | None = None,
    progress: bool = True,
    figures: bool = True,
    max_time_s: float | None = None,
    starts: str = "fresh",
    backend: str = "core",
    pooled: bool = False,
) -> Path:
    """Rolls out pi_il and pi_il-sc in every env with demonstrations and a policy.

    Writes ``run_dir/il/summary.json`` (``{"per_env": {env: {"pi_il": {...},
    "pi_il_sc": {...}}}, "settings": {...}, "policies": {...}, "notes": ...}``),
    ``run_dir/il/episodes-<env>.npz`` (per episode ``<i>_<policy>_states``,
    ``_mode``, ``_rewards``, ``_terminations``, ``_truncations``; then
    ``outcomes``, ``policies``, ``seeds``) and, with
    ``figures``, ``run_dir/il/<env>.png``.

    Args:
        run_dir: the study run directory (with ``il/policy-*.mlp.json`` from
            ``sasc il train``).
        episodes: episodes per env and policy (both policies fly the same starts).
        seed: seeds the fresh start states.
        envs: restrict to these env keys (each must have demonstrations and a
            policy; without ``envs``, an env lacking either is skipped).
        progress: print one line per env and policy.
        figures: write the figures.
        max_time_s: episode time limit (default: the run's, else the study default).
        starts: ``"fresh"`` (default, held-out starts) or ``"demonstrations"``
            (see :func:`start_seeds`).
        backend: ``"core"`` (default) or ``"gym"`` (see :func:`rollout`).
        pooled: evaluate the pooled ``il/policy-all`` in every env (default: each
            env's own policy, falling back to ``policy-all``).

    Returns:
        The path of ``summary.json``.
    """
    import time

    from sasc.envs import ENV_IDS
    from sasc.imitation.export import load_mlp
    from sasc.study.storage import load_trials

    if episodes < 1:
        raise InvalidArgumentError(f"episodes: expected >= 1, got {episodes}")
    if starts not in START_SOURCES:
        raise InvalidArgumentError(f"starts: expected one of {START_SOURCES}, got {starts!r}")
    run_dir = Path(run_dir)
    options = _run_options(run_dir)
    time_limit(max_time_s, options)  # refused here, before any env is flown
    run_seeds = {int(r["seed"]) for r in load_trials(run_dir) if r.get("seed") is not None}
    # Every env is resolved before the first flight, so a refusal costs no rollouts.
    todo: list[tuple[str, Path, Demonstrations]] = []
    for env_key in envs or list(ENV_IDS):
        if env_key not in ENV_IDS:
            raise InvalidArgumentError(f"envs: expected keys of {list(ENV_IDS)}, got {env_key!r}")
        stem = find_policy(run_dir, env_key, pooled)
        demos = load_demonstrations(run_dir, env=env_key)
        if stem is not None and len(demos.trajectories) > 0:
            todo.append((env_key, stem, demos))
        elif envs:  # asked for by name: skipping it would go unnoticed
            want = "il/policy-all" if pooled else f"il/policy-{env_key} or il/policy-all"
            missing = (
                f"no trained policy ({want}; run `sasc il train` first)"
                if stem is None
                else "no successful demonstrations"
            )
            raise InvalidArgumentError(f"envs: {env_key!r} has {missing} in {run_dir}")
    per_env: dict[str, Any] = {}
    all_eps: dict[str, list[Episode]] = {}
    policies: dict[str, Any] = {}
    for env_key, stem, demos in todo:
        policy = load_mlp(stem.with_suffix(".mlp.json"))
        seeds = start_seeds(demos, episodes, seed, starts, exclude=run_seeds)
        policies[env_key] = _policy_info(stem, len(demos.trajectories))
        demo_paths = PathIndex([t.states[:, :2] for t in demos.trajectories])
        per_env[env_key] = {}
        for pol in POLICIES:
            t0 = time.perf_counter()
            eps = [
                rollout(
                    env_key,
                    policy,
                    shared=pol == "pi_il_sc",
                    seed=s,
                    options=options,
                    max_time_s=max_time_s,
                    backend=backend,
                )
                for s in seeds
            ]
            wall = time.perf_counter() - t0
            all_eps.setdefault(env_key, []).extend(eps)
            m = summarise(eps, demo_paths)
            m["step_us"] = 1e6 * wall / max(1, sum(len(e.traj["u"]) for e in eps))
            per_env[env_key][pol] = m
            if progress:
                print(
                    f"il eval: {env_key:8s} {pol:9s} success {m['success']:.2f} "
                    f"crash_obstacle {m['crash_obstacle']:.2f} crash_ground "
                    f"{m['crash_ground']:.2f} path deviation {m['path_deviation_m']:.2f} m "
                    f"(n={m['n']}, {m['step_us']:.0f} us/step)"
                )
    if not per_env:
        raise InvalidArgumentError(
            f"run_dir: no env of {run_dir} has both demonstrations and a trained policy "
            "(run `sasc il train` first)"
        )
    out_dir = run_dir / "il"
    out_dir.mkdir(exist_ok=True)
    for env_key, eps in all_eps.items():
        _save_episodes(out_dir / f"episodes-{env_key}.npz", eps)
    if envs is None:  # a full evaluation: no figure of an earlier one may linger
        for env_key in set(ENV_IDS) - set(per_env):
            for stale in (out_dir / f"{env_key}.png", out_dir / f"episodes-{env_key}.npz"):
                stale.unlink(missing_ok=True)
    summary = {
        "per_env": per_env,
        "settings": {
            "episodes": episodes,
            "starts": starts,
            "seed": seed,
            "backend": backend,
            "max_time_s": max_time_s,
            "pooled": pooled,
        },
        "policies": policies,
        "notes": (
            "pi_il: the learnt policy alone; pi_il_sc: its command u_il passed through the "
            "same Sa-MDA allocator as the demonstrations (u_h replaced by u_il). "
            "Both fly the same start states "
            + (
                "(fresh reset seeds, none of them a trial seed of the run: held-out starts). "
                if starts == "fresh"
                else "(the successful demonstrations' own reset seeds, cycled). "
            )
            + "Outcome shares over n episodes (timeout = no outcome within the time limit); "
            "min_clearance = mean over episodes of the smallest hull-obstacle clearance (m); "
            "path_deviation_m = mean over episodes of the mean distance from the reproduced "
            "path to the nearest demonstrated path; step_us = wall time per control step "
            "(Rust MlpPolicy + lander core (+ SafetyController for pi_il_sc)). "
            "Label: operator command u_h."
        ),
    }
    path = out_dir / "summary.json"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(summary, indent=2, default=_json_default))
    tmp.replace(path)
    if figures:
        from sasc.imitation.figures import plot_env

        for env_key, eps in all_eps.items():
            user = load_demonstrations(run_dir, env=env_key, paradigm="user", outcome=None)
            plot_env(
                out_dir / f"{env_key}.png",
                env_key,
                load_demonstrations(run_dir, env=env_key),
                eps,
                user_demos=user if env_key == "passage" else None,
            )
    return path


def _policy_info(stem: Path, n_demos: int) -> dict[str, Any]:
    """What the summary says about the policy an env was evaluated with."""
    info: dict[str, Any] = {"policy": stem.name, "n_demonstrations": n_demos}
    js = stem.with_suffix(".json")
    if js.exists():
        meta = json.loads(js.read_text()).get("training", {})
        for k in ("envs", "best_epoch", "epochs_run", "n_train_steps", "val_accuracy"):
            if k in meta:
                info[k] = meta[k]
    return info


def _json_default(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    raise TypeError(f"not JSON-able: {type(v).__name__}")


def _save_episodes(path: Path, eps: list[Episode]) -> None:
    from sasc.study.trajectory import STEP_KEYS

    arrays: dict[str, Any] = {}  # (numpy's stub reads **kwds as savez's bool option)
    for i, e in enumerate(eps):
        arrays[f"{i:03d}_{e.policy}_states"] = e.traj["states"]
        arrays[f"{i:03d}_{e.policy}_mode"] = e.traj["mode"]
        for key in STEP_KEYS:  # the env's rewards and episode ends, as the study stores them
            arrays[f"{i:03d}_{e.policy}_{key}"] = e.traj[key]
    arrays["outcomes"] = np.array([e.outcome for e in eps])
    arrays["policies"] = np.array([e.policy for e in eps])
    arrays["seeds"] = np.array([e.seed for e in eps])
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    tmp.replace(path)


__all__ = [
    "Episode",
    "ILOperator",
    "allocator_violations",
    "evaluate_run",
    "find_policy",
    "path_deviation",
    "PathIndex",
    "rollout",
    "start_seeds",
    "BACKENDS",
    "START_SOURCES",
    "summarise",
    "time_limit",
]
