"""The behaviour-cloning network pi_il and its action discretisation.

The paper (Section 4.2.3) casts control as classification: each axis of the
action ``[main, side]`` is discretised to ``-1.0 .. 1.0`` in steps of ``0.5``
(5 values), the 6-D state goes through hidden layers of 32, 64 and 64 ReLU
units, and a softmax output is trained with categorical cross-entropy.

Head layout. ``"factored"`` (the default) has two 5-way softmax heads, one per
axis; ``"joint"`` has one 25-way head over (main, side) pairs. We default to
factored because the operator drives the two axes with two separate joysticks
(paper Section 4.3), so the axes are close to conditionally independent given
the state; two 5-way heads need 10 outputs instead of 25 and see every class of
an axis in far more examples, which matters with a few dozen demonstrations.
The joint head is there for operators whose axes are coupled.

Input normalisation (the training set's per-feature mean and standard
deviation) is part of the module as buffers, so it travels with the
``state_dict`` and with the Rust export.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from sasc.errors import InvalidArgumentError, ModelFormatError

STATE_DIM = 6
ACTION_DIM = 2
#: The paper's discretisation of each action axis.
DEFAULT_VALUES: tuple[float, ...] = (-1.0, -0.5, 0.0, 0.5, 1.0)
#: The paper's hidden layer widths.
DEFAULT_HIDDEN: tuple[int, ...] = (32, 64, 64)
HEADS = ("factored", "joint")
CONFIG_FORMAT = "sasc-il-policy"


@dataclass(frozen=True)
class Discretisation:
    """Maps continuous actions to class indices and back.

    Args:
        values: the discrete values of each axis, strictly increasing.
    """

    values: tuple[float, ...] = DEFAULT_VALUES

    def __post_init__(self) -> None:
        v = np.asarray(self.values, dtype=float)
        if v.ndim != 1 or v.size < 2 or not np.all(np.isfinite(v)) or np.any(np.diff(v) <= 0):
            raise InvalidArgumentError(
                f"values: expected >= 2 strictly increasing finite numbers, got {self.values!r}"
            )

    @property
    def n(self) -> int:
        """Number of values per axis."""
        return len(self.values)

    def to_class(self, actions: np.ndarray) -> np.ndarray:
        """Nearest value's index for every entry (ties go to the lower value).

        Args:
            actions: array of any shape with finite entries.

        Returns:
            int64 array of the same shape, entries in ``[0, n)``.
        """
        a = np.asarray(actions, dtype=float)
        if not np.all(np.isfinite(a)):
            raise InvalidArgumentError("actions: expected finite values")
        v = np.asarray(self.values)
        return np.abs(a[..., None] - v).argmin(axis=-1).astype(np.int64)

    def to_value(self, classes: np.ndarray) -> np.ndarray:
        """The value of every class index.

        Args:
            classes: integer array, entries in ``[0, n)``.

        Returns:
            float64 array of the same shape.
        """
        c = np.asarray(classes)
        if c.size and (c.min() < 0 or c.max() >= self.n):
            raise InvalidArgumentError(f"classes: expected integers in [0, {self.n})")
        return np.asarray(self.values, dtype=float)[c]

    def joint(self, classes: np.ndarray) -> np.ndarray:
        """Per-axis classes ``(..., 2)`` to joint classes ``main * n + side``."""
        c = np.asarray(classes)
        return c[..., 0] * self.n + c[..., 1]

    def split(self, joint: np.ndarray) -> np.ndarray:
        """Joint classes to per-axis classes ``(..., 2)``."""
        j = np.asarray(joint)
        return np.stack([j // self.n, j % self.n], axis=-1)


@dataclass(frozen=True)
class PolicyConfig:
    """Architecture of a behaviour-cloning network.

    Args:
        hidden: hidden layer widths (the paper: 32, 64, 64).
        values: discrete values per action axis.
        head: ``"factored"`` (two per-axis heads) or ``"joint"`` (one head over pairs).
    """

    hidden: tuple[int, ...] = DEFAULT_HIDDEN
    values: tuple[float, ...] = DEFAULT_VALUES
    head: str = "factored"

    def __post_init__(self) -> None:
        if self.head not in HEADS:
            raise InvalidArgumentError(f"head: expected one of {HEADS}, got {self.head!r}")
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise InvalidArgumentError(f"hidden: expected positive widths, got {self.hidden!r}")
        Discretisation(tuple(self.values))

    @property
    def discretisation(self) -> Discretisation:
        return Discretisation(tuple(self.values))

    @property
    def n_outputs(self) -> int:
        n = len(self.values)
        return ACTION_DIM * n if self.head == "factored" else n * n


class BCNet(nn.Module):
    """State -> logits classifier with normalisation buffers.

    Args:
        config: the architecture.
        mean: per-feature input mean ``(6,)`` (default zeros).
        std: per-feature input standard deviation ``(6,)`` (default ones).
    """

    def __init__(
        self,
        config: PolicyConfig,
        mean: np.ndarray | None = None,
        std: np.ndarray | None = None,
    ) -> None:
        super().__init__()
        self.config = config
        mean = np.zeros(STATE_DIM) if mean is None else np.asarray(mean, dtype=np.float32)
        std = np.ones(STATE_DIM) if std is None else np.asarray(std, dtype=np.float32)
        if mean.shape != (STATE_DIM,) or std.shape != (STATE_DIM,) or np.any(std <= 0):
            raise InvalidArgumentError("mean/std: expected shape (6,) with std > 0")
        self.register_buffer("input_mean", torch.as_tensor(mean, dtype=torch.float32))
        self.register_buffer("input_std", torch.as_tensor(std, dtype=torch.float32))
        layers: list[nn.Module] = []
        width = STATE_DIM
        for h in config.hidden:
            layers += [nn.Linear(width, int(h)), nn.ReLU()]
            width = int(h)
        layers.append(nn.Linear(width, config.n_outputs))
        self.body = nn.Sequential(*layers)

    def forward(self, states: torch.Tensor) -> torch.Tensor:
        """Logits ``(n, n_outputs)`` for raw (unnormalised) states ``(n, 6)``."""
        return self.body((states - self.input_mean) / self.input_std)

    def linear_layers(self) -> list[nn.Linear]:
        """The dense layers, input first."""
        return [m for m in self.body if isinstance(m, nn.Linear)]


def check_states(states: Any, name: str = "states") -> np.ndarray:
    """Validates states as a finite float64 ``(n, 6)`` array (a ``(6,)`` row is allowed).

    Raises:
        InvalidArgumentError: wrong shape or non-finite values.
    """
    s = np.asarray(states, dtype=np.float64)
    if s.ndim == 1:
        s = s[None, :]
    if s.ndim != 2 or s.shape[1] != STATE_DIM:
        raise InvalidArgumentError(f"{name}: expected shape (n, 6), got {s.shape}")
    if not np.all(np.isfinite(s)):
        bad = np.argwhere(~np.isfinite(s))[0]
        raise InvalidArgumentError(f"{name}: expected finite values, non-finite at {tuple(bad)}")
    return s


@dataclass
class ILPolicy:
    """A trained pi_il: the network, its architecture, and training metadata.

    Args:
        net: the torch module (in eval mode for inference).
        config: its architecture.
        metadata: free-form training metadata (stored in the JSON configuration).
    """

    net: BCNet
    config: PolicyConfig
    metadata: dict[str, Any] = field(default_factory=dict)

    def logits(self, states: np.ndarray) -> np.ndarray:
        """Logits ``(n, n_outputs)`` for states ``(n, 6)``."""
        s = check_states(states)
        self.net.eval()
        with torch.no_grad():
            return self.net(torch.as_tensor(s, dtype=torch.float32)).double().numpy()

    def classes(self, states: np.ndarray) -> np.ndarray:
        """Per-axis class indices ``(n, 2)`` (argmax per head)."""
        return self.decode_classes(self.logits(states))

    def decode_classes(self, logits: np.ndarray) -> np.ndarray:
        """Logits ``(n, n_outputs)`` to per-axis classes ``(n, 2)``."""
        n = len(self.config.values)
        if self.config.head == "factored":
            return np.stack([logits[:, :n].argmax(1), logits[:, n:].argmax(1)], axis=1)
        return self.config.discretisation.split(logits.argmax(1))

    def act_batch(self, states: np.ndarray) -> np.ndarray:
        """Discretised actions ``(n, 2)`` for states ``(n, 6)``."""
        return self.config.discretisation.to_value(self.classes(states))

    def act(self, state: np.ndarray) -> np.ndarray:
        """Discretised action ``(2,)`` for one state ``(6,)``."""
        s = np.asarray(state, dtype=np.float64)
        if s.shape != (STATE_DIM,):
            raise InvalidArgumentError(f"state: expected shape (6,), got {s.shape}")
        return self.act_batch(s[None])[0]

    def config_dict(self) -> dict[str, Any]:
        """The JSON configuration stored next to the weights."""
        return {
            "format": CONFIG_FORMAT,
            "version": 1,
            "architecture": {
                "input_dim": STATE_DIM,
                "hidden": list(self.config.hidden),
                "activation": "relu",
                "head": self.config.head,
                "n_outputs": self.config.n_outputs,
            },
            "discretisation": {"values": list(self.config.values)},
            "normalisation": {
                "mean": self.net.input_mean.tolist(),
                "std": self.net.input_std.tolist(),
            },
            "training": self.metadata,
        }

    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Writes ``<path>.pt`` (the state_dict) and ``<path>.json`` (configuration).

        Args:
            path: file stem; a ``.pt`` suffix is allowed and replaced.

        Returns:
            The two paths written.
        """
        stem = Path(path).with_suffix("")
        stem.parent.mkdir(parents=True, exist_ok=True)
        pt, js = stem.with_suffix(".pt"), stem.with_suffix(".json")
        _atomic(pt, lambda p: torch.save(self.net.state_dict(), p))
        text = json.dumps(self.config_dict(), indent=2, sort_keys=True)
        _atomic(js, lambda p: Path(p).write_text(text))
        return pt, js

    @classmethod
    def load(cls, path: str | Path) -> ILPolicy:
        """Loads a policy saved by :meth:`save` without unpickling code.

        Args:
            path: the ``.pt`` or ``.json`` file, or their common stem.

        Raises:
            ModelFormatError: missing files or a configuration that does not fit.
        """
        stem = Path(path).with_suffix("")
        pt, js = stem.with_suffix(".pt"), stem.with_suffix(".json")
        if not pt.exists() or not js.exists():
            raise ModelFormatError(f"path: expected {pt} and {js} to exist")
        cfg = read_policy_json(js)
        if not isinstance(cfg, dict) or cfg.get("format") != CONFIG_FORMAT:
            raise ModelFormatError(f"{js}: format must be {CONFIG_FORMAT!r}")
        try:
            arch = cfg["architecture"]
            config = PolicyConfig(
                hidden=tuple(arch["hidden"]),
                values=tuple(cfg["discretisation"]["values"]),
                head=arch["head"],
            )
        except (KeyError, TypeError, ValueError) as e:
            raise ModelFormatError(
                f"{js}: bad policy configuration ({type(e).__name__}: {e})"
            ) from None
        net = BCNet(config)
        try:
            state = torch.load(pt, weights_only=True)
        except Exception as e:  # torch raises RuntimeError, EOFError, pickle errors, ...
            raise ModelFormatError(
                f"{pt}: unreadable weights file (truncated or damaged: {type(e).__name__}: {e})"
            ) from None
        try:
            net.load_state_dict(state)
        except (RuntimeError, TypeError, AttributeError) as e:
            raise ModelFormatError(f"{pt}: weights do not fit {js}: {e}") from e
        net.eval()
        return cls(net=net, config=config, metadata=cfg.get("training", {}))


def read_policy_json(path: str | Path) -> Any:
    """Parse a policy JSON file (configuration or export); errors name the file.

    Raises:
        ModelFormatError: the file cannot be read, is not UTF-8 or not valid JSON.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
        return json.loads(text)
    except OSError as e:
        raise ModelFormatError(f"{path}: cannot read the policy file ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise ModelFormatError(f"{path}: the policy file is not UTF-8 text ({e})") from None
    except json.JSONDecodeError as e:
        raise ModelFormatError(
            f"{path}: the policy file is not valid JSON (truncated?): {e.msg} at line "
            f"{e.lineno} column {e.colno}"
        ) from None


def _atomic(path: Path, write) -> None:
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    tmp.replace(path)


def config_from_dict(d: dict[str, Any]) -> PolicyConfig:
    """A :class:`PolicyConfig` from a plain dict (e.g. parsed CLI arguments)."""
    fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
    return PolicyConfig(**fields)


__all__ = [
    "ACTION_DIM",
    "DEFAULT_HIDDEN",
    "DEFAULT_VALUES",
    "STATE_DIM",
    "BCNet",
    "Discretisation",
    "ILPolicy",
    "PolicyConfig",
    "check_states",
    "read_policy_json",
    "config_from_dict",
]
