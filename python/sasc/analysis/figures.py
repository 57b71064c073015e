"""PNG figures of the report: success bars (paper Fig. 4) and trajectories (Figs. 5-6)."""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never a window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from sasc.analysis.stats import stars  # noqa: E402
from sasc.study.outcomes import EXCLUDED_OUTCOMES  # noqa: E402
from sasc.study.storage import iter_trajectories  # noqa: E402

ENV_TITLES = {
    "open": "Env 1 (open)",
    "moving": "Env 2 (moving obstacles)",
    "passage": "Env 3 (passage)",
}
COLORS = {"user": "#e0a800", "shared": "#1f77b4"}


def _bar_panel(ax, cell: dict, title: str) -> None:
    heights, errs = [], []
    for par in ("user", "shared"):
        heights.append(cell[par] if cell[par] is not None else 0.0)
        st = cell[f"{par}_participant_stats"]
        sem = st["sd"] / np.sqrt(st["n"]) if st["sd"] is not None else 0.0
        errs.append(sem)
    ax.bar([0, 1], heights, yerr=errs, color=[COLORS["user"], COLORS["shared"]], capsize=4)
    ax.set_xticks([0, 1], ["User", "Shared"])
    ax.set_ylim(0, 1.18)
    ax.set_title(title, fontsize=9)
    mark = stars(cell["wilcoxon"]["pvalue"])
    if mark:
        y = max(h + e for h, e in zip(heights, errs, strict=True)) + 0.05
        ax.plot([0, 0, 1, 1], [y, y + 0.02, y + 0.02, y], color="k", lw=0.8)
        ax.text(0.5, y + 0.03, mark, ha="center", va="bottom", fontsize=9)
    for i, (h, par) in enumerate(zip(heights, ("user", "shared"), strict=True)):
        label = "n/a" if cell[par] is None else f"{h:.0%}"
        ax.text(i, 0.02, label, ha="center", va="bottom", fontsize=8, color="white")


def success_bars(
    fig4_data: dict, envs: tuple[str, ...], path: str | Path, title: str | None = None
) -> Path:
    """Fraction of successful trials per paradigm: all envs (left) and per env (right).

    Error bars are the standard error over participants' rates; stars mark the paired
    Wilcoxon signed-rank p-value (``***`` p < 0.005, as in the paper).

    Args:
        fig4_data: output of :func:`sasc.analysis.tables.fig4`.
        envs: environment keys in display order.
        path: PNG file to write.
        title: optional figure title (which participants, when a report has several kinds).

    Returns:
        The path written.
    """
    fig, axes = plt.subplots(1, 1 + len(envs), figsize=(2.2 * (1 + len(envs)), 3.0), sharey=True)
    axes = np.atleast_1d(axes)
    _bar_panel(axes[0], fig4_data["all"], "All environments")
    for ax, env in zip(axes[1:], envs, strict=True):
        _bar_panel(ax, fig4_data["per_env"][env], ENV_TITLES.get(env, env))
    axes[0].set_ylabel("Fraction of successful trials")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _finish_x(env: str):
    # Best effort: the layout lives in the Rust core, which may not be built here.
    try:
        from sasc._sasc import preset_layout  # noqa: PLC0415

        layout = json.loads(preset_layout(env))
    except Exception:  # noqa: BLE001 - a figure without the line is still useful
        return None
    value = layout.get("finish_x") if isinstance(layout, dict) else None
    return float(value) if isinstance(value, (int, float)) else None


def trajectory_plot(
    run_dir: str | Path | Sequence[str | Path],
    env: str,
    path: str | Path,
    max_per_paradigm: int = 10,
):
    """Paths of user-only vs shared trials in one environment, with the obstacles.

    Successful trials are drawn (up to ``max_per_paradigm`` per paradigm, in protocol
    order, the run directories one after the other); a paradigm without successes shows
    its failed trials dashed instead. In the moving-obstacle env a second panel shows
    obstacle and lander x over time.

    Args:
        run_dir: the run directory, or several (a pooled report's).
        env: environment key.
        path: PNG file to write.
        max_per_paradigm: trajectories per paradigm.

    Returns:
        The path written, or None if the env has no stored trials.
    """
    dirs = [run_dir] if isinstance(run_dir, (str, Path)) else list(run_dir)

    def analysed(row: dict) -> bool:  # an aborted flight is not a failed one
        return row["outcome"] not in EXCLUDED_OUTCOMES

    def trials(par: str, success: bool):
        its = (iter_trajectories(d, analysed, env=env, paradigm=par, success=success) for d in dirs)
        return list(_take(itertools.chain.from_iterable(its), max_per_paradigm))

    picked: dict[str, list] = {}
    failed_only: dict[str, bool] = {}
    for par in ("user", "shared"):
        ok = trials(par, True)
        failed_only[par] = not ok
        picked[par] = ok or trials(par, False)
    if not any(picked.values()):
        return None
    moving = env == "moving"
    fig, axes = plt.subplots(1, 2 if moving else 1, figsize=(11 if moving else 6.5, 4.2))
    axes = np.atleast_1d(axes)
    ax = axes[0]
    drawn_static = False
    for par, items in picked.items():
        for i, (_, tr) in enumerate(items):
            s = tr["states"]
            label = None
            if i == 0:
                label = ("User-only" if par == "user" else "Shared") + (
                    " (no successful trials; failed shown)" if failed_only[par] else ""
                )
            ax.plot(
                s[:, 0],
                s[:, 1],
                ls="--" if failed_only[par] else "-",
                color=COLORS[par],
                lw=1.0,
                alpha=0.8,
                label=label,
            )
            obs = tr["obstacles"]
            if moving:
                for k in range(obs.shape[1]):
                    ax.plot(obs[:, k, 0], obs[:, k, 1], color="k", lw=0.5, alpha=0.3)
            elif not drawn_static and obs.shape[1]:
                for cx, cy, r, *_ in obs[0]:
                    if np.isfinite(r):
                        ax.add_patch(Circle((cx, cy), r, color="k", alpha=0.6))
                drawn_static = True
    fx = _finish_x(env)
    if fx is not None:
        ax.axvline(fx, color="green", lw=1.2, label="finish line")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(ENV_TITLES.get(env, env), fontsize=10)
    ax.legend(fontsize=7, loc="best")
    if moving:
        ax2 = axes[1]
        for par, items in picked.items():
            for _, tr in items:
                ax2.plot(tr["t"], tr["states"][:, 0], color=COLORS[par], lw=0.8, alpha=0.7)
                obs = tr["obstacles"]
                for k in range(obs.shape[1]):
                    ax2.plot(tr["t"], obs[:, k, 0], color="k", lw=0.5, alpha=0.3)
        ax2.set_xlabel("time (s)")
        ax2.set_ylabel("x (m): lander (colour), obstacles (black)")
        ax2.set_title("Horizontal position over time", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _take(it, n):
    for i, item in enumerate(it):
        if i >= n:
            return
        yield item


__all__ = ["success_bars", "trajectory_plot"]
