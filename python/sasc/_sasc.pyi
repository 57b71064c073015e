"""Type stubs of the compiled extension `sasc._sasc` (checked by mypy.stubtest)."""

from collections.abc import Sequence
from os import PathLike
from typing import Any, Literal, final

import numpy as np
import numpy.typing as npt
from numpy.typing import ArrayLike, NDArray
from typing_extensions import Self, Unpack

from sasc.control.options import ControllerOptions

_F64 = npt.NDArray[np.float64]

__all__ = [
    "BatchLander",
    "Edmd",
    "KoopmanModel",
    "LanderCore",
    "MlpPolicy",
    "action_to_engine",
    "limits",
    "SafetyController",
    "preset_layout",
    "single_env_rate",
    "validate_layout",
]

# --- env room ---
# Fragment of sasc/_sasc.pyi: the physics rooms (env helper).

def preset_layout(name: str) -> str:
    """JSON of a preset layout: "open", "moving" or "passage"."""

def validate_layout(json: str) -> None:
    """Raises sasc.errors.LayoutError (ValueError) saying what is wrong."""

def limits() -> dict[str, float]:
    """The documented input limits of the core by name (docs/limits.md)."""

def action_to_engine(main: float, side: float) -> tuple[float, float]:
    """The env's engine command (main power, signed side power) for a stick command."""

def single_env_rate(layout_json: str, steps: int) -> float:
    """Steps/s of one env in a Rust loop (random actions, resets included)."""

@final
class LanderCore:
    """One lander episode; states are [x, y, theta, vx, vy, omega] of the hull COM."""

    def __new__(cls, layout_json: str, config_json: str | None = None) -> Self: ...
    def reset(
        self, seed: int, initial_state: ArrayLike | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """(observation float32 (6,), info) as LanderEnv.reset; the float64 state is `state`."""
    def step(self, action: ArrayLike) -> tuple[NDArray[np.float32], float, bool, dict[str, Any]]:
        """One step: (observation float32 (6,), reward, terminated, info); fresh arrays."""
    def record_start(self, max_steps: int) -> None:
        """Start recording at the current (just reset) instant; max_steps >= 1."""
    def step_record(
        self, main: float, side: float, controller: SafetyController | None = None
    ) -> tuple[
        tuple[float, float, float, float, float, float], float, str | None, bool, float, float
    ]:
        """One recorded step (state, time, outcome, airborne, applied main, applied side);
        with a controller, it decides on the pre-step state and context, then steps."""
    def obstacle_list(self) -> list[tuple[float, float, float, float, float]]:
        """Current obstacles as (cx, cy, r, vx, vy) tuples."""
    def record_finish(self) -> dict[str, NDArray[Any]]:
        """t, states, u_h, u_a, u, mode, obstacles (NaN-padded), clearance."""
    @property
    def state(self) -> NDArray[np.float64]: ...
    @property
    def time(self) -> float: ...
    @property
    def outcome(self) -> str | None: ...
    @property
    def engine(self) -> NDArray[np.float64]: ...
    @property
    def leg_contacts(self) -> tuple[bool, bool]: ...
    @property
    def clearance(self) -> float: ...
    @property
    def layout_json(self) -> str: ...
    @property
    def total_mass(self) -> float: ...
    def obstacles(self) -> NDArray[np.float64]: ...  # (k, 5)
    def safety_context(self) -> dict[str, object]: ...  # ground_y, bounds (4,), obstacles (k, 5)
    def scene(self) -> dict[str, Any]:
        """What the renderer draws: hull (6, 2), legs (2, 4, 2), obstacles (k, 5), engine,
        hull_pose."""
    def leg_poses(self) -> NDArray[np.float64]: ...  # (2, 3) x, y, angle

@final
class BatchLander:
    """n episodes stepped together (GIL released), auto-reset, optional time limit."""

    def __new__(
        cls,
        layout_json: str,
        n: int,
        seed: int,
        config_json: str | None = None,
        max_steps: int = 0,
    ) -> Self: ...
    @property
    def num_envs(self) -> int: ...
    def set_threads(self, threads: int) -> None: ...
    def set_autoreset(self, mode: Literal["same_step", "next_step"]) -> None:
        """When finished episodes reset: in the step that ended them, or in the next one."""
    def reset(self, seed: int) -> NDArray[np.float64]: ...  # (n, 6)
    def reset_envs(self, seeds: Sequence[int | None], mask: Sequence[bool]) -> NDArray[np.float64]:
        """Resets the masked envs (a seed re-seeds that env's stream alone); (n, 6) states."""
    def safety_contexts(self) -> list[dict[str, Any]]:
        """Every env's safety context (ground_y, bounds, obstacles)."""
    def scene(self, i: int) -> dict[str, Any]:
        """What the renderer draws of env i (as LanderCore.scene)."""
    def states(self) -> NDArray[np.float64]: ...  # (n, 6)
    def episode_seeds(self) -> NDArray[np.uint64]: ...  # (n,)
    def step(
        self, actions: ArrayLike
    ) -> tuple[
        NDArray[np.float64],  # states (n, 6) after auto-reset
        NDArray[np.float64],  # rewards (n,)
        NDArray[
            np.uint8
        ],  # outcome codes: 0 flying, 1 success, 2 crash_ground, 3 crash_obstacle, 4 out_of_bounds
        NDArray[np.bool_],  # truncated (n,)
        NDArray[np.float64],  # terminal states (n, 6) before auto-reset
    ]: ...

# --- control room ---
# Fragment of sasc/_sasc.pyi: the control room (Edmd, KoopmanModel, SafetyController).

@final
class Edmd:
    def __new__(
        cls,
        dt: float,
        basis: Literal["paper"] = "paper",
        input: Literal["action", "engine"] = "action",
    ) -> Self: ...
    def add_trajectory(self, states: ArrayLike, actions: ArrayLike) -> None: ...
    @property
    def n_samples(self) -> int: ...
    @property
    def n_trajectories(self) -> int: ...
    def fit(self, ridge: float = 0.0) -> KoopmanModel: ...
    def fit_sparse(
        self, threshold: float, ridge: float = 0.0, iterations: int = 10
    ) -> tuple[KoopmanModel, dict[str, Any]]: ...

@final
class KoopmanModel:
    @property
    def dt(self) -> float: ...
    @property
    def input(self) -> Literal["action", "engine"]: ...
    @property
    def basis(self) -> str: ...
    @property
    def term_names(self) -> list[str]: ...
    @property
    def n_samples(self) -> int: ...
    @property
    def coefficients(self) -> _F64: ...
    def predict(self, state: ArrayLike, u: ArrayLike) -> _F64: ...
    def rollout(self, state: ArrayLike, actions: ArrayLike) -> _F64: ...
    def jacobians(self, state: ArrayLike, u: ArrayLike) -> tuple[_F64, _F64]: ...
    def prediction_error(
        self, trajectories: Sequence[tuple[ArrayLike, ArrayLike]], steps: int
    ) -> _F64: ...
    def to_json(self) -> str: ...
    @staticmethod
    def from_json(text: str) -> KoopmanModel: ...
    def save(self, path: str | PathLike[str]) -> None: ...
    @staticmethod
    def load(path: str | PathLike[str]) -> KoopmanModel: ...

@final
class SafetyController:
    def __new__(
        cls, model: KoopmanModel, preset: str | None = None, **config: Unpack[ControllerOptions]
    ) -> Self: ...
    @staticmethod
    def presets() -> list[str]: ...
    @staticmethod
    def options(preset: str | None = None) -> dict[str, Any]:
        """Every option name with its value in `preset`, in the core's order: the keys of
        ControllerOptions and docs/control.md's option table (both tested against it)."""
    @property
    def preset(self) -> str: ...
    @property
    def model(self) -> KoopmanModel: ...
    @property
    def config(self) -> dict[str, Any]: ...
    def decide(
        self, state: ArrayLike, context: dict[str, Any], u_h: ArrayLike
    ) -> dict[str, Any]: ...
    def autonomy(self, state: ArrayLike, context: dict[str, Any]) -> _F64: ...
    def decide_batch(
        self,
        states: ArrayLike,
        contexts: dict[str, Any] | list[dict[str, Any]],
        u_h: ArrayLike,
        threads: int | None = None,
    ) -> dict[str, Any]: ...

# --- il room ---
# Fragment of sasc/_sasc.pyi: the imitation room (crates/sasc-py/src/mlp.rs).

@final
class MlpPolicy:
    """A learnt policy pi_il evaluated in Rust (dense layers + ReLU + argmax per head)."""

    @staticmethod
    def from_json(text: str) -> MlpPolicy: ...
    @staticmethod
    def load(path: str | PathLike[str]) -> MlpPolicy: ...
    def act(self, state: ArrayLike) -> NDArray[np.float64]:
        """(6,) state -> (2,) discretised action [main, side]."""
    def act_batch(self, states: ArrayLike) -> NDArray[np.float64]:
        """(n, 6) states -> (n, 2) actions; releases the GIL."""
    def logits(self, states: ArrayLike) -> NDArray[np.float64]:
        """(6,) -> (n_outputs,) or (n, 6) -> (n, n_outputs) pre-softmax logits."""
    @property
    def n_outputs(self) -> int: ...
    @property
    def values(self) -> list[float]: ...
    @property
    def head(self) -> str: ...
    @property
    def widths(self) -> list[int]: ...
