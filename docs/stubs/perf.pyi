# Fragment of sasc/_sasc.pyi: what the perf helper added to LanderCore
# (crates/sasc-py/src/env.rs). Everything else in LanderCore/BatchLander is
# unchanged (see the env helper's fragment).
import numpy as np
from numpy.typing import ArrayLike, NDArray

class LanderCore:
    def gym_reset(
        self, seed: int, initial_state: ArrayLike | None = None
    ) -> tuple[NDArray[np.float32], dict]:
        """reset(seed) or reset_to(seed, initial_state), returning
        (observation float32 (6,), info) exactly as sasc.envs.LanderEnv.reset."""
    def gym_step(
        self, action: ArrayLike
    ) -> tuple[NDArray[np.float32], float, bool, dict]:
        """One step returning (observation float32 (6,), reward, terminated, info)
        as sasc.envs.LanderEnv.step (less truncated); fresh arrays every call.
        Raises InvalidArgumentError (ValueError) naming `action` for a wrong shape
        or non-finite values, StateError after the episode ended."""
