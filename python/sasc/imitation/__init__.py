"""Imitation learning from demonstrations made under safety-aware shared control.

- :mod:`~sasc.imitation.dataset`: successful shared-control trials as (state, u_h) pairs;
- :mod:`~sasc.imitation.policy`: the paper's classifier network and its discretisation;
- :mod:`~sasc.imitation.train`: seeded behaviour cloning with early stopping;
- :mod:`~sasc.imitation.export`: the Rust forward pass (``sasc._sasc.MlpPolicy``);
- :mod:`~sasc.imitation.evaluate`: pi_il and pi_il-sc rollouts and their summary;
- :mod:`~sasc.imitation.cli`: ``sasc il train`` / ``sasc il eval``.

torch is needed for training (``pip install sasc[il]``).
"""

from __future__ import annotations

from sasc.imitation.dataset import Demonstrations, Trajectory, load_demonstrations
from sasc.imitation.policy import BCNet, Discretisation, ILPolicy, PolicyConfig
from sasc.imitation.train import TrainConfig, TrainResult, train_policy

__all__ = [
    "BCNet",
    "Demonstrations",
    "Discretisation",
    "ILPolicy",
    "PolicyConfig",
    "TrainConfig",
    "TrainResult",
    "Trajectory",
    "load_demonstrations",
    "train_policy",
]
