# Fragment of sasc/_sasc.pyi: the imitation room (crates/sasc-py/src/mlp.rs).
from os import PathLike

import numpy as np
from numpy.typing import ArrayLike, NDArray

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
