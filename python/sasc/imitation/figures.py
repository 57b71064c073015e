"""Figures of the imitation results in the style of the paper's Figs. 6 and 7 (Env 2, 3).

Paths in the x-y plane: demonstrations under shared control (pi_sa-sc, blue),
the learnt policy alone (pi_il, purple) and under shared control (pi_il-sc,
pink), user-only trials (pi_h, yellow; the paper shows them for Env 3), with the
obstacles in black: static ones as circles, moving ones as the track of their
centres. For the moving-obstacle env two more panels show the horizontal and
vertical positions over time (lander and obstacles), where the timing of the
avoidance is visible.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sasc.imitation.dataset import Demonstrations  # noqa: E402

COLOURS = {"pi_sa_sc": "#1f5fbf", "pi_il": "#7b3fa0", "pi_il_sc": "#e75480", "pi_h": "#e0b000"}
LABELS = {
    "pi_sa_sc": r"$\pi_{sa-sc}$ demonstrations",
    "pi_il": r"$\pi_{il}$",
    "pi_il_sc": r"$\pi_{il-sc}$",
    "pi_h": r"$\pi_h$",
}
ENV_TITLES = {"open": "Environment 1", "moving": "Environment 2", "passage": "Environment 3"}


def _obstacles(ax, obstacles: np.ndarray, moving: bool) -> None:
    """Static obstacles as circles; moving ones as their centre tracks."""
    if obstacles.size == 0:
        return
    if moving:
        for k in range(obstacles.shape[1]):
            c = obstacles[:, k, :2]
            ok = np.all(np.isfinite(c), axis=1)
            ax.plot(c[ok, 0], c[ok, 1], ".", color="black", ms=1.5, alpha=0.4)
        return
    first = obstacles[0]
    for cx, cy, r, *_ in first[np.all(np.isfinite(first[:, :3]), axis=1)]:
        ax.add_patch(plt.Circle((cx, cy), r, color="black", alpha=0.85))


def _sample(items: list, n: int) -> list:
    """At most ``n`` items, evenly spaced (deterministic)."""
    if len(items) <= n:
        return list(items)
    return [items[i] for i in np.linspace(0, len(items) - 1, n).astype(int)]


def plot_env(
    path: str | Path,
    env_key: str,
    demos: Demonstrations,
    episodes: list,
    user_demos: Demonstrations | None = None,
    max_demos: int = 40,
) -> Path:
    """Writes the figure of one environment.

    Args:
        path: PNG destination.
        env_key: ``"open"``, ``"moving"`` or ``"passage"``.
        demos: the demonstrations the policy was learnt from (pi_sa-sc, blue).
        episodes: :class:`~sasc.imitation.evaluate.Episode` list (pi_il and pi_il_sc).
        user_demos: user-only trials (pi_h, yellow; the paper shows them for Env 3).
        max_demos: at most this many demonstrations of each kind are drawn (a
            fixed, evenly spaced selection in file order), so that the
            reproductions stay visible; the title gives the totals.

    Returns:
        The path written.
    """
    moving = env_key == "moving"
    if moving:
        fig, axes = plt.subplots(1, 3, figsize=(16, 4.5), gridspec_kw={"width_ratios": [1.4, 1, 1]})
    else:
        fig, axes = plt.subplots(1, 1, figsize=(7, 4.5))
    axes = np.atleast_1d(axes)
    ax = axes[0]
    seen: set[str] = set()

    def line(a, xs, ys, who, **kw):
        kw.setdefault("lw", 1.0)
        a.plot(xs, ys, color=COLOURS[who], alpha=0.8,
               label=None if who in seen else LABELS[who], **kw)  # fmt: skip
        seen.add(who)

    users = _sample(user_demos.trajectories if user_demos is not None else [], max_demos)
    shown = _sample(demos.trajectories, max_demos)
    for tr in users:
        line(ax, tr.states[:, 0], tr.states[:, 1], "pi_h", lw=0.8)
    for tr in shown:
        line(ax, tr.states[:, 0], tr.states[:, 1], "pi_sa_sc")
    if demos.trajectories:
        _obstacles(ax, demos.trajectories[0].obstacles, moving)
    for e in episodes:
        s = e.traj["states"]
        line(ax, s[:, 0], s[:, 1], e.policy, ls="-" if e.policy == "pi_il_sc" else "--", lw=1.4)
        if e.outcome != "success":
            ax.plot(s[-1, 0], s[-1, 1], "x", color=COLOURS[e.policy], ms=6)
    n = {p: sum(e.policy == p for e in episodes) for p in ("pi_il", "pi_il_sc")}
    ok = {p: sum(e.policy == p and e.outcome == "success" for e in episodes) for p in n}
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    drawn = f"{len(shown)} of {len(demos.trajectories)} demonstrations drawn"
    ax.set_title(
        f"{ENV_TITLES.get(env_key, env_key)}: paths (x = failed episode end; {drawn})\n"
        f"successes: pi_il {ok['pi_il']}/{n['pi_il']}, pi_il-sc {ok['pi_il_sc']}/{n['pi_il_sc']}",
        fontsize=10,
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    if moving:
        # The paper's Env 2 figure shows the obstacles' horizontal and vertical
        # positions over time: the avoidance is a matter of timing.
        for ax2, dim, name in ((axes[1], 0, "x"), (axes[2], 1, "y")):
            seen.clear()
            for tr in shown:
                line(ax2, tr.t, tr.states[:, dim], "pi_sa_sc")
                for k in range(tr.obstacles.shape[1]):
                    ax2.plot(tr.t, tr.obstacles[:, k, dim], ".", color="black", ms=1, alpha=0.3)
            for e in episodes:
                line(ax2, e.traj["t"], e.traj["states"][:, dim], e.policy, lw=1.4,
                     ls="-" if e.policy == "pi_il_sc" else "--")  # fmt: skip
            ax2.set_xlabel("t (s)")
            ax2.set_ylabel(f"{name} (m)")
            ax2.set_title(f"{name} over time (black: obstacle centres)", fontsize=10)
        axes[1].legend(loc="best", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


__all__ = ["plot_env"]
