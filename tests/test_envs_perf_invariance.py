"""Speed work does not change what the Python envs return: fixed seeds and
fixed random actions give exactly (bit for bit, dtypes and shapes included)
the observations, rewards, flags and infos recorded from the unoptimised code.
The Rust-level trajectories are pinned by crates/sasc-core/tests/perf_invariance.rs."""

from __future__ import annotations

import hashlib
import sys

import numpy as np
import pytest
from sasc.envs import LanderEnv, LanderVectorEnv

# Digests of the unoptimised code (commit e624802); see `_digest`.
SINGLE = {
    "open": "31799d048fb631d8bcecca67e67555ac2c11b68795b2bc3842dd9675e2534efe",
    "moving": "ce9e35070d83bb168926843ce1276208c6dbb89498b80384668663fc39698fb2",
    "passage": "0ff59f1275283ee97986d40b7ec92e65d9af8326e19d11e67bb6c563bc29e2b8",
}
# Re-recorded when the vector env's infos gained the Gymnasium masks, a reset
# info and final_info (VectorEnv contract); its observations, rewards, flags,
# final_obs and outcome codes were checked equal to the previous code's.
VECTOR = {
    "moving": "4ee97afef6be1901a787976b4ff1ed695ce3c815d4b95c37070194436e821453",
}


def _feed(h, x) -> None:
    """Hashes a value with its type, dtype and shape (so float32/64 differ)."""
    if isinstance(x, np.ndarray):
        h.update(f"nd{x.dtype.str}{x.shape}".encode())
        h.update(np.ascontiguousarray(x).tobytes())
    elif isinstance(x, dict):
        h.update(b"dict")
        for k in sorted(x):
            h.update(repr(k).encode())
            _feed(h, x[k])
    elif isinstance(x, tuple | list):
        h.update(f"{type(x).__name__}{len(x)}".encode())
        for v in x:
            _feed(h, v)
    elif isinstance(x, float | np.floating):
        h.update(f"{type(x).__name__}".encode() + np.float64(x).tobytes())
    else:
        h.update(f"{type(x).__name__}:{x!r}".encode())


def _single_digest(layout: str) -> str:
    env = LanderEnv(layout=layout)
    h = hashlib.sha256()
    rng = np.random.default_rng(42)
    _feed(h, env.reset(seed=7))
    for _ in range(400):
        out = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        _feed(h, out)
        if out[2] or out[3]:
            _feed(h, env.reset())
    return h.hexdigest()


def _vector_digest(layout: str) -> str:
    env = LanderVectorEnv(9, layout=layout, seed=3, max_episode_steps=70, autoreset_mode="SameStep")
    h = hashlib.sha256()
    rng = np.random.default_rng(43)
    _feed(h, env.reset(seed=5))
    for _ in range(150):
        _feed(h, env.step(rng.uniform(-1, 1, (9, 2)).astype(np.float32)))
    return h.hexdigest()


@pytest.mark.parametrize("layout", sorted(SINGLE))
def test_single_env_outputs_equal_the_recorded_digest(layout):
    assert _single_digest(layout) == SINGLE[layout]


@pytest.mark.parametrize("layout", sorted(VECTOR))
def test_vector_env_outputs_equal_the_recorded_digest(layout):
    assert _vector_digest(layout) == VECTOR[layout]


def test_returned_arrays_are_fresh():
    """Callers may keep observations and infos: later steps must not change them."""
    env = LanderEnv(layout="moving")
    obs, info = env.reset(seed=0)
    kept = [(obs, obs.copy(), info)]
    for _ in range(5):
        o, _, _, _, i = env.step(np.array([0.6, 0.2], dtype=np.float32))
        kept.append((o, o.copy(), i))
    assert all(np.array_equal(o, c) for o, c, _ in kept)
    assert len({id(o) for o, _, _ in kept}) == len(kept)
    a, b = kept[-1][2], kept[-2][2]
    for key in ("obstacles", "engine"):
        assert not np.shares_memory(a[key], b[key])
    assert not np.shares_memory(a["obstacles"], a["safety_context"]["obstacles"])
    assert not np.shares_memory(a["safety_context"]["bounds"], b["safety_context"]["bounds"])


if __name__ == "__main__":  # prints the digests (to re-record after a physics change)
    print({k: _single_digest(k) for k in SINGLE}, {k: _vector_digest(k) for k in VECTOR})
    sys.exit(0)
