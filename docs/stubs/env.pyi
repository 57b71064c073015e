# Fragment of sasc/_sasc.pyi: the physics rooms (env helper).
import numpy as np
from numpy.typing import ArrayLike, NDArray

def preset_layout(name: str) -> str:
    """JSON of a preset layout: "open", "moving" or "passage"."""

def validate_layout(json: str) -> None:
    """Raises sasc.errors.LayoutError (ValueError) saying what is wrong."""

class LanderCore:
    """One lander episode; states are [x, y, theta, vx, vy, omega] of the hull COM."""

    def __init__(self, layout_json: str, config_json: str | None = None) -> None: ...
    def reset(self, seed: int) -> NDArray[np.float64]: ...  # (6,)
    def reset_to(self, seed: int, state: ArrayLike) -> NDArray[np.float64]: ...  # (6,)
    def step(
        self, action: ArrayLike
    ) -> tuple[
        NDArray[np.float64],  # state (6,)
        float,  # reward
        str | None,  # outcome
        NDArray[np.float64],  # engine (2,) applied command
        float,  # time (s)
        tuple[bool, bool],  # leg contacts (left, right)
        float,  # clearance (inf without obstacles)
        NDArray[np.float64],  # obstacles (k, 5): cx, cy, r, vx, vy
        NDArray[np.float64] | None,  # nearest obstacle (5,)
    ]: ...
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
    def hull_polygon(self) -> NDArray[np.float64]: ...  # (6, 2) world coordinates
    def leg_polygons(self) -> NDArray[np.float64]: ...  # (2, 4, 2) [left, right]
    def hull_pose(self) -> tuple[float, float, float]: ...  # Box2D body origin x, y, angle
    def leg_poses(self) -> NDArray[np.float64]: ...  # (2, 3) x, y, angle

class BatchLander:
    """n episodes stepped together (GIL released), auto-reset, optional time limit."""

    def __init__(
        self,
        layout_json: str,
        n: int,
        seed: int,
        config_json: str | None = None,
        max_steps: int = 0,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    def set_threads(self, threads: int) -> None: ...
    def reset(self, seed: int) -> NDArray[np.float64]: ...  # (n, 6)
    def states(self) -> NDArray[np.float64]: ...  # (n, 6)
    def episode_seeds(self) -> NDArray[np.uint64]: ...  # (n,)
    def step(
        self, actions: ArrayLike
    ) -> tuple[
        NDArray[np.float64],  # states (n, 6) after auto-reset
        NDArray[np.float64],  # rewards (n,)
        NDArray[np.uint8],  # outcome codes: 0 flying, 1 success, 2 crash_ground, 3 crash_obstacle, 4 out_of_bounds
        NDArray[np.bool_],  # truncated (n,)
        NDArray[np.float64],  # terminal states (n, 6) before auto-reset
    ]: ...
