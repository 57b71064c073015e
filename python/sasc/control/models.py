"""Default Koopman models per environment: shipped JSON files under
``sasc/control/models/``, else fitted on first use and cached under
``~/.cache/sasc/models`` (or ``$SASC_CACHE/models``)."""

from __future__ import annotations

import os
from pathlib import Path

from sasc import envs
from sasc._sasc import KoopmanModel

#: Model name -> the Gymnasium env id its data are collected in: the sasc envs,
#: Gymnasium's own lander, and the Box2D obstacle worlds (``sasc.envs.box2d``). Those
#: have Gymnasium's dynamics but a leg touching anything is a crash, so their model is
#: fitted on free flight in their open world: Gymnasium's lander's episodes include
#: legs-on-ground transitions, from which the "box2d" model learns a lift that grows
#: towards the ground (docs/worlds.md, "Models").
ENV_IDS = {
    **envs.ENV_IDS,
    "box2d": "LunarLanderContinuous-v3",
    "box2d-obstacle": "sasc/Box2DObstacleOpen-v0",
}
#: Aliases accepted by :func:`default_model`.
ALIASES = {"LunarLanderContinuous-v3": "box2d", "lunarlander": "box2d"}
for _k, _v in list(ENV_IDS.items()):
    ALIASES[_v] = _k
#: Transitions collected when a model is fitted on first use.
FIT_TRANSITIONS = 20_000
#: Bump when the explorer or fit settings change (invalidates caches).
MODEL_VERSION = 1

_SHIPPED = Path(__file__).parent / "models"
_memo: dict[str, KoopmanModel] = {}


def _cache_dir() -> Path:
    root = os.environ.get("SASC_CACHE") or os.path.join(Path.home(), ".cache", "sasc")
    return Path(root) / "models"


def env_dt(env) -> float:
    """The env's control period (s): ``unwrapped.dt`` or 1 / metadata fps."""
    dt = getattr(env.unwrapped, "dt", None)
    if dt is None:
        dt = 1.0 / float(env.metadata.get("render_fps", 50))
    return float(dt)


def fit_default(name: str, *, n_transitions: int = FIT_TRANSITIONS, seed: int = 0) -> KoopmanModel:
    """Collects exploratory data in env ``name`` and fits an engine-input model.

    Args:
        name: a key of :data:`ENV_IDS` (or an alias).
        n_transitions: transitions to collect.
        seed: collection seed.

    Returns:
        KoopmanModel.
    """
    import gymnasium as gym

    from sasc.control.collect import collect, fit

    key = ALIASES.get(name, name)
    if key not in ENV_IDS:
        raise ValueError(f"layout_name: expected one of {sorted(ENV_IDS)}, got {name!r}")
    if key == "box2d-obstacle":
        import sasc.envs.box2d  # noqa: F401  (registers the Box2D obstacle worlds)
    elif key != "box2d":
        import sasc.envs  # noqa: F401  (registers the sasc ids)
    env = gym.make(ENV_IDS[key])
    try:
        trajs = collect(env, n_transitions, seed=seed)
        return fit(trajs, dt=env_dt(env), input="engine")
    finally:
        env.close()


def default_model(layout_name: str) -> KoopmanModel:
    """The model the wrappers use for an environment when none is given.

    Looks in the package (``models/<name>.json``), then the user cache, and
    otherwise fits one (a few seconds) and caches it.

    Args:
        layout_name: ``"open"``, ``"moving"``, ``"passage"`` (sasc envs), or
            ``"box2d"`` (Gymnasium's LunarLanderContinuous-v3); env ids work too.

    Returns:
        KoopmanModel.
    """
    key = ALIASES.get(layout_name, layout_name)
    if key not in ENV_IDS:
        raise ValueError(f"layout_name: expected one of {sorted(ENV_IDS)}, got {layout_name!r}")
    if key in _memo:
        return _memo[key]
    shipped = _SHIPPED / f"{key}.json"
    cached = _cache_dir() / f"{key}-v{MODEL_VERSION}.json"
    if shipped.exists():
        model = KoopmanModel.load(shipped)
    elif cached.exists():
        model = KoopmanModel.load(cached)
    else:
        model = fit_default(key)
        cached.parent.mkdir(parents=True, exist_ok=True)
        model.save(cached)
    _memo[key] = model
    return model
