"""``SharedControl``: a Gymnasium wrapper that applies safety-aware shared
control to the operator's actions."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, SupportsFloat

import gymnasium as gym
import numpy as np

from sasc._sasc import KoopmanModel, SafetyController
from sasc.control.adapters import StateAdapter, adapter_for, default_config_for
from sasc.control.models import ALIASES, default_model

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from sasc.control.options import ControllerOptions, Preset


def _model_for(env: gym.Env) -> KoopmanModel:
    spec_id = getattr(env.spec, "id", None) if env.spec is not None else None
    layout = getattr(env.unwrapped, "layout_name", None)
    for key in (spec_id, layout):
        if key is not None and (key in ALIASES or key in ALIASES.values()):
            return default_model(key)
    raise ValueError(
        f"model: no default model for env {spec_id or type(env.unwrapped).__name__}; "
        "pass model=KoopmanModel (see sasc.control.collect)"
    )


class SharedControl(gym.Wrapper[Any, np.ndarray, Any, Any], gym.utils.RecordConstructorArgs):
    """Takes the operator's action in ``step`` and applies the shared action
    (SAC on a Koopman model, allocated by Sa-MDA). ``info`` gains ``"u_h"``,
    ``"u_a"``, ``"u"`` (arrays (2,)), ``"mode"`` ("accepted" | "blocked" |
    "replaced") and ``"reason"``.

    Args:
        env: a sasc lander env, Gymnasium's ``LunarLanderContinuous-v3``, or
            any env with 2-D thrust actions in [-1, 1] given ``state_adapter``.
        model: the Koopman model; default: :func:`default_model` for the env.
        state_adapter: ``(obs, info, env) -> (state (6,), context dict)``;
            default: the built-in adapter for the env.
        numeric_info: ``True``: fixed-shape numeric infos with the same keys at
            reset and every step (:mod:`sasc.envs.info`; ``u_h``/``u_a``/``u``
            NaN and ``mode`` -1 at reset, ``mode`` 0/1/2 after; no ``reason``),
            e.g. for ``minari.DataCollector(record_infos=True)``. Wrap an env
            with the default info.
        preset: ``"default"`` or ``"paper"`` (the paper's method, docs/control.md);
            given, the preset is the whole configuration (the env's own
            defaults are not laid over it), ``**config`` still is.
        **config: SafetyController options (:class:`sasc.control.options.ControllerOptions`,
            docs/control.md), over the env's own
            defaults (``sasc.control.adapters.default_config_for``) or the preset.

    Example:
        >>> import gymnasium as gym
        >>> import numpy as np
        >>> from sasc.control import SharedControl
        >>> env = SharedControl(gym.make("LunarLanderContinuous-v3"))
        >>> obs, info = env.reset(seed=0)
        >>> obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
        >>> info["mode"] in ("accepted", "blocked", "replaced")
        True
        >>> info["u"].shape
        (2,)
    """

    def __init__(
        self,
        env: gym.Env,
        model: KoopmanModel | None = None,
        state_adapter: StateAdapter | None = None,
        numeric_info: bool = False,
        preset: Preset | None = None,
        **config: Unpack[ControllerOptions],
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self,
            model=model,
            state_adapter=state_adapter,
            numeric_info=numeric_info,
            preset=preset,
            **config,
        )
        gym.Wrapper.__init__(self, env)
        space = env.action_space
        if not (isinstance(space, gym.spaces.Box) and space.shape == (2,)):
            raise ValueError(f"env: expected a Box action space of shape (2,), got {space}")
        if model is not None and not isinstance(model, KoopmanModel):
            raise TypeError(f"model: expected a KoopmanModel or None, got {type(model).__name__}")
        if state_adapter is not None and not callable(state_adapter):
            raise TypeError(
                "state_adapter: expected a callable (obs, info, env) -> (state, context)"
            )
        self.adapter = state_adapter or adapter_for(env)
        self.model = model if model is not None else _model_for(env)
        if preset is None:
            options = default_config_for(env)
            options.update(config)  # the caller's options over the env's defaults
            self.controller = SafetyController(self.model, **options)
        else:
            self.controller = SafetyController(self.model, preset=preset, **config)
        if not isinstance(numeric_info, bool):
            raise TypeError(f"numeric_info: expected a bool, got {numeric_info!r}")
        self.numeric_info = numeric_info
        self._obs: Any = None
        self._info: dict = {}

    def _numeric(self, info: dict, shared: dict[str, Any]) -> dict:
        from sasc.envs.info import max_obstacles, numeric_info

        layout = getattr(self.env.unwrapped, "layout", None)
        out: dict[str, Any] = {}
        if "safety_context" in info and layout is not None:
            out = numeric_info(info, max_obstacles(layout))
        out.update(shared)
        return out

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs, self._info = obs, info
        if self.numeric_info:
            none = np.full(2, np.nan)
            info = self._numeric(info, {"u_h": none, "u_a": none.copy(), "u": none.copy()})
            info["mode"] = -1
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._obs is None:
            from sasc.errors import StateError

            raise StateError("step called before reset")
        u_h = np.asarray(action, dtype=float)
        if u_h.shape != (2,) or not np.all(np.isfinite(u_h)):
            raise ValueError(f"action: expected 2 finite numbers, got {action!r}")
        state, context = self.adapter(self._obs, self._info, self.env)
        d = self.controller.decide(state, context, u_h)
        u = d["u"].astype(self.env.action_space.dtype)
        obs, reward, terminated, truncated, info = self.env.step(u)
        self._obs, self._info = obs, info
        if self.numeric_info:
            from sasc.study.trajectory import MODE_CODES

            shared = {"u_h": u_h, "u_a": d["u_a"], "u": d["u"], "mode": MODE_CODES[d["mode"]]}
            return obs, reward, terminated, truncated, self._numeric(info, shared)
        info = dict(info)
        info.update(u_h=u_h, u_a=d["u_a"], u=d["u"], mode=d["mode"], reason=d["reason"])
        self._info = info
        return obs, reward, terminated, truncated, info
