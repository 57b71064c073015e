"""CPU cost of one flight frame of a human session against the 20 ms frame budget.

Measured in the same run: a human flight frame (poll input, env step under shared
control, render, HUD, blit) against its baseline, the env step + render alone. Drawn
on SDL's dummy video driver, so a real window adds the display's blit on top. The
session keeps real time as long as a frame fits the budget (and catches up by up to
five steps per frame beyond it; docs/human-study.md).

    python benches/bench_human.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import numpy as np  # noqa: E402
import pygame  # noqa: E402
from sasc.human.clock import SimulatedClock  # noqa: E402
from sasc.human.events import InterruptFlag, ScriptedEvents  # noqa: E402
from sasc.human.flight import FPS, TrialIO, TrialView, fly_trial  # noqa: E402
from sasc.human.screens import Screen  # noqa: E402
from sasc.operators.human import HumanOperator  # noqa: E402
from sasc.operators.trial_env import make_env  # noqa: E402


def _script(phase: str, n: int) -> list:
    if (phase, n) == ("ready", 0):
        return [pygame.event.Event(pygame.KEYDOWN, key=pygame.K_SPACE)]
    if (phase, n) == ("flight", 0):
        return [pygame.event.Event(pygame.KEYDOWN, key=pygame.K_UP)]
    return []


def baseline_ms(env_key: str, seconds: float) -> float:
    """Median CPU ms of an env step + render (shared control, main engine held)."""
    env = make_env(env_key, "shared", {"env_kwargs": {"render_mode": "rgb_array"}})
    env.reset(seed=3)
    cpu = []
    for _ in range(int(seconds * FPS)):
        c0 = time.process_time()
        _, _, term, trunc, _ = env.step(np.array([1.0, 0.0]))
        env.render()
        cpu.append(time.process_time() - c0)
        if term or trunc:
            env.reset(seed=3)
    env.close()
    return 1000.0 * float(np.median(cpu))


def session_ms(env_key: str, seconds: float) -> float:
    """Median CPU ms of a flight frame of :func:`fly_trial` (frame to frame)."""
    pygame.display.init()
    io = TrialIO(
        Screen("bench"), ScriptedEvents(_script), SimulatedClock(), InterruptFlag(), HumanOperator()
    )
    env = make_env(env_key, "shared", {"env_kwargs": {"render_mode": "rgb_array"}})
    cpu: list[float] = []
    draw = io.screen.draw_flight

    def timed(frame, hud):  # CPU time between flight frames
        cpu.append(time.process_time())
        draw(frame, hud)

    io.screen.draw_flight = timed
    fly_trial(env, io, 3, seconds, TrialView("Environment 3", "shared", "bench", []))
    env.close()
    return 1000.0 * float(np.median(np.diff(cpu)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="flight time per measurement")
    args = ap.parse_args()
    print(f"load average: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    for env_key in ("open", "passage"):
        base = baseline_ms(env_key, args.seconds)
        frame = session_ms(env_key, args.seconds)
        print(
            f"{env_key:8s} step+render {base:5.2f} ms | session frame {frame:5.2f} ms "
            f"({frame / base:.2f}x) | budget {1000 / FPS:.0f} ms "
            f"({1000 / FPS / frame:.1f}x headroom)"
        )


if __name__ == "__main__":
    main()
