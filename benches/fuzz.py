"""Long fuzz run: hostile inputs at every boundary, with steps, refusals and memory.

Run: nice python benches/fuzz.py [--steps 1000000] [--seed 7]

Drives the Rust core through its Python API with random inputs (development seed,
< 100): env steps with mostly valid and often malformed actions (wrong shapes,
strings, datetimes, complex numbers, NaN/inf), resets to hostile initial states,
layouts and env configs with one hostile field, controller decisions on hostile
safety contexts (every 50th step), and damaged copies of a model file. Every call
must either work (finite results) or raise a ``sasc.errors.SascError``; anything else
stops the run with the input that caused it. Prints steps, refused inputs per kind,
wall time and the resident memory (peak, and sampled at 10/50/100% of the run: flat
memory means no leak per call).
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np
from sasc import _sasc
from sasc.control import default_model
from sasc.errors import SascError

#: Floats that break naive code: specials, extremes, subnormals, near-limits.
NASTY_FLOATS: tuple[float, ...] = (
    0.0, -0.0, 1.0, -1.0, 0.5, 1.5, np.nan, np.inf, -np.inf, 1e300, -1e300, 1e-300,
    5e-324, 1e4, -1e4, 1.0001e4, 3.1416, -3.1416, 2**53, 1e10,
)  # fmt: skip


def nasty_float(rng: np.random.Generator, scale: float = 10.0) -> float:
    """A float that is half the time ordinary (normal, ``scale``) and half the time nasty."""
    if rng.random() < 0.5:
        return float(rng.normal(0.0, scale))
    return float(NASTY_FLOATS[rng.integers(len(NASTY_FLOATS))])


def action(rng: np.random.Generator):
    """A candidate action: mostly valid, often malformed (shape, dtype, values)."""
    kind = rng.integers(12)
    if kind < 5:
        return rng.uniform(-1.5, 1.5, 2).astype(np.float32 if kind % 2 else np.float64)
    if kind == 5:
        return [nasty_float(rng), nasty_float(rng)]
    if kind == 6:
        return rng.uniform(-1, 1, int(rng.integers(0, 5)))  # wrong length
    if kind == 7:
        return np.array([str(rng.uniform(-1, 1)), "0.1"])
    if kind == 8:
        return [complex(rng.uniform(-1, 1), rng.uniform(-1, 1)), 0.0]
    if kind == 9:
        return np.array(["2020-01-01", "2021-01-01"], dtype="datetime64[D]")
    if kind == 10:
        return rng.uniform(-1, 1, (2, 1))  # wrong rank
    return [None, object()][: int(rng.integers(1, 3))]


def state(rng: np.random.Generator) -> list[float]:
    """A candidate initial state ``[x, y, theta, vx, vy, omega]`` (often out of range)."""
    s = [rng.uniform(1, 39), rng.uniform(3, 19), rng.uniform(-1, 1), *rng.normal(0, 3, 3)]
    for i in range(6):
        if rng.random() < 0.2:
            s[i] = nasty_float(rng, 1e3)
    return [float(v) for v in s]


def context(rng: np.random.Generator) -> dict:
    """A candidate safety context dict as the env's ``info["safety_context"]``."""
    k = int(rng.integers(0, 4))
    obstacles = np.column_stack(
        [rng.uniform(0, 40, k), rng.uniform(1, 20, k), rng.uniform(0.2, 4, k),
         rng.normal(0, 2, k), np.zeros(k)]
    ).reshape(k, 5)  # fmt: skip
    ground, bounds = 1.0, np.array([0.0, 40.0, 0.0, 20.0])
    r = rng.random()
    if r < 0.15 and k:
        obstacles[rng.integers(k), rng.integers(5)] = nasty_float(rng, 10.0)
    elif r < 0.25:
        bounds[rng.integers(4)] = nasty_float(rng, 50.0)
    elif r < 0.3:
        ground = nasty_float(rng, 5.0)
    elif r < 0.33:
        return {"ground_y": "1", "bounds": bounds, "obstacles": obstacles}
    elif r < 0.36:
        return {"ground_y": ground, "bounds": bounds[:3], "obstacles": obstacles}
    return {"ground_y": ground, "bounds": bounds, "obstacles": obstacles}


def _mutate(rng: np.random.Generator, obj, keys: list[str]):
    """Replace or misspell one key of a JSON object (recursively into sub-objects)."""
    obj = json.loads(json.dumps(obj))
    path = [obj]
    while isinstance(path[-1], dict) and path[-1] and rng.random() < 0.5:
        sub = [v for v in path[-1].values() if isinstance(v, dict)]
        if not sub:
            break
        path.append(sub[int(rng.integers(len(sub)))])
    target = path[-1]
    if not isinstance(target, dict) or not target:
        return obj
    key = list(target)[int(rng.integers(len(target)))]
    choice = rng.integers(5)
    if choice == 0:
        target[key[:-1] + "x"] = target.pop(key)  # misspelt key
    elif choice == 1:
        target[key] = nasty_float(rng, 1e2)
    elif choice == 2:
        v = target[key]
        if isinstance(v, list) and v:
            v[int(rng.integers(len(v)))] = nasty_float(rng, 1e2)
        else:
            target[key] = [nasty_float(rng)]
    elif choice == 3:
        target[key] = ["a", None, {}, True][int(rng.integers(4))]
    else:
        target[str(keys[int(rng.integers(len(keys)))]) + "_"] = 1.0
    return obj


def layout_json(rng: np.random.Generator, base: dict) -> str:
    """A layout JSON derived from ``base`` with one hostile mutation (may be valid)."""
    return json.dumps(_mutate(rng, base, list(base)), allow_nan=True)


def env_config(rng: np.random.Generator, base: dict) -> dict:
    """An env config dict derived from ``base`` (defaults) with one hostile mutation."""
    return _mutate(rng, base, list(base.get("physics", {})))


def damage(rng: np.random.Generator, data: bytes) -> bytes:
    """The bytes of a file after a random fault: truncation, bit flips, garbage, emptiness."""
    kind = rng.integers(5)
    n = len(data)
    if kind == 0 or n == 0:
        return data[: int(rng.integers(0, max(n, 1)))]
    if kind == 1:
        b = bytearray(data)
        for _ in range(int(rng.integers(1, 8))):
            b[int(rng.integers(n))] ^= 1 << int(rng.integers(8))
        return bytes(b)
    if kind == 2:
        i = int(rng.integers(n))
        return data[:i] + rng.bytes(int(rng.integers(1, 64))) + data[i:]
    if kind == 3:
        return b""
    return bytes([0xFF, 0xFE]) + data[2:]  # invalid UTF-8 start


def rss_mb() -> float:
    """Current resident set size (MB), from /proc (Linux)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * resource.getpagesize() / 1e6
    except OSError:
        return float("nan")


def _check_finite(name: str, values, inp) -> None:
    if not np.all(np.isfinite(np.asarray(values, dtype=float))):
        raise AssertionError(f"{name}: non-finite result for input {inp!r}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100_000, help="env steps to attempt")
    ap.add_argument("--seed", type=int, default=7, help="development seed (< 100)")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    layouts = {n: json.loads(_sasc.preset_layout(n)) for n in ("open", "moving", "passage")}
    config = {"physics": {"gravity": -10.0, "main_engine_power": 13.0, "wind_power": 15.0},
              "reward": {"crash": -100.0}}  # fmt: skip
    model = default_model("open")
    model_json = model.to_json().encode()
    ctl = _sasc.SafetyController(model)
    core = _sasc.LanderCore(_sasc.preset_layout("moving"))
    core.reset(0)
    refused = dict.fromkeys(("action", "state", "layout", "config", "context", "file"), 0)
    calls = dict.fromkeys(refused, 0)
    samples, steps, t0 = {}, 0, time.perf_counter()
    marks = {max(1, args.steps // 10): "10%", max(1, args.steps // 2): "50%"}
    for i in range(1, args.steps + 1):
        a = action(rng)
        calls["action"] += 1
        try:
            out = core.step(a)
            steps += 1
            _check_finite("step", out[0], a)
            if out[2]:
                core.reset(int(rng.integers(0, 2**63)))
        except SascError as e:
            refused["action"] += 1
            if "episode ended" in str(e):
                core.reset(int(rng.integers(0, 2**63)))
        if i % 500 == 0:
            s = state(rng)
            calls["state"] += 1
            try:
                _check_finite("reset", core.reset(int(rng.integers(0, 99)), s)[0], s)
            except SascError:
                refused["state"] += 1
                core.reset(int(rng.integers(0, 2**63)))
        if i % 2000 == 0:
            name = ("open", "moving", "passage")[int(rng.integers(3))]
            text = layout_json(rng, layouts[name])
            calls["layout"] += 1
            try:
                _sasc.LanderCore(text).reset(1)
            except SascError:
                refused["layout"] += 1
            cfg = env_config(rng, config)
            calls["config"] += 1
            try:
                _sasc.LanderCore(_sasc.preset_layout("open"), json.dumps(cfg)).reset(1)
            except SascError:
                refused["config"] += 1
            calls["file"] += 1
            try:
                _sasc.KoopmanModel.from_json(damage(rng, model_json).decode("utf-8", "replace"))
            except SascError:
                refused["file"] += 1
        if i % 50 == 0:
            ctx = context(rng)
            calls["context"] += 1
            try:
                d = ctl.decide(np.asarray(core.state), ctx, rng.uniform(-1, 1, 2))
                _check_finite("decide", d["u"], ctx)
            except SascError:
                refused["context"] += 1
        if i in marks:
            samples[marks[i]] = rss_mb()
    wall = time.perf_counter() - t0
    samples["100%"] = rss_mb()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    print(f"fuzz run: seed {args.seed}, {args.steps} step attempts in {wall:.1f} s")
    print(f"  env steps taken: {steps}")
    for k in calls:
        print(f"  {k:8s} inputs: {calls[k]:8d}, refused with SascError: {refused[k]:8d}")
    print(f"  rejected inputs in total: {sum(refused.values())}")
    print("  RSS (MB): " + ", ".join(f"{k} {v:.1f}" for k, v in samples.items()))
    print(f"  peak RSS: {peak:.1f} MB; other exceptions, panics, NaNs: none")


if __name__ == "__main__":
    main()
