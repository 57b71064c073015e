"""The Gymnasium env over the Rust lander core."""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sasc import _sasc
from sasc.envs.info import max_obstacles, numeric_info
from sasc.envs.layout import Layout, resolve_layout
from sasc.envs.render import Renderer

#: Steps per second of the lander envs (Gymnasium's LunarLander's 50).
FPS = 50
#: Gravity of the lander envs (m/s^2, downwards): Gymnasium's 10, sasc-core's default.
GRAVITY = 10.0
_LIMITS = _sasc.limits()


#: Bound of the observed hull angle (rad): the core wraps it to [-pi, pi]; a round
#: number just above pi keeps the float32 bound outside that range.
ANGLE_BOUND = 3.1416
#: Margin (m) of the observed position beyond the world's bounds (an episode ends
#: out of bounds, so a state can only be a little outside them).
POSITION_MARGIN_M = 20.0


def observation_space(
    layout: Layout, max_speed: float | None = None, max_angular_speed: float | None = None
) -> spaces.Box:
    """The observation space of `layout`: world bounds + :data:`POSITION_MARGIN_M`,
    the angle within :data:`ANGLE_BOUND`, velocities within the given limits (default:
    the core's limits on states, docs/limits.md)."""
    x0, x1, y0, y1 = layout.bounds
    v = _LIMITS["max_speed"] if max_speed is None else max_speed
    w = _LIMITS["max_angular_speed"] if max_angular_speed is None else max_angular_speed
    m, a = POSITION_MARGIN_M, ANGLE_BOUND
    low = np.array([x0 - m, y0 - m, -a, -v, -v, -w], dtype=np.float32)
    high = np.array([x1 + m, y1 + m, a, v, v, w], dtype=np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def renderer_for(env: Any, renderer: Renderer | None) -> Renderer | None:
    """`renderer`, or a new one for `env.layout`; None (with a warning) without a render_mode."""
    if env.render_mode is None:
        gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
        return None
    if renderer is None:
        lay = env.layout
        renderer = Renderer(lay.bounds, lay.ground_y, lay.finish_x, (lay.start.x, lay.start.y))
    return renderer


class LanderEnv(gym.Env):
    r"""
    ## Description

    A lunar lander that must cross a finish line, after the experimental
    system of Broad, Murphey and Argall (safety-aware shared control). The
    physics is a rapier2d rebuild of Gymnasium's Box2D `LunarLander`
    (same hull polygon, legs on spring-motor joints, densities, engine
    impulses and dispersion, gravity -10), in a larger world with one of the
    paper's three layouts:

    - `"open"` (Env 1): ground only;
    - `"moving"` (Env 2): circular obstacles crossing horizontally at the
      lander's height, one at a time;
    - `"passage"` (Env 3): two static circles leaving a narrow gap.

    Custom worlds: pass a :class:`sasc.envs.Layout`.

    ## Action Space

    `Box(-1, 1, (2,), float32)`: `[main, side]` with Gymnasium's continuous
    mapping. The main engine fires for `main > 0` at power `(main + 1) / 2`
    in [0.5, 1]; the side engines fire for `|side| > 0.5` at power `|side|`,
    pushing towards +x and turning clockwise for `side > 0`. Wrong-shaped,
    non-finite or non-real actions (strings, datetimes, complex numbers) raise
    `ValueError` and leave the env untouched.

    ## Observation Space

    `Box(6,) float32`: the physical state `[x, y, theta, vx, vy, omega]` of the
    hull's centre of mass in metres, radians and seconds (`theta = 0` is
    upright, counter-clockwise positive). Position bounds are the world
    bounds with a 20 m margin; velocity bounds are +-1e4 (`sasc._sasc.limits()`;
    `reset` refuses initial states outside them, docs/limits.md).

    ## Rewards

    Shaped like Gymnasium's: the change of
    `-100 * (finish_x - x) / (finish_x - x_min) - 10 * |theta|`, minus fuel
    (0.3 per step of full main engine, 0.03 of side engine); the terminal
    step gives +100 for success and -100 for a crash or leaving the world.

    ## Starting State

    At rest and upright at a uniform point of the layout's start region,
    then pushed by Gymnasium's random initial force (uniform +-1000 N per axis
    for one step). `reset(options={"initial_state": s})` starts exactly at
    `s` instead.

    ## Episode End

    Terminated when the hull crosses the finish line (`"success"`), the hull
    touches the ground (`"crash_ground"`; the legs may touch), any part of
    the lander touches an obstacle (`"crash_obstacle"`), or the hull's centre
    leaves the world bounds (`"out_of_bounds"`). The registered ids truncate
    at 3000 steps (60 s).

    ## Info

    Every `reset` and `step`: `outcome` (None or str), `time` (s),
    `obstacles` ((k, 5): cx, cy, r, vx, vy), `nearest_obstacle` ((5,) or None),
    `clearance` (hull to nearest obstacle surface, inf if none),
    `leg_contacts` (left, right), `engine` (applied `[main, side]`),
    `safety_context` (`ground_y`, `bounds`, `obstacles`), `finish_x`, `layout`.

    ## Arguments

    ```python
    >>> import gymnasium as gym, sasc.envs
    >>> env = gym.make("sasc/LanderPassage-v0", render_mode="rgb_array")
    ```

    * `layout`: preset name or :class:`sasc.envs.Layout`.
    * `render_mode`: `None`, `"rgb_array"` or `"human"`.
    * `config`: optional dict overriding the physics/reward config, e.g.
      `{"physics": {"dispersion": False, "enable_wind": True}}`.
    * `numeric_info`: `True` gives fixed-shape numeric infos (outcome code,
      NaN-padded obstacles; :mod:`sasc.envs.info`), e.g. for
      `minari.DataCollector(record_infos=True)`.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": FPS}

    def __init__(
        self,
        layout: str | Layout = "open",
        render_mode: str | None = None,
        config: dict[str, Any] | None = None,
        numeric_info: bool = False,
    ) -> None:
        if not isinstance(numeric_info, bool):
            raise TypeError(f"numeric_info: expected a bool, got {numeric_info!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode: expected one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.layout = resolve_layout(layout)
        self.config = dict(config or {})
        self._core = _sasc.LanderCore(
            self.layout.to_json(), json.dumps(self.config) if config else None
        )
        self.observation_space = observation_space(self.layout)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.render_mode = render_mode
        self.finish_x = float(self.layout.finish_x)
        self._bounds = np.array(self.layout.bounds, dtype=np.float64)
        self._ground_y = float(self.layout.ground_y)
        self.numeric_info = numeric_info
        self._k = max_obstacles(self.layout)
        self._renderer: Renderer | None = None
        self._window: Any = None  # pygame Surface of the human window
        self._clock: Any = None

    @property
    def core(self) -> _sasc.LanderCore:
        """The Rust core (for renderers, tests and the safety autonomy)."""
        return self._core

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode.

        Args:
            seed: Seeds `self.np_random`, from which the Rust seed is drawn.
            options: May hold `initial_state` (6 floats) to start exactly there.

        Returns:
            `(observation, info)`.
        """
        super().reset(seed=seed)
        rust_seed = int(self.np_random.integers(0, 2**63 - 1))
        initial = options.get("initial_state") if options else None
        # Observation and info are built in Rust, every array fresh (users
        # keep infos; Gymnasium's checker rejects infos sharing data).
        obs, info = self._core.reset(rust_seed, initial)
        if self.numeric_info:
            info = numeric_info(info, self._k)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Advances 1/50 s.

        Args:
            action: `[main, side]`, shape (2,).

        Returns:
            `(observation, reward, terminated, truncated, info)`.

        Raises:
            ValueError: `action` has the wrong shape or non-finite values.
            sasc.errors.StateError: the episode already ended.
        """
        # One Rust call validates the action (ValueError naming `action`),
        # steps, and builds a fresh observation and info.
        obs, reward, terminated, info = self._core.step(action)
        if self.numeric_info:
            info = numeric_info(info, self._k)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def get_keys_to_action(self) -> dict[tuple[int, ...], np.ndarray]:
        """Key map for ``gymnasium.utils.play`` (needs pygame): every combination of
        main and side keys of :data:`sasc.envs.keys.KEYBOARD` (arrows, or W/A/D) ->
        the action of ``sasc.operators.human.keys_to_action``. Use
        ``play(env, noop=np.array(sasc.envs.keys.NOOP))``.
        """
        import itertools

        import pygame

        from sasc.envs.keys import KEYBOARD
        from sasc.operators.human import keys_to_action

        names = list(KEYBOARD)
        mapping: dict[tuple[int, ...], np.ndarray] = {}
        for layout in range(len(KEYBOARD["up"])):  # arrows, then W/A/D
            codes = {k: getattr(pygame, KEYBOARD[k][layout]) for k in names}
            for held in itertools.product((False, True), repeat=len(names)):
                if any(held):
                    keys = tuple(sorted(codes[k] for k, h in zip(names, held, strict=True) if h))
                    pressed = dict(zip(names, held, strict=True))
                    mapping[keys] = np.array(keys_to_action(pressed), dtype=np.float32)
        return mapping

    def _scene(self) -> dict[str, Any]:
        return self._core.scene()

    def render(self) -> np.ndarray | None:
        """An RGB frame (`rgb_array`) or a window update (`human`)."""
        self._renderer = renderer_for(self, self._renderer)
        if self._renderer is None:
            return None
        frame = self._renderer.frame(self._scene())
        if self.render_mode == "rgb_array":
            return frame
        import pygame

        if self._window is None:
            pygame.display.init()
            self._window = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
            self._clock = pygame.time.Clock()
        surf = pygame.surfarray.make_surface(frame.swapaxes(0, 1))
        self._window.blit(surf, (0, 0))
        pygame.event.pump()
        pygame.display.flip()
        self._clock.tick(self.metadata["render_fps"])
        return None

    def close(self) -> None:
        """Closes the window, if any (safe to call twice)."""
        if self._window is not None:
            import pygame

            pygame.display.quit()
            self._window = None
