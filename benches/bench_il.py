"""pi_il inference: torch per call vs the Rust MlpPolicy per call and batched.

Run: ``python benches/bench_il.py [--n 20000]``. Trains the paper's network for a
few epochs on scripted demonstrations (the weights do not change the cost of a
forward pass), then times, in this process:

- torch, one state per call (``ILPolicy.act``: numpy -> tensor -> forward -> argmax);
- torch, raw module call on a prepared (1, 6) tensor (the floor of a torch call);
- Rust ``MlpPolicy.act`` per call;
- torch batched forward + argmax on (n, 6);
- Rust ``MlpPolicy.act_batch`` on (n, 6) (GIL released).

Prints microseconds per state and the ratios.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from sasc.imitation import TrainConfig, load_demonstrations, train_policy
from sasc.imitation.export import to_rust

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))  # the fixtures
from synthetic_demos import write_run  # noqa: E402


def per_call(fn, items, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for x in items:
            fn(x)
        best = min(best, (time.perf_counter() - t0) / len(items))
    return best * 1e6


def once(fn, repeat: int = 5) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="batch size")
    ap.add_argument("--calls", type=int, default=2000, help="single-state calls")
    args = ap.parse_args()
    torch.set_num_threads(1)  # a fair single-core comparison; Rust runs on one core too
    with tempfile.TemporaryDirectory() as d:
        demos = load_demonstrations(write_run(d, trials=4, steps=80))
    pol = train_policy(demos, TrainConfig(epochs=3), progress=False).policy
    rust = to_rust(pol)
    rng = np.random.default_rng(0)
    states = demos.states[rng.integers(0, len(demos), args.n)] + rng.normal(size=(args.n, 6))
    single = list(states[: args.calls])
    tensors = [torch.as_tensor(s[None], dtype=torch.float32) for s in single]

    net = pol.net.eval()

    def torch_raw(t):
        with torch.no_grad():
            net(t)

    t_torch = per_call(pol.act, single)
    t_raw = per_call(torch_raw, tensors)
    t_rust = per_call(rust.act, single)
    t_tb = once(lambda: pol.act_batch(states)) / args.n * 1e6
    t_rb = once(lambda: rust.act_batch(states)) / args.n * 1e6
    agree = float(np.mean(np.all(rust.act_batch(states) == pol.act_batch(states), axis=1)))
    print(f"network widths {rust.widths}, head {rust.head}; agreement rust/torch {agree:.4f}")
    print(f"torch ILPolicy.act per call      {t_torch:9.2f} us")
    print(f"torch module call (1,6) tensor   {t_raw:9.2f} us")
    print(f"rust MlpPolicy.act per call      {t_rust:9.2f} us   "
          f"x{t_torch / t_rust:.1f} vs torch act, x{t_raw / t_rust:.1f} vs raw module")  # fmt: skip
    print(f"torch batched (n={args.n})        {t_tb:9.3f} us/state")
    print(
        f"rust act_batch (n={args.n})       {t_rb:9.3f} us/state   "
        f"x{t_tb / t_rb:.1f} vs torch batched"
    )
    print(f"rust act_batch vs torch per call x{t_torch / t_rb:.0f}")


if __name__ == "__main__":
    main()
