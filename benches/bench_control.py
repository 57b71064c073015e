"""Benchmarks of the safety autonomy: SaSC decision latency (SAC + allocator)
against the 20 us target, and the EDMD fit of 1M samples (basis included)
against the 100 ms target, with numpy (normal equations, lstsq) and, when the
separate venv exists ($SASC_PYKOOPMAN_PYTHON, default /work/venvs/pykoopman/bin/python),
pykoopman timed on the same data in the same run.

Run: python benches/bench_control.py [--samples 1000000] [--part all|latency|fit]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
from sasc._sasc import Edmd, SafetyController
from sasc.control import default_model

CTX = {"ground_y": 3.3, "bounds": np.array([0.0, 20.0, 0.0, 21.3]), "obstacles": np.zeros((0, 5))}


def paper_basis_numpy(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The paper's 25 observables, vectorised: (n, 6), (n, 2) -> (n, 25)."""
    c, s = np.cos(x[:, 2:3]), np.sin(x[:, 2:3])
    return np.hstack(
        [
            np.ones((len(x), 1)),
            x,
            u,
            u[:, :1] * x,
            u[:, 1:] * x,
            u[:, :1] * c,
            u[:, :1] * s,
            u[:, 1:] * c,
            u[:, 1:] * s,
        ]
    )


def best_of(f, repeats: int = 3) -> float:
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return min(ts)


def bench_latency(n: int = 20_000) -> None:
    model = default_model("box2d")
    rng = np.random.default_rng(0)
    xs = np.column_stack(
        [
            rng.uniform(3, 17, n),
            rng.uniform(6, 15, n),
            rng.uniform(-0.3, 0.3, n),
            rng.normal(0, 1, (n, 3)),
        ]
    )
    uh = rng.uniform(-1, 1, (n, 2))
    for ctx_name, ctx in [
        ("no obstacles", CTX),
        (
            "3 obstacles",
            {
                **CTX,
                "obstacles": np.array(
                    [[5, 9, 1, 0.3, 0], [12, 12, 1.5, 0, -0.2], [15, 7, 0.8, 0, 0]]
                ),
            },
        ),
    ]:
        c = SafetyController(model)
        c.decide_batch(xs[:500], ctx, uh[:500], threads=1)  # warm up
        per = []
        for k in range(0, n, 1000):  # batches of 1000 -> per-decision time per batch
            t = time.perf_counter()
            # One thread: a decision's latency, not the batch's throughput.
            c.decide_batch(xs[k : k + 1000], ctx, uh[k : k + 1000], threads=1)
            per.append((time.perf_counter() - t) / 1000)
        py = []
        for i in range(2000):
            t = time.perf_counter()
            c.decide(xs[i], ctx, uh[i])
            py.append(time.perf_counter() - t)
        med = np.median(per) * 1e6
        print(
            f"SaSC decision (SAC horizon {c.config['horizon']} s + allocator, {ctx_name}): "
            f"median {med:.1f} us in Rust (decide_batch) = {med / 20:.2f} x the 20 us target; "
            f"{np.median(py) * 1e6:.1f} us per Python decide() call"
        )


def bench_fit(n: int, repeats: int = 5) -> None:
    """EDMD fit of `n` samples (10 trajectories, seed 1) incl. the basis: sasc vs numpy
    (normal equations; lstsq) vs pykoopman, all on the same data in the same run."""
    rng = np.random.default_rng(1)
    n_traj = 10
    t_len = n // n_traj
    states = [rng.normal(size=(t_len + 1, 6)) for _ in range(n_traj)]
    actions = [rng.uniform(-1, 1, (t_len, 2)) for _ in range(n_traj)]
    n = n_traj * t_len

    def ours():
        e = Edmd(0.02)
        for s, a in zip(states, actions, strict=True):
            e.add_trajectory(s, a)
        return e.fit(1e-10)

    def numpy_normal():
        g = np.zeros((25, 25))
        b = np.zeros((25, 6))
        for s, a in zip(states, actions, strict=True):
            p = paper_basis_numpy(s[:-1], a)
            g += p.T @ p
            b += p.T @ (s[1:] - s[:-1])
        return np.linalg.solve(g / n + 1e-10 * np.eye(25), b / n)

    def numpy_lstsq():
        p = np.vstack([paper_basis_numpy(s[:-1], a) for s, a in zip(states, actions, strict=True)])
        y = np.vstack([s[1:] - s[:-1] for s in states])
        return np.linalg.lstsq(p, y, rcond=None)[0]

    ours()  # warm up (thread pool, page faults)
    # Interleaved repeats: the machine is shared, so each method sees the same load.
    times: dict[str, list[float]] = {"sasc": [], "numpy normal equations": [], "numpy lstsq": []}
    methods = {"sasc": ours, "numpy normal equations": numpy_normal, "numpy lstsq": numpy_lstsq}
    for _ in range(repeats):
        for name, f in methods.items():
            # OpenBLAS's workers spin for a while after numpy's last call; on 2
            # cores a method timed right after would share its core with them.
            time.sleep(0.3)
            times[name].append(best_of(f, 1))
    w_ours = ours().coefficients
    np.testing.assert_allclose(w_ours, numpy_normal().T, rtol=1e-6, atol=1e-9)
    rows = {k: (min(v), float(np.median(v))) for k, v in times.items()}
    pyk = bench_pykoopman(states, actions, w_ours)
    if isinstance(pyk, str):
        note = pyk
    else:
        rows["pykoopman 1.2.1 EDMD"] = pyk[0]
        note = pyk[1]
    t_ours = rows["sasc"][0]
    print(f"EDMD fit of {n} samples incl. basis (paper basis, 25 terms), {repeats} repeats:")
    print("| method | best ms | median ms | best / sasc best |")
    print("|---|---|---|---|")
    for k, (best, med) in rows.items():
        print(f"| {k} | {best * 1e3:.1f} | {med * 1e3:.1f} | {best / t_ours:.2f} |")
    print(
        f"sasc best = {t_ours / 0.1:.2f}, median = {rows['sasc'][1] / 0.1:.2f} x the 100 ms target"
    )
    print(note)


PYKOOPMAN_PY = Path(os.environ.get("SASC_PYKOOPMAN_PYTHON", "/work/venvs/pykoopman/bin/python"))

# Runs inside the pykoopman venv: argv = data.npz, repeats. Prints one JSON line.
PYK_SCRIPT = textwrap.dedent("""
    import json, sys, time
    import numpy as np
    import pykoopman as pk
    from pykoopman.observables._base import BaseObservables

    class PaperObservables(BaseObservables):
        # The paper's 25 terms on the augmented state z = [x (6), u (2)], in sasc's
        # order [1, x, u, u1*x, u2*x, u1 cos x3, u1 sin x3, u2 cos x3, u2 sin x3]
        # (EDMDc's lifting psi(x) + B u cannot express the u*x terms).
        def fit(self, x, y=None):
            self.n_input_features_ = x.shape[1]
            self.n_output_features_ = 25
            self.n_consumed_samples = 0
            m = np.zeros((x.shape[1], 25))
            m[np.arange(8), np.arange(1, 9)] = 1.0  # z = lifted[1:9]
            self.measurement_matrix_ = m
            return self

        def transform(self, z):
            x, u = z[:, :6], z[:, 6:8]
            c, s = np.cos(z[:, 2:3]), np.sin(z[:, 2:3])
            u1, u2 = u[:, :1], u[:, 1:]
            return np.hstack([np.ones((len(z), 1)), x, u, u1 * x, u2 * x,
                              u1 * c, u1 * s, u2 * c, u2 * s])

        def get_feature_names(self, input_features=None):
            return [str(i) for i in range(25)]

    d = np.load(sys.argv[1])
    xu, y = d["xu"], d["y"]
    times = []
    for _ in range(int(sys.argv[2])):
        model = pk.Koopman(observables=PaperObservables(), regressor=pk.regression.EDMD())
        t = time.perf_counter()
        model.fit(xu, y)
        times.append(time.perf_counter() - t)
    k = np.real(model.ur @ model.A @ model.ur.T)  # full lifted operator, 25 x 25
    print(json.dumps({"times": times, "k_state_rows": k[1:7].tolist(),
                      "version": pk.__version__}))
""")


def bench_pykoopman(states, actions, w_ours: np.ndarray, repeats: int = 2):
    """Times pykoopman's EDMD on the same transitions in its own venv (it pins
    torch~=2.1 and numpy<=1.26). Returns ((best, median), note) or a skip note."""
    if not PYKOOPMAN_PY.exists():
        return (
            f"pykoopman: SKIPPED, {PYKOOPMAN_PY} does not exist (set SASC_PYKOOPMAN_PYTHON to "
            "the python of a venv with pykoopman 1.2.1; it pins torch~=2.1, numpy<=1.26, so it "
            "lives in its own venv)"
        )
    xu = np.vstack([np.hstack([s[:-1], a]) for s, a in zip(states, actions, strict=True)])
    # Targets: next state; the next-input columns are placeholders (the input rows of K
    # are not compared: sasc fits only the state rows).
    y = np.vstack([np.hstack([s[1:], a]) for s, a in zip(states, actions, strict=True)])
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "data.npz"
        np.savez(path, xu=xu, y=y)
        try:
            r = subprocess.run(
                [str(PYKOOPMAN_PY), "-c", PYK_SCRIPT, str(path), str(repeats)],
                capture_output=True,
                text=True,
                timeout=900,
                check=True,
            )
            out = json.loads(r.stdout.strip().splitlines()[-1])
        except (subprocess.SubprocessError, ValueError, IndexError) as e:
            err = (getattr(e, "stderr", "") or "").strip().splitlines()[-1:]
            return f"pykoopman: FAILED to run ({type(e).__name__}: {err})"
    # Like for like: pykoopman's state rows of K must equal sasc's W + [0 I 0].
    k_ours = w_ours.copy()
    k_ours[:, 1:7] += np.eye(6)
    k_pyk = np.array(out["k_state_rows"])
    diff = float(np.max(np.abs(k_pyk - k_ours)))
    tol = 1e-8
    verdict = "agree" if diff <= tol else "DISAGREE"
    note = (
        f"pykoopman {out['version']} ({PYKOOPMAN_PY}): EDMD regressor over custom observables "
        f"(the paper's 25 terms on [x, u]); its timed fit includes lifting x and y and the SVD; "
        f"state rows of K {verdict} with sasc: max |K_pyk - K_sasc| = {diff:.1e} (tol {tol:.0e})"
    )
    ts = out["times"]
    return (min(ts), float(np.median(ts))), note


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--part", choices=["all", "latency", "fit"], default="all")
    args = ap.parse_args(argv)
    if args.part in ("all", "latency"):
        bench_latency()
    if args.part in ("all", "fit"):
        bench_fit(args.samples)


if __name__ == "__main__":
    main(sys.argv[1:])
