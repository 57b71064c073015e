"""``load_trials(run, as_=...)``: a run's trial table as typed data frames.

Reads through :func:`sasc.study.storage.load_trials` and checks every row
against the shipped schema (:mod:`sasc.data.schema`) when a frame is asked
for. Column dtypes: the schema's integers as int64, numbers as float64
(``min_clearance`` is inf without obstacles), strings as pandas ``string`` /
polars ``Categorical`` for the enum columns (``group``, ``env``,
``paradigm``, ``outcome``) and ``Utf8`` for ``trial_id``.
"""

from __future__ import annotations

import os
from typing import Any, Literal

from sasc.errors import InvalidArgumentError
from sasc.study import storage

#: Frame libraries :func:`load_trials` returns.
FRAME_KINDS = ("pandas", "polars")


def _dtypes() -> dict[str, str]:
    """Column -> "int" | "float" | "category" | "str", from the trials schema."""
    from sasc.data.schema import load_schema

    props = load_schema("trials")["properties"]
    kinds = {"integer": "int", "number": "float"}
    return {
        c: kinds.get(p["type"], "category" if "enum" in p else "str")
        for c, p in ((c, props[c]) for c in storage.TRIAL_COLUMNS)
    }


def load_trials(run_dir: str | os.PathLike, as_: Literal["pandas", "polars"] | None = None) -> Any:
    """The trials of a run: a list of row dicts (default), or a typed frame.

    Args:
        run_dir: the run directory.
        as_: ``None`` (list of dicts, as :func:`sasc.study.storage.load_trials`),
            ``"pandas"`` or ``"polars"`` (``pip install sasc[data]``).

    Raises:
        InvalidArgumentError: unknown ``as_``, or a row that breaks the schema.
    """
    if as_ is not None and as_ not in FRAME_KINDS:
        raise InvalidArgumentError(f"as_: expected None or one of {FRAME_KINDS}, got {as_!r}")
    rows = storage.load_trials(run_dir)
    if as_ is None:
        return rows
    from sasc.data.schema import check_trials

    check_trials(rows)
    columns = {c: [r[c] for r in rows] for c in storage.TRIAL_COLUMNS}
    kinds = _dtypes()
    if as_ == "pandas":
        import pandas as pd

        pandas_types = {"int": "int64", "float": "float64", "category": "category", "str": "string"}
        return pd.DataFrame(
            {c: pd.Series(v, dtype=pandas_types[kinds[c]]) for c, v in columns.items()}
        )
    import polars as pl

    polars_types = {
        "int": pl.Int64,
        "float": pl.Float64,
        "category": pl.Categorical,
        "str": pl.Utf8,
    }
    return pl.DataFrame([pl.Series(c, v, dtype=polars_types[kinds[c]]) for c, v in columns.items()])
