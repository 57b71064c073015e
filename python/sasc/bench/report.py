"""The benchmark's markdown table and heat-map of crash rates."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def _row(c: dict[str, Any]) -> str:
    return f"{c['cell']['world']} / {c['cell']['operator']}"


def _row_col(cells: list[dict[str, Any]]) -> tuple[list[str], list[str]]:
    rows, cols = [], []
    for c in cells:
        spec = c["cell"]
        row = _row(c)
        if row not in rows:
            rows.append(row)
        if spec["column"] not in cols:
            cols.append(spec["column"])
    return rows, cols


def _entry(c: dict[str, Any]) -> str:
    if "unavailable" in c:
        return "n/a"
    text = f"{c['success']:.0%} / {c['crash']:.0%} / {c['timeout']:.0%}"
    if c["spec_shared"]:
        a = c["attribution"]
        text += f", int {c['intervention']:.0%}"
        if sum(a.values()):
            text += f", m{a['missed']}/a{a['autonomy_failed']}/x{a['mixed']}"
    return text


def markdown_table(data: dict[str, Any]) -> str:
    """Rows world / operator, columns alone and shared per configuration.

    Each entry: success / crash / timeout shares; under shared control also the mean
    intervention share and the crash attribution counts (missed / autonomy failed /
    mixed).
    """
    cells = data["cells"]
    rows, cols = _row_col(cells)
    by = {
        (f"{c['cell']['world']} / {c['cell']['operator']}", c["cell"]["column"]): c for c in cells
    }
    lines = [
        "| world / operator | " + " | ".join(cols) + " |",
        "| --- | " + " | ".join("---" for _ in cols) + " |",
    ]
    for r in rows:
        entries = []
        for col in cols:
            c = by.get((r, col))
            entries.append(
                "" if c is None else _entry({**c, "spec_shared": col.startswith("shared")})
            )
        lines.append(f"| {r} | " + " | ".join(entries) + " |")
    s = data.get("settings", {})
    layouts = f", random layouts of seed {s['layout_seed']}" if s.get("layout_seed") else ""
    population = ", the population operator from a given PopulationConfig (results.json)"
    population = population if s.get("population") else ""
    head = (
        f"Safety benchmark, seed {s.get('seed')}, {s.get('episodes')} episodes per cell"
        f"{layouts}{population}. "
        "Entries: success / crash / timeout; shared: intervention share, crash attribution "
        "m(issed) / a(utonomy failed) / x (mixed) over the last 0.5 s before contact.\n\n"
    )
    return head + "\n".join(lines) + "\n"


def heatmap(data: dict[str, Any], path: Path) -> Path:
    """Crash share per row (world / operator) and column as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = data["cells"]
    rows, cols = _row_col(cells)
    grid = np.full((len(rows), len(cols)), np.nan)
    for c in cells:
        if "unavailable" in c:
            continue
        grid[rows.index(_row(c)), cols.index(c["cell"]["column"])] = c["crash"]
    fig, ax = plt.subplots(figsize=(2.0 + 1.6 * len(cols), 1.0 + 0.22 * len(rows)))
    im = ax.imshow(grid, cmap="Reds", vmin=0.0, vmax=1.0, aspect="auto")
    ax.set_xticks(range(len(cols)), cols)
    ax.set_yticks(range(len(rows)), rows, fontsize=7)
    for (i, j), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.0%}", ha="center", va="center", fontsize=6)
    fig.colorbar(im, ax=ax, label="crash share")
    ax.set_title("sasc bench safety: crashes")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_outputs(out: Path, data: dict[str, Any]) -> None:
    """``table.md`` and ``heatmap.png`` under ``out``."""
    (out / "table.md").write_text(markdown_table(data))
    heatmap(data, out / "heatmap.png")


__all__ = ["heatmap", "markdown_table", "write_outputs"]
