"""``sasc bench summary DIR [DIR ...]``: benchmark runs on several seeds, by world group.

Each ``DIR`` is one ``sasc bench safety --seed S`` output (its ``results.json``). Per
world group x operator group x column (``WORLD_GROUPS``, ``OPERATOR_GROUPS``) and per
run, the cells' episodes are summed: crashes, successes, episodes, and under shared
control the crash attribution; across runs every count is reported as mean +- sd (the
attribution as its mean). Writes ``summary.json`` and ``summary.md``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sasc.analysis.stats import mean_sd
from sasc.bench.episode import ATTRIBUTIONS
from sasc.bench.matrix import ALONE, OPERATOR_GROUPS, WORLD_GROUPS
from sasc.errors import InvalidArgumentError
from sasc.study.files import atomic_write_bytes, read_json

#: The counts summed per group and run.
COUNTS = ("crashes", "successes", "episodes")


def _order(world_group: str, operator_group: str) -> tuple[int, int]:
    return list(WORLD_GROUPS).index(world_group), list(OPERATOR_GROUPS).index(operator_group)


def _load(run: Path) -> dict[str, Any]:
    path = Path(run) / "results.json"
    if not path.exists():
        raise InvalidArgumentError(f"runs: {run} has no results.json (not a benchmark output)")
    return read_json(path, "benchmark results")


def group_counts(data: dict[str, Any]) -> dict[tuple[str, str, str], dict[str, Any]]:
    """One run's counts per (world group, operator group, column); absent groups left out."""
    out: dict[tuple[str, str, str], dict[str, Any]] = {}
    for c in data["cells"]:
        if "unavailable" in c:
            continue
        spec = c["cell"]
        for wg, worlds in WORLD_GROUPS.items():
            if spec["world"] not in worlds:
                continue
            for og, ops in OPERATOR_GROUPS.items():
                if spec["operator"] not in ops:
                    continue
                key = (wg, og, spec["column"])
                g = out.setdefault(key, {**dict.fromkeys(COUNTS, 0), "attribution": {}})
                n = int(c["n"])
                g["episodes"] += n
                g["crashes"] += round(c["crash"] * n)
                g["successes"] += round(c["success"] * n)
                for a in ATTRIBUTIONS:
                    g["attribution"][a] = g["attribution"].get(a, 0) + c["attribution"][a]
    return out


def summarise_runs(runs: Sequence[str | Path]) -> dict[str, Any]:
    """Every group's counts as mean/sd over runs (a group missing from a run is skipped).

    Groups come in table order: world group, operator group, then the columns in the
    order the runs list them (alone, then each configuration).
    """
    if not runs:
        raise InvalidArgumentError("runs: expected at least one benchmark directory")
    loaded = [_load(Path(r)) for r in runs]
    per_run = [group_counts(d) for d in loaded]
    columns = list(dict.fromkeys(c["cell"]["column"] for d in loaded for c in d["cells"]))
    keys = sorted(
        {k for p in per_run for k in p}, key=lambda k: (*_order(k[0], k[1]), columns.index(k[2]))
    )
    groups = []
    for key in keys:
        present = [p[key] for p in per_run if key in p]
        entry: dict[str, Any] = {"world_group": key[0], "operator_group": key[1]}
        entry["column"] = key[2]
        entry.update({m: mean_sd(g[m] for g in present) for m in COUNTS})
        entry["attribution"] = {
            a: mean_sd(g["attribution"].get(a, 0) for g in present)["mean"] for a in ATTRIBUTIONS
        }
        groups.append(entry)
    seeds = [d.get("settings", {}).get("seed") for d in loaded]
    return {"runs": [str(r) for r in runs], "seeds": seeds, "columns": columns, "groups": groups}


def _ms(cell: dict[str, Any]) -> str:
    if cell["mean"] is None:
        return "n/a"
    sd = "" if cell["sd"] is None else f" ± {cell['sd']:.0f}"
    return f"{cell['mean']:.0f}{sd}"


def markdown(summary: dict[str, Any]) -> str:
    """Rows world group / operator group; per column crashes, successes of episodes."""
    cols = summary["columns"]
    by = {(g["world_group"], g["operator_group"], g["column"]): g for g in summary["groups"]}
    rows = sorted(
        {(g["world_group"], g["operator_group"]) for g in summary["groups"]},
        key=lambda r: _order(*r),
    )
    lines = [
        f"Safety benchmark over seeds {' '.join(str(s) for s in summary['seeds'])}: per world "
        "group and operator group, crashes / successes (mean ± sd over seeds) of the "
        "episodes; shared columns add the crash attribution m(issed) / a(utonomy failed) / "
        "x (mixed), mean over seeds.\n",
        "| worlds | operators | " + " | ".join(cols) + " |",
        "| --- | --- | " + " | ".join("---" for _ in cols) + " |",
    ]
    for wg, og in rows:
        entries = []
        for col in cols:
            g = by.get((wg, og, col))
            if g is None:
                entries.append("")
                continue
            text = f"{_ms(g['crashes'])} / {_ms(g['successes'])} of {g['episodes']['mean']:.0f}"
            if col != ALONE:
                a = g["attribution"]
                text += f", m{a['missed']:.0f}/a{a['autonomy_failed']:.0f}/x{a['mixed']:.0f}"
            entries.append(text)
        lines.append(f"| {wg} | {og} | " + " | ".join(entries) + " |")
    return "\n".join(lines) + "\n"


def write_summary(runs: Sequence[str | Path], out: str | Path) -> Path:
    """Writes ``out/summary.json`` and ``out/summary.md``; returns the markdown's path."""
    summary = summarise_runs(runs)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out / "summary.json", json.dumps(summary, indent=1).encode())
    atomic_write_bytes(out / "summary.md", markdown(summary).encode())
    return out / "summary.md"


__all__ = ["COUNTS", "group_counts", "markdown", "summarise_runs", "write_summary"]
