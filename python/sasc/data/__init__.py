"""Data interchange: Minari datasets of study runs and the run files' schemas.

- :mod:`sasc.data.minari_export`: :func:`to_minari` (``sasc data to-minari``);
- :mod:`sasc.data.schema`: JSON Schemas of ``trials.csv``, the trajectory
  files and ``config.json``, shipped in ``sasc/data/schemas/``;
- :mod:`sasc.data.cli`: the ``sasc data`` subcommands.
"""

from __future__ import annotations

from sasc.data.schema import SCHEMAS, check_config, check_trajectory, check_trials, load_schema

__all__ = ["SCHEMAS", "check_config", "check_trajectory", "check_trials", "load_schema"]
