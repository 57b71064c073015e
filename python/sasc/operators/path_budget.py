"""Where a simulated pilot's path goes: the path-length budget of successful trials.

Table 1's path length is the length flown in a successful trial; the straight crossing
of the presets is about 28 m. :func:`path_budget` flies group A's user-only block
(:func:`sasc.operators.calibration.fly_block`, development seeds only) and splits each
successful trial's excess over its net progress along x into three phases: the first
``EARLY_S`` seconds (catching Gymnasium's random initial push, settling to the cruise
height), the cruise, and the dash to the line (from the first step faster than
``DASH_ONSET_SPEED``). With ``without`` it reflies the same draws with flaws switched
off (:data:`FLAWS`), so each flaw's share can be read.

``python -m sasc.operators.path_budget --env open --seeds 20 21 22`` (docs/operators.md,
"Where it falls short").
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from sasc.envs import ENV_IDS
from sasc.errors import InvalidArgumentError, SascError
from sasc.operators.calibration import fly_block
from sasc.operators.population import PopulationConfig, make_population, population_arg
from sasc.seeds import require_development

#: Seconds from the start counted as the start phase.
EARLY_S = 3.0
#: Speed (m/s) from which a trial is in its dash: above the population's cruise speeds
#: (median 1.1 m/s, x (1 + sprint) at the line) and far below a dash's 14-24 m/s.
DASH_ONSET_SPEED = 6.0
#: Speed (m/s) below which flight counts as slow (hovering, creeping): where a pilot's
#: vertical wandering costs path nearly one for one.
SLOW_SPEED = 1.5
#: Flaws ``without`` can switch off: the OperatorParams field and its "none" value.
FLAWS: dict[str, float] = {
    "lapse_rate": 0.0,
    "height_drift": 0.0,
    "bang_bang": 0.0,
    "motor_noise": 0.0,
    "hesitate_s": 0.0,
    "overgain": 1.0,
    "tight_gain": 1.0,
}
_PHASES = ("start", "cruise", "dash")
_COLUMNS = (
    "path",
    "progress",
    "time",
    "vertical",
    "slow",
    *(f"excess/{p}" for p in _PHASES),
    *(f"vertical/{p}" for p in _PHASES),
)


def trial_budget(states: np.ndarray, t: np.ndarray) -> dict[str, float]:
    """One trajectory's path, net progress and the excess per phase (m).

    Args:
        states: (T+1, 6) states ``x, y, theta, vx, vy, omega``.
        t: (T+1,) times (s).

    Returns:
        ``path``, ``progress`` (net x), ``time``, ``vertical`` (the height travelled,
        up and down), ``slow`` (the share of steps slower than :data:`SLOW_SPEED`) and
        ``excess/<phase>``: the phase's path minus its net x progress (signed: ground
        lost in a phase is excess there, so the excesses sum to ``path - progress``),
        and ``vertical/<phase>``, the phase's share of ``vertical``.
    """
    d = np.diff(states[:, :2], axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    speed = np.hypot(states[1:, 3], states[1:, 4])
    fast = np.flatnonzero(speed > DASH_ONSET_SPEED)
    dash = np.zeros(len(seg), bool)
    dash[fast[0] if len(fast) else len(seg) :] = True
    start = (t[1:] <= EARLY_S) & ~dash
    masks = {"start": start, "cruise": ~start & ~dash, "dash": dash}
    out = {
        "path": float(seg.sum()),
        "progress": float(d[:, 0].sum()),
        "time": float(t[-1] - t[0]),
        "vertical": float(np.abs(d[:, 1]).sum()),
        "slow": float(np.mean(speed < SLOW_SPEED)),
    }
    for name, m in masks.items():
        out[f"excess/{name}"] = float(seg[m].sum() - d[m, 0].sum())
        out[f"vertical/{name}"] = float(np.abs(d[m, 1]).sum())
    return out


def path_budget(
    env: str,
    seeds: Sequence[int],
    n: int = 10,
    config: PopulationConfig | None = None,
    without: Sequence[str] = (),
    trials_per_env: int = 10,
) -> dict[str, Any]:
    """Mean path budget of ``env``'s successful trials in group A's block.

    Args:
        env: An env key of :data:`sasc.envs.ENV_IDS`.
        seeds: Development population seeds, one draw of ``n`` each.
        n: Participants per draw.
        config: Trait distributions (default: the calibrated population).
        without: Flaws (keys of :data:`FLAWS`) switched off for every participant.
        trials_per_env: Trials per env per participant.

    Returns:
        ``{"successes": k, "path", "progress", "time", "vertical", "slow",
        "excess/<phase>", "vertical/<phase>": mean}``.
    """
    if env not in ENV_IDS:
        raise InvalidArgumentError(f"env must be one of {sorted(ENV_IDS)}, got {env!r}")
    unknown = sorted(set(without) - set(FLAWS))
    if unknown:
        raise InvalidArgumentError(
            f"without: unknown flaws {unknown}; expected among {list(FLAWS)}"
        )
    if not seeds:  # make_population checks n
        raise InvalidArgumentError("seeds must name at least one seed")
    off: dict[str, Any] = {name: FLAWS[name] for name in without}  # float OperatorParams fields
    rows = []
    for seed in seeds:
        params = [replace(p, **off) for p in make_population(n, seed, config)]
        for _, key, outcome, traj in fly_block(params, seed, trials_per_env):
            if key == env and outcome == "success":
                rows.append(trial_budget(traj["states"], traj["t"]))
    out: dict[str, Any] = {"successes": len(rows)}
    for k in _COLUMNS:
        out[k] = float(np.mean([r[k] for r in rows])) if rows else None
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Prints the budget with every flaw on, then with each ``--without`` set off."""
    ap = argparse.ArgumentParser(prog="python -m sasc.operators.path_budget")
    ap.add_argument("--env", default="open", choices=sorted(ENV_IDS))
    ap.add_argument("--seeds", type=int, nargs="+", default=[20, 21, 22])
    ap.add_argument("--participants", type=int, default=10)
    ap.add_argument(
        "--without",
        nargs="*",
        default=list(FLAWS),
        help="flaws to switch off one at a time (default: all of them, then together)",
    )
    ap.add_argument("--population", default=None, help="as for the calibration")
    a = ap.parse_args(argv)
    # Checked before the first row flies (path_budget() would refuse a bad --without
    # only when its own row comes, after the "all flaws" row has been flown).
    try:
        unknown = sorted(set(a.without) - set(FLAWS))
        if unknown:
            raise InvalidArgumentError(
                f"--without: unknown flaws {unknown}; expected among {list(FLAWS)}"
            )
        if a.participants < 1:
            raise InvalidArgumentError(f"--participants must be >= 1, got {a.participants}")
        for s in a.seeds:
            require_development(s, "--seeds")
        cfg = None if a.population is None else population_arg(a.population)
    except (ValueError, SascError) as e:
        ap.error(str(e))
    runs: list[tuple[str, tuple[str, ...]]] = [("all flaws", ())]
    runs += [(f"without {w}", (w,)) for w in a.without]
    if len(a.without) > 1:
        runs.append(("without all of those", tuple(a.without)))
    cols = _COLUMNS
    print("| flights | successes | " + " | ".join(cols) + " |")
    print("|---|---|" + "---|" * len(cols))
    for label, off in runs:
        b = path_budget(a.env, a.seeds, a.participants, cfg, off)
        cells = ["n/a" if b[c] is None else f"{b[c]:.2f}" for c in cols]
        print(f"| {label} | {b['successes']} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = [
    "DASH_ONSET_SPEED",
    "EARLY_S",
    "FLAWS",
    "SLOW_SPEED",
    "main",
    "path_budget",
    "trial_budget",
]
