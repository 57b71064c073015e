"""The world a study trial is flown in: its Gymnasium env, or its Rust core and safety
controller (cached per process), from the env key, the paradigm and the study config."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from sasc.envs import ENV_IDS
from sasc.errors import InvalidArgumentError
from sasc.study.protocol import PARADIGMS


def check_keys(env_key: str, paradigm: str) -> None:
    """Refuse an env key or paradigm the study does not have."""
    if env_key not in ENV_IDS:
        raise InvalidArgumentError(f"env must be one of {sorted(ENV_IDS)}, got {env_key!r}")
    if paradigm not in PARADIGMS:
        raise InvalidArgumentError(f"paradigm must be one of {PARADIGMS}, got {paradigm!r}")


#: The study options that set the world and the partner rather than the operator: the
#: Gymnasium env's keyword arguments (``env_kwargs``; its ``config`` is the physics and
#: reward config of :class:`sasc.envs.LanderEnv`), the controller's options
#: (``shared_kwargs``) and the controller preset (``preset``). Simulated trials, human
#: sessions and pi_il evaluation all read them through :func:`env_config`,
#: :func:`shared_options` and :func:`make_env`, so every operator flies the same world.
WORLD_OPTIONS = ("env_kwargs", "shared_kwargs", "preset")
# The keys of ``env_kwargs`` (render_mode: set by the windows themselves).
_ENV_KWARGS = ("config", "render_mode")


def env_config(config: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The world's physics/reward config of a study config: ``env_kwargs["config"]``.

    The Rust core the simulated trials fly is built with it, as the Gymnasium env of
    :func:`make_env` is (``--option env_kwargs='{"config": {"physics": {"initial_random":
    0}}}'`` flies every trial without Gymnasium's initial push). None: the defaults.

    Raises:
        InvalidArgumentError: ``env_kwargs`` or its ``config`` is not a JSON object, or
            ``env_kwargs`` names a ``layout`` (the trial's env key chooses the layout) or
            any key but ``config`` and ``render_mode``.
    """
    kwargs = (config or {}).get("env_kwargs") or {}
    if not isinstance(kwargs, Mapping):
        raise InvalidArgumentError(
            f"env_kwargs: expected a JSON object of gymnasium.make keyword arguments, "
            f"got {kwargs!r}"
        )
    if "layout" in kwargs:
        raise InvalidArgumentError(
            "env_kwargs: 'layout' is not a study option (each trial's env key chooses its "
            "layout preset)"
        )
    # Only what the Rust core of a simulated trial honours too, so that a key never
    # changes the world of one kind of operator and not another's.
    unread = sorted(set(kwargs) - set(_ENV_KWARGS))
    if unread:
        raise InvalidArgumentError(
            f"env_kwargs: {unread} not study options; it takes {list(_ENV_KWARGS)} ('config': "
            "the physics/reward config of sasc.envs.LanderEnv)"
        )
    cfg = kwargs.get("config")
    if cfg is None:
        return None
    if not isinstance(cfg, Mapping):
        raise InvalidArgumentError(
            f"env_kwargs['config']: expected a JSON object (the physics/reward config of "
            f"sasc.envs.LanderEnv), got {cfg!r}"
        )
    return dict(cfg)


def shared_options(config: Mapping[str, Any] | None) -> dict[str, Any]:
    """``SafetyController`` options of a study config: its ``shared_kwargs`` over its
    ``preset`` (``--option preset=paper``), if any."""
    config = config or {}
    given = config.get("shared_kwargs") or {}
    if not isinstance(given, Mapping):
        raise InvalidArgumentError(
            f"shared_kwargs: expected a JSON object of SafetyController options, got {given!r}"
        )
    opts = dict(given)
    preset = config.get("preset")
    if preset is not None:
        if not isinstance(preset, str):
            raise InvalidArgumentError(f"preset: expected a preset name, got {preset!r}")
        if opts.get("preset", preset) != preset:
            raise InvalidArgumentError(
                f"preset {preset!r} and shared_kwargs' preset {opts['preset']!r} differ"
            )
        opts["preset"] = preset
    return opts


def check_world(config: Mapping[str, Any] | None, build: bool = False) -> None:
    """Refuse bad world options (:data:`WORLD_OPTIONS`) of a study config, by name.

    Args:
        config: A study config's options.
        build: Also build the world and the partner once (~1 s, cached), so that a bad
            physics field or controller option is named before the first trial rather
            than at the first shared one.
    """
    world, partner = env_config(config), shared_options(config)
    if not build:
        return
    env_key = next(iter(ENV_IDS))
    try:
        trial_core(env_key, world)
    except InvalidArgumentError as e:
        raise InvalidArgumentError(f"env_kwargs['config']: {e}") from e
    try:
        trial_controller(env_key, partner)
    except InvalidArgumentError as e:
        raise InvalidArgumentError(f"shared_kwargs / preset: {e}") from e


def make_env(env_key: str, paradigm: str, config: Mapping[str, Any] | None = None) -> gym.Env:
    """Build the Gymnasium env of one trial, wrapped with shared control when asked.

    The study itself flies the core directly (:func:`trial_core`,
    ``sasc.operators.episode.fly_layout``); this is for people at a window and for
    anything that wants the Gymnasium interface.

    Args:
        env_key: "open", "moving" or "passage".
        paradigm: "user" or "shared".
        config: Optional ``env_kwargs`` (passed to ``gymnasium.make``) and
            ``shared_kwargs`` / ``preset`` (passed to ``sasc.control.SharedControl``).

    Returns:
        The env.
    """
    check_keys(env_key, paradigm)
    env_config(config)  # the checks the core path makes, so both paths refuse alike
    config = config or {}
    env = gym.make(ENV_IDS[env_key], **dict(config.get("env_kwargs", {})))
    if paradigm == "shared":
        from sasc.control import SharedControl

        env = SharedControl(env, **shared_options(config))
    return env


# Per-process caches: a worker flies many trials; cores and controllers are reusable
# (a core is reset per trial; the controller keeps no state between decisions).
_CORES: dict[str, Any] = {}
_CONTROLLERS: dict[tuple[str, str], Any] = {}


def trial_core(
    env_key: str,
    config: Mapping[str, Any] | None = None,
    layout: Mapping[str, Any] | None = None,
) -> Any:
    """The (cached, per process) Rust core of a study env.

    Args:
        env_key: "open", "moving" or "passage".
        config: The physics/reward config (:func:`env_config`; None: the defaults).
        layout: Layout fields laid over the preset's (e.g. ``{"finish_x": 32}``: a
            shorter crossing); the core validates the result (docs/layouts.md). None:
            the preset as it is.
    """
    cfg = json.dumps(dict(config), sort_keys=True) if config else None
    patch = json.dumps(dict(layout), sort_keys=True) if layout else None
    key = " ".join(k for k in (env_key, cfg, patch) if k is not None)
    core = _CORES.get(key)
    if core is None:
        from sasc import _sasc

        preset = _sasc.preset_layout(env_key)
        if patch is not None:
            preset = json.dumps({**json.loads(preset), **json.loads(patch)})
        core = _sasc.LanderCore(preset) if cfg is None else _sasc.LanderCore(preset, cfg)
        _CORES[key] = core
    return core


def trial_controller(env_key: str, shared_kwargs: Mapping[str, Any] | None = None) -> Any:
    """The (cached) safety controller of a study env: ``sasc.control``'s default model.

    Args:
        env_key: "open", "moving" or "passage".
        shared_kwargs: ``SafetyController`` options (docs/control.md).
    """
    kwargs = dict(shared_kwargs or {})
    key = (env_key, json.dumps(kwargs, sort_keys=True))
    ctrl = _CONTROLLERS.get(key)
    if ctrl is None:
        from sasc._sasc import SafetyController
        from sasc.control import default_model

        ctrl = SafetyController(default_model(env_key), **kwargs)
        _CONTROLLERS[key] = ctrl
    return ctrl


__all__ = [
    "WORLD_OPTIONS",
    "check_keys",
    "check_world",
    "env_config",
    "make_env",
    "shared_options",
    "trial_controller",
    "trial_core",
]
