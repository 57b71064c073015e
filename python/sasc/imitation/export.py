"""Export of a trained pi_il to the Rust forward pass (``sasc._sasc.MlpPolicy``).

The file is the ``sasc-mlp`` JSON format documented in
``crates/sasc-core/src/mlp.rs``: normalisation, discretisation, head layout and
every dense layer's weight (row-major ``(out, in)``, as torch stores it) and
bias. The f32 weights are widened to f64 (exactly) and written with enough
digits to read back exactly (serde_json's default float parser may be off by
one f64 ulp, far below the f32 precision of the weights).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sasc.errors import ModelFormatError
from sasc.imitation.policy import ILPolicy, read_policy_json

FORMAT = "sasc-mlp"
VERSION = 1


def _floats(t) -> list[float]:
    # Widening f32 -> f64 is exact and JSON round-trips f64, so Rust reads torch's numbers.
    f32 = np.asarray(t.detach().cpu().numpy(), dtype=np.float32)
    return f32.astype(np.float64).ravel().tolist()


def mlp_dict(policy: ILPolicy) -> dict:
    """The ``sasc-mlp`` export of a policy as a plain dict."""
    net = policy.net
    return {
        "format": FORMAT,
        "version": VERSION,
        "input_mean": _floats(net.input_mean),
        "input_std": _floats(net.input_std),
        "values": [float(v) for v in policy.config.values],
        "head": policy.config.head,
        "layers": [
            {
                "in": layer.in_features,
                "out": layer.out_features,
                "weight": _floats(layer.weight),
                "bias": _floats(layer.bias),
            }
            for layer in net.linear_layers()
        ],
    }


def export_mlp(policy: ILPolicy, path: str | Path) -> Path:
    """Writes the policy's ``sasc-mlp`` JSON export (atomically).

    Args:
        policy: a trained policy.
        path: destination, conventionally ``<stem>.mlp.json``.

    Returns:
        The path written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(mlp_dict(policy)))
    tmp.replace(path)
    return path


def load_mlp(path: str | Path):
    """Loads an export as a Rust ``sasc._sasc.MlpPolicy``.

    Raises:
        ModelFormatError: the file is not a valid export.
    """
    from sasc._sasc import MlpPolicy

    # Read and parse here so that every file error names the file (the Rust
    # loader reported invalid UTF-8 as a bare OSError).
    data = read_policy_json(path)
    try:
        return MlpPolicy.from_json(json.dumps(data))
    except ValueError as e:
        raise ModelFormatError(f"{path}: {e}") from None


def to_rust(policy: ILPolicy):
    """The policy as a Rust ``MlpPolicy`` without touching the disk."""
    from sasc._sasc import MlpPolicy

    return MlpPolicy.from_json(json.dumps(mlp_dict(policy)))


__all__ = ["FORMAT", "VERSION", "export_mlp", "load_mlp", "mlp_dict", "to_rust"]
