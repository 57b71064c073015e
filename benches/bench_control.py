"""Benchmarks of the safety autonomy: SaSC decision latency (SAC + allocator)
against the 20 us target, and the EDMD fit of 1M samples (basis included)
against the 100 ms target, with numpy (normal equations, lstsq) and, when the
separate venv /work/venvs/pykoopman exists, pykoopman timed in the same run.

Run: python benches/bench_control.py [--samples 1000000]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
from sasc._sasc import Edmd, SafetyController
from sasc.control import default_model

PYKOOPMAN_PY = Path("/work/venvs/pykoopman/bin/python")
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
        c.decide_batch(xs[:500], ctx, uh[:500])  # warm up
        per = []
        for k in range(0, n, 1000):  # batches of 1000 -> per-decision time per batch
            t = time.perf_counter()
            c.decide_batch(xs[k : k + 1000], ctx, uh[k : k + 1000])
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


def bench_fit(n: int) -> None:
    rng = np.random.default_rng(1)
    n_traj = 10
    t_len = n // n_traj
    states = [rng.normal(size=(t_len + 1, 6)) for _ in range(n_traj)]
    actions = [rng.uniform(-1, 1, (t_len, 2)) for _ in range(n_traj)]

    def ours():
        e = Edmd(0.02)
        for s, a in zip(states, actions, strict=False):
            e.add_trajectory(s, a)
        return e.fit(1e-10)

    def numpy_normal():
        g = np.zeros((25, 25))
        b = np.zeros((25, 6))
        for s, a in zip(states, actions, strict=False):
            p = paper_basis_numpy(s[:-1], a)
            g += p.T @ p
            b += p.T @ (s[1:] - s[:-1])
        return np.linalg.solve(g / n + 1e-10 * np.eye(25), b / n)

    def numpy_lstsq():
        p = np.vstack([paper_basis_numpy(s[:-1], a) for s, a in zip(states, actions, strict=False)])
        y = np.vstack([s[1:] - s[:-1] for s in states])
        return np.linalg.lstsq(p, y, rcond=None)[0]

    t_ours = best_of(ours)
    w_ours = ours().coefficients
    t_ne = best_of(numpy_normal)
    t_ls = best_of(numpy_lstsq, 1)
    np.testing.assert_allclose(w_ours, numpy_normal().T, rtol=1e-6, atol=1e-9)
    print(
        f"EDMD fit of {n} samples incl. basis: sasc {t_ours * 1e3:.1f} ms "
        f"({t_ours / 0.1:.2f} x the 100 ms target); numpy normal equations "
        f"{t_ne * 1e3:.1f} ms ({t_ne / t_ours:.1f} x slower); numpy lstsq {t_ls * 1e3:.1f} ms "
        f"({t_ls / t_ours:.1f} x slower)"
    )
    bench_pykoopman(n, t_ours)


PYK_SCRIPT = textwrap.dedent("""
    import sys, time, numpy as np, pykoopman as pk
    from pykoopman.observables import CustomObservables
    n = int(sys.argv[1]); rng = np.random.default_rng(1)
    xu = np.hstack([rng.normal(size=(n, 6)), rng.uniform(-1, 1, (n, 2))])
    y = np.hstack([rng.normal(size=(n, 6)), xu[:, 6:]])
    # Observables over the augmented state [x, u]: the paper's u*x terms.
    fns = [lambda z, i=i: z[:, 6] * z[:, i] for i in range(6)]
    fns += [lambda z, i=i: z[:, 7] * z[:, i] for i in range(6)]
    fns += [lambda z: z[:, 6] * np.cos(z[:, 2]), lambda z: z[:, 6] * np.sin(z[:, 2]),
            lambda z: z[:, 7] * np.cos(z[:, 2]), lambda z: z[:, 7] * np.sin(z[:, 2])]
    obs = CustomObservables(fns)
    model = pk.Koopman(observables=obs, regressor=pk.regression.EDMD())
    t = time.perf_counter(); model.fit(xu, y); print(time.perf_counter() - t)
""")


def bench_pykoopman(n: int, t_ours: float) -> None:
    usable = PYKOOPMAN_PY.exists() and (
        subprocess.run(
            [str(PYKOOPMAN_PY), "-c", "import pykoopman"], capture_output=True
        ).returncode
        == 0
    )
    if not usable:
        print(
            f"pykoopman: skipped ({PYKOOPMAN_PY} does not exist; it pins torch~=2.1, "
            "numpy<=1.26, so it lives in its own venv)"
        )
        return
    try:
        r = subprocess.run(
            [str(PYKOOPMAN_PY), "-c", PYK_SCRIPT, str(n)],
            capture_output=True,
            text=True,
            timeout=600,
            check=True,
        )
        t = float(r.stdout.strip().splitlines()[-1])
        print(
            f"pykoopman EDMD (custom observables over [x, u]) on {n} samples: {t * 1e3:.1f} ms "
            f"({t / t_ours:.1f} x slower than sasc)"
        )
    except (subprocess.SubprocessError, ValueError) as e:
        err = getattr(e, "stderr", "") or ""
        print(f"pykoopman: failed to run ({type(e).__name__}: {err.strip().splitlines()[-1:]})")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=1_000_000)
    args = ap.parse_args(argv)
    bench_latency()
    bench_fit(args.samples)


if __name__ == "__main__":
    main(sys.argv[1:])
