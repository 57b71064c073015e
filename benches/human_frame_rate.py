"""Frame rate a person's window achieves: one scripted trial of a real human session.

Runs :func:`sasc.human.session.run_session` with the real clock (``pygame.time.Clock``
pacing, as ``sasc study run --operator human``) and scripted input (main engine held),
stores the trial in a scratch run directory and reads its ``frame_times_ms`` and
``steps_per_frame`` back from the trial's events file. Draws on the X display in
``$DISPLAY`` when there is one (e.g. under ``xvfb-run -a``), else on SDL's dummy driver
(no blit to a screen). Prints the frame-time distribution against the env's rate.

    xvfb-run -a python benches/human_frame_rate.py [--seconds 20] [--env passage]
    python benches/human_frame_rate.py            # no display: SDL dummy driver
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import tempfile

if not os.environ.get("DISPLAY"):  # before pygame initialises SDL
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import numpy as np  # noqa: E402
import pygame  # noqa: E402
from sasc.human.clock import RealClock  # noqa: E402
from sasc.human.events import InterruptFlag, ScriptedEvents  # noqa: E402
from sasc.human.flight import FPS, TrialIO  # noqa: E402
from sasc.human.screens import Screen  # noqa: E402
from sasc.human.session import events_path, human_study_config, run_session  # noqa: E402
from sasc.operators.base import DT  # noqa: E402
from sasc.operators.human import HumanOperator  # noqa: E402
from sasc.study.protocol import ENVS, PARADIGMS, build_protocol  # noqa: E402
from sasc.study.storage import load_trials  # noqa: E402

#: A frame slower than this missed the env's step period (1 / FPS).
BUDGET_MS = 1000.0 / FPS
#: A frame this much over the period is late beyond the clock's 1 ms jitter.
LATE_FACTOR = 1.5


def _script(phase: str, n: int) -> list:
    """Start at once, hold the main engine, dismiss the result, stop at the break."""
    down = pygame.KEYDOWN
    if phase in ("ready", "result") and n >= 1:
        return [pygame.event.Event(down, key=pygame.K_SPACE)]
    if phase == "break":  # one trial is enough: end the session there
        return [pygame.event.Event(down, key=pygame.K_ESCAPE)]
    if (phase, n) == ("flight", 0):
        return [pygame.event.Event(down, key=pygame.K_UP)]
    return []


def frame_stats(frame_ms: list[float], steps_per_frame: list[int], wall_s: float) -> dict:
    """Distribution of a flight's frame times and the achieved rates.

    Args:
        frame_ms: frame-to-frame times (ms), one per drawn frame.
        steps_per_frame: env steps each frame flew.
        wall_s: wall-clock seconds from the flight's start to its end.
    """
    if not frame_ms or len(frame_ms) != len(steps_per_frame):
        raise ValueError(
            f"frame_ms and steps_per_frame: expected one entry per drawn frame (at least "
            f"one), got {len(frame_ms)} and {len(steps_per_frame)}"
        )
    if not wall_s > 0:
        raise ValueError(f"wall_s: expected the flight's wall time (> 0 s), got {wall_s}")
    f = np.asarray(frame_ms, dtype=np.float64)
    steps = int(np.sum(steps_per_frame))
    drawn_fps = len(f) / wall_s
    return {
        "frames": len(f),
        "steps": steps,
        "median_ms": float(np.median(f)),
        "p95_ms": float(np.percentile(f, 95)),
        "p99_ms": float(np.percentile(f, 99)),
        "max_ms": float(f.max()),
        "share_over_budget": float(np.mean(f > BUDGET_MS)),
        "share_late": float(np.mean(f > LATE_FACTOR * BUDGET_MS)),
        "share_one_step": float(np.mean(np.asarray(steps_per_frame) == 1)),
        "drawn_fps": drawn_fps,
        "drawn_ratio": drawn_fps / FPS,
        "sim_over_wall": steps * DT / wall_s,
    }


def _seconds_between(a: str, b: str) -> float:
    return (dt.datetime.fromisoformat(b) - dt.datetime.fromisoformat(a)).total_seconds()


def measure(env: str, paradigm: str, seconds: float, run_dir: str) -> tuple[dict, str]:
    """Fly one scripted trial of ``paradigm`` in ``env``; its stats and the video driver."""
    config = human_study_config(2, 1, (env,), seed=0, max_time_s=seconds)
    plans = build_protocol(2, 1, (env,), 0).participants
    who = next(p for p in plans if p.paradigm_order[0] == paradigm).participant
    pygame.init()
    io = TrialIO(
        Screen("sasc frame-rate bench"),
        ScriptedEvents(_script),
        RealClock(),
        InterruptFlag(),
        HumanOperator(),
    )
    driver = pygame.display.get_driver()
    try:
        run_session(run_dir, config, who, io)
    finally:
        pygame.quit()
    (row,) = load_trials(run_dir)
    log = json.loads(events_path(run_dir, row["trial_id"]).read_text())
    wall = _seconds_between(log["wall_clock"]["flight_start"], log["wall_clock"]["flight_end"])
    stats = frame_stats(log["frame_times_ms"], log["steps_per_frame"], wall)
    return {**stats, "outcome": row["outcome"], "trial_id": row["trial_id"]}, driver


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="trial time limit (20)")
    ap.add_argument("--env", choices=ENVS, default="passage", help="environment (passage)")
    ap.add_argument("--paradigm", choices=PARADIGMS, default="shared", help="(shared)")
    ap.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = ap.parse_args()
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    with tempfile.TemporaryDirectory(prefix="sasc-fps-") as d:
        s, driver = measure(args.env, args.paradigm, args.seconds, d)
    print(f"video driver: {driver}; load average: {load}")
    print(
        f"{s['trial_id']} ({s['outcome']}): {s['frames']} frames, {s['steps']} env steps; "
        f"target {FPS} FPS ({BUDGET_MS:.0f} ms per frame)"
    )
    print(
        f"frame time ms: median {s['median_ms']:.1f}, p95 {s['p95_ms']:.1f}, "
        f"p99 {s['p99_ms']:.1f}, max {s['max_ms']:.1f}; "
        f"over {BUDGET_MS:.0f} ms: {100 * s['share_over_budget']:.1f}% of frames, "
        f"over {LATE_FACTOR * BUDGET_MS:.0f} ms: {100 * s['share_late']:.1f}%"
    )
    print(
        f"drawn {s['drawn_fps']:.1f} FPS = {s['drawn_ratio']:.2f} x target; "
        f"frames with one step: {100 * s['share_one_step']:.1f}%; "
        f"flight time / wall time {s['sim_over_wall']:.3f}"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"driver": driver, "load": load, **vars(args), **s}, f, indent=2)


if __name__ == "__main__":
    main()
