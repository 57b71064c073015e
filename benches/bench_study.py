"""Per-step and per-trial costs of the study, fast paths against the plain ones.

Measured in the same run (same machine load): the study loop per step, user-only and
shared, with the fused ``LanderCore.step_record`` (``fly_layout``) and with the
two-crossing Python loop (``fly_layout_reference`` of tests/reference_loop.py); the
per-trial bookkeeping (npz encoding + one fsync vs encoding in the parent + five
fsyncs); optionally the full default study's wall time (``--full``: ``sasc study run``
as a subprocess).

    python benches/bench_study.py                 # per-step and per-trial, ~30 s
    python benches/bench_study.py --full          # + the full 1200-trial study
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sasc.operators import SimulatedOperator, make_participant
from sasc.operators.episode import fly_layout
from sasc.operators.trial_env import trial_controller, trial_core
from sasc.study import storage as st
from sasc.study.runner import study_config

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))  # the fixtures
from reference_loop import fly_layout_reference  # noqa: E402


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def bench_loop(paradigm: str, n_participants: int, max_time_s: float) -> dict[str, float]:
    """Microseconds per step of both loops over the same flights (3 envs)."""
    out = {}
    for name, fn in (("reference", fly_layout_reference), ("fused", fly_layout)):
        steps, secs = 0, 0.0
        for env in ("open", "moving", "passage"):
            core = trial_core(env)
            ctrl = trial_controller(env) if paradigm == "shared" else None
            for p in range(n_participants):
                op = SimulatedOperator(make_participant(p, 0))
                t0 = time.perf_counter()
                _, traj = fn(core, op, 100 + p, max_time_s, ctrl)
                secs += time.perf_counter() - t0
                steps += traj["mode"].shape[0]
        out[name] = 1e6 * secs / steps
    return out


def bench_storage(n: int) -> dict[str, float]:
    """Milliseconds per stored trial: fast ``store_trial`` vs the all-fsync path."""
    op = SimulatedOperator(make_participant(0, 0))
    _, traj = fly_layout(trial_core("moving"), op, 1, 30.0, trial_controller("moving"))
    clearance = traj.pop("clearance")
    record = st.trial_metrics(traj, "success", clearance=clearance)
    state = {"skill": op.get_state()}
    out = {}
    t0 = time.perf_counter()
    enc = [st.encode_trajectory(traj) for _ in range(n)]  # in a worker during a study
    out["encode"] = 1e3 * (time.perf_counter() - t0) / n
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("plain", "fast"):
            run = Path(tmp) / name
            st.init_run(run, study_config(2, 1))
            t0 = time.perf_counter()
            for i in range(n):
                row = {c: 0 for c in st.SPEC_COLUMNS} | record
                row |= {"trial_id": f"p00-open-user-{i:02d}", "group": "A", "env": "open"}
                row |= {"paradigm": "user", "position": i}
                if name == "plain":
                    st.save_trajectory(run, row["trial_id"], traj)
                    st.save_operator_state(run, 0, i, row["trial_id"], state)
                    st.append_row(run, row)
                else:
                    st.store_trial(run, row, enc[i], state)
            out[name] = 1e3 * (time.perf_counter() - t0) / n
    return out


def bench_full(workers: int) -> float:
    """Wall seconds of ``sasc study run`` (full default protocol) in a temp dir."""
    tmp = tempfile.mkdtemp(prefix="sasc-bench-study-")
    try:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "sasc.cli", "study", "run", "--out", f"{tmp}/run",
             "--no-progress", "--workers", str(workers)],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
        return time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--participants", type=int, default=3, help="flights per env per loop")
    ap.add_argument("--max-time", type=float, default=30.0, help="time limit per flight (s)")
    ap.add_argument("--full", action="store_true", help="also time the full default study")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    print(f"load average before: {_load()}")
    for paradigm in ("user", "shared"):
        r = bench_loop(paradigm, args.participants, args.max_time)
        print(
            f"{paradigm:>6} loop: reference {r['reference']:7.1f} us/step, fused "
            f"{r['fused']:7.1f} us/step, ratio {r['reference'] / r['fused']:.2f}x"
        )
    s = bench_storage(20)
    print(
        f"storage per trial in the parent: plain (encode + 5 fsyncs) {s['plain']:.1f} ms, "
        f"fast (1 fsync) {s['fast']:.1f} ms, ratio {s['plain'] / s['fast']:.2f}x; "
        f"npz encoding (now in the worker) {s['encode']:.1f} ms"
    )
    if args.full:
        print(f"load average before the full study: {_load()}")
        secs = bench_full(args.workers)
        print(f"full study (1200 trials, {args.workers} workers): {secs:.1f} s wall")
        print(f"load average after: {_load()}")


if __name__ == "__main__":
    main()
