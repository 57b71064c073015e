"""Imitation learning from demonstrations made under safety-aware shared control.

- :mod:`~sasc.imitation.dataset`: successful shared-control trials as (state, u_h) pairs;
- :mod:`~sasc.imitation.policy`: the paper's classifier network and its discretisation;
- :mod:`~sasc.imitation.train`: seeded behaviour cloning with early stopping;
- :mod:`~sasc.imitation.export`: the Rust forward pass (``sasc._sasc.MlpPolicy``);
- :mod:`~sasc.imitation.evaluate`: pi_il and pi_il-sc rollouts and their summary;
- :mod:`~sasc.imitation.pipeline`: train per environment + evaluate a study run;
- :mod:`~sasc.imitation.cli`: ``sasc il train`` / ``sasc il eval`` / ``study run --with-il``.

torch is needed for training (``pip install sasc[il]``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

# Imported on first use (PEP 562), so that ``sasc --help`` and ``sasc study ...``
# do not pay for importing torch (seconds on a loaded machine).
_LAZY = {
    "Demonstrations": "sasc.imitation.dataset",
    "Trajectory": "sasc.imitation.dataset",
    "load_demonstrations": "sasc.imitation.dataset",
    "BCNet": "sasc.imitation.policy",
    "Discretisation": "sasc.imitation.policy",
    "ILPolicy": "sasc.imitation.policy",
    "PolicyConfig": "sasc.imitation.policy",
    "TrainConfig": "sasc.imitation.train",
    "TrainResult": "sasc.imitation.train",
    "train_policy": "sasc.imitation.train",
    "run_il": "sasc.imitation.pipeline",
    "train_run": "sasc.imitation.pipeline",
}

if TYPE_CHECKING:
    from sasc.imitation.dataset import Demonstrations, Trajectory, load_demonstrations
    from sasc.imitation.pipeline import run_il, train_run
    from sasc.imitation.policy import BCNet, Discretisation, ILPolicy, PolicyConfig
    from sasc.imitation.train import TrainConfig, TrainResult, train_policy


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'sasc.imitation' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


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
    "run_il",
    "train_policy",
    "train_run",
]
