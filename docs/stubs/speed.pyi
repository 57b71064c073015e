# Fragment of sasc/_sasc.pyi from the "speed" room: methods added to LanderCore
# (crates/sasc-py/src/env.rs) for the study's fused stepping (sasc_core::rollout).
import numpy as np
from numpy.typing import NDArray

class SafetyController: ...

class LanderCore:
    # ... existing methods (env room) ...
    def record_start(self, max_steps: int) -> None:
        """Start recording at the current (just reset) instant; max_steps >= 1."""
    def step_record(
        self, main: float, side: float, controller: SafetyController | None = None
    ) -> tuple[
        tuple[float, float, float, float, float, float],  # state after the step
        float,  # time
        str | None,  # outcome
        bool,  # airborne (no leg contact)
        float,  # applied main
        float,  # applied side
    ]:
        """One recorded step; with a controller, decide on the pre-step state and
        safety context, then step with its u. StateError when full / not started."""
    def obstacle_list(self) -> list[tuple[float, float, float, float, float]]:
        """Current obstacles as (cx, cy, r, vx, vy) tuples."""
    def record_finish(self) -> dict[str, NDArray[np.float64] | NDArray[np.int8]]:
        """t (T+1,), states (T+1, 6), u_h/u_a/u (T, 2), mode (T,) int8,
        obstacles (T+1, K, 5) NaN-padded, clearance (T+1,)."""
