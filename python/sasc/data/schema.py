"""JSON Schemas of a study run's files, shipped in ``sasc/data/schemas/``.

``trials.schema.json`` (a row of ``trials.csv``), ``trajectory.schema.json``
(the arrays of ``trajectories/<trial_id>.npz``: shapes, dtypes, units) and
``config.schema.json``. :func:`check_trials` and :func:`check_config` validate
with ``jsonschema`` (``pip install sasc[data]``); :func:`check_trajectory`
checks the arrays against the ``x-shape``/``x-dtype`` annotations.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from sasc.errors import InvalidArgumentError

SCHEMA_DIR = Path(__file__).with_name("schemas")
#: Schema name -> file in :data:`SCHEMA_DIR`.
SCHEMAS = {
    "trials": "trials.schema.json",
    "trajectory": "trajectory.schema.json",
    "config": "config.schema.json",
}


@functools.cache
def load_schema(name: str) -> dict[str, Any]:
    """The schema ``name`` (one of :data:`SCHEMAS`) as a dict."""
    if name not in SCHEMAS:
        raise InvalidArgumentError(f"name: expected one of {sorted(SCHEMAS)}, got {name!r}")
    return json.loads((SCHEMA_DIR / SCHEMAS[name]).read_text())


def _validator(name: str) -> Any:
    import jsonschema

    return jsonschema.Draft202012Validator(load_schema(name))


def _json_number(value: Any) -> Any:
    # JSON has no inf: the schema's bounds do not apply to min_clearance = inf.
    return None if isinstance(value, float) and math.isinf(value) else value


def check_trials(rows: Iterable[dict[str, Any]]) -> None:
    """Raises InvalidArgumentError naming the first trial row and column that break the schema."""
    validator = _validator("trials")
    schema = load_schema("trials")
    for row in rows:
        plain = {k: _json_number(v) for k, v in row.items()}
        for err in validator.iter_errors(plain):
            column = err.path[0] if err.path else None
            if column is not None and plain[column] is None and row[column] is not None:
                if schema["properties"][column]["type"] == "number":
                    continue  # inf is a valid float column value (see the column's text)
            raise InvalidArgumentError(
                f"trials.csv row {row.get('trial_id')!r}, column {column!r}: {err.message}"
            )


def check_config(config: dict[str, Any]) -> None:
    """Raises InvalidArgumentError if ``config`` breaks ``config.schema.json``."""
    err = next(iter(_validator("config").iter_errors(config)), None)
    if err is not None:
        where = "/".join(str(p) for p in err.path) or "config"
        raise InvalidArgumentError(f"config.json {where}: {err.message}")


def check_trajectory(traj: dict[str, np.ndarray], trial_id: str = "?") -> None:
    """Raises InvalidArgumentError if an array's shape or dtype breaks the trajectory schema."""
    schema = load_schema("trajectory")
    missing = [k for k in schema["required"] if k not in traj]
    if missing:
        raise InvalidArgumentError(f"trajectory {trial_id}: missing arrays {missing}")
    sizes: dict[str, int] = {}
    for key, spec in schema["properties"].items():
        if key not in traj:
            continue
        arr = np.asarray(traj[key])
        shape = spec["x-shape"]
        ok = arr.ndim == len(shape) and np.dtype(spec["x-dtype"]) == arr.dtype
        for dim, want in zip(arr.shape, shape, strict=False):
            if isinstance(want, int):
                ok &= dim == want
            else:
                symbol, plus = (want[:-2], 1) if want.endswith("+1") else (want, 0)
                ok &= sizes.setdefault(symbol, dim - plus) == dim - plus
        if not ok:
            raise InvalidArgumentError(
                f"trajectory {trial_id}: {key!r} must be {spec['x-dtype']} of shape "
                f"{tuple(shape)}, got {arr.dtype} {arr.shape}"
            )
