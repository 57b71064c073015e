"""Draws the three preset layouts with a scripted trajectory in each
(`docs/layouts.png`): `python -m sasc.envs.figure docs/layouts.png`."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backend_bases import FigureCanvasBase  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

from sasc.envs import ENV_IDS, Layout, ScriptedPilot  # noqa: E402

TITLES = {"open": "Env 1: open", "moving": "Env 2: moving obstacles", "passage": "Env 3: passage"}


def fly(name: str, seed: int = 0) -> tuple[np.ndarray, list[np.ndarray], str]:
    """A scripted flight: states (T, 6), obstacles per step, outcome."""
    env = gym.make(ENV_IDS[name])
    pilot = ScriptedPilot()
    obs, info = env.reset(seed=seed)
    states, obstacles = [obs], [info["obstacles"]]
    while True:
        obs, _, term, trunc, info = env.step(pilot.act(obs, info))
        states.append(obs)
        obstacles.append(info["obstacles"])
        if term or trunc:
            break
    env.close()
    return np.array(states), obstacles, str(info["outcome"])


def draw(path: str) -> None:
    """Renders the figure to `path`."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 11))
    for ax, name in zip(axes, ("open", "moving", "passage"), strict=True):
        lay = Layout.preset(name)
        x0, x1, y0, y1 = lay.bounds
        ax.add_patch(Rectangle((x0, y0), x1 - x0, lay.ground_y - y0, color="0.55"))
        ax.add_patch(
            Rectangle(
                (lay.start.x[0], lay.start.y[0]),
                lay.start.x[1] - lay.start.x[0],
                lay.start.y[1] - lay.start.y[0],
                fill=False,
                ec="tab:blue",
                lw=1.5,
                label="start region",
            )
        )
        ax.axvline(lay.finish_x, color="tab:green", lw=2.5, label="finish line")
        for o in lay.obstacles:
            ax.add_patch(Circle(o.center, o.radius, color="0.25"))
        states, obstacles, outcome = fly(name)
        if name == "moving":
            # Moving obstacles: their centres every 0.5 s along the flight.
            for k in range(0, len(obstacles), 25):
                for cx, cy, r, *_ in obstacles[k]:
                    ax.add_patch(Circle((cx, cy), r, fc="none", ec="tab:orange", alpha=0.5))
        ax.plot(
            states[:, 0],
            states[:, 1],
            color="tab:purple",
            lw=2,
            label=f"scripted pilot ({outcome}, {len(states) / 50:.1f} s)",
        )
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_title(TITLES[name])
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sasc.envs.figure [OUT]``: draws the figure to OUT."""
    ap = argparse.ArgumentParser(prog="python -m sasc.envs.figure", description=__doc__)
    ap.add_argument(
        "out", nargs="?", default="docs/layouts.png", help="image file (default: %(default)s)"
    )
    a = ap.parse_args(argv)
    # Checked before the three flights: savefig would fail only after them.
    out = Path(a.out)
    formats = FigureCanvasBase.get_supported_filetypes()
    # No suffix: savefig appends its default format (.png), as before.
    if out.suffix and out.suffix.lstrip(".").lower() not in formats:
        ap.error(f"out: expected a file name ending in one of {sorted(formats)}, got {a.out!r}")
    if not out.parent.is_dir():
        ap.error(f"out: directory {str(out.parent)!r} does not exist")
    draw(str(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
