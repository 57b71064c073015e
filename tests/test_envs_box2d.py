"""The rapier lander flies like Gymnasium's Box2D LunarLander: the same
open-loop actions from the same start give trajectories that agree closely
for 2 s (no dispersion, no initial push in either)."""

from __future__ import annotations

import numpy as np
import pytest
from sasc import _sasc

gym = pytest.importorskip("gymnasium")
pytest.importorskip("Box2D")


class _NoDispersion:
    """Stands in for Gymnasium's np_random inside step: dispersion 0."""

    def uniform(self, low=0.0, high=1.0, size=None):
        return 0.0 if size is None else np.zeros(size)


def _actions() -> np.ndarray:
    # Full main, then turning both ways with side engines, then mixed.
    seq = [[0.6, 0.0]] * 20 + [[0.2, 0.8]] * 15 + [[0.2, -0.9]] * 15
    seq += [[1.0, 0.0]] * 15 + [[-1.0, 0.6]] * 15 + [[0.4, -0.6]] * 20
    return np.array(seq, dtype=np.float64)


def _fly_box2d(core: _sasc.LanderCore, actions: np.ndarray) -> np.ndarray:
    env = gym.make("LunarLander-v3", continuous=True).unwrapped
    env.reset(seed=0)

    def place():
        hx, hy, ha = core.scene()["hull_pose"]
        env.lander.position = (hx, hy)
        env.lander.angle = ha
        env.lander.linearVelocity = (0.0, 0.0)
        env.lander.angularVelocity = 0.0
        # Gymnasium's legs[0] is the +x leg (i = -1), ours is [left, right].
        poses = core.leg_poses()
        for leg, (x, y, a) in zip(env.legs, (poses[1], poses[0]), strict=True):
            leg.position = (float(x), float(y))
            leg.angle = float(a)
            leg.linearVelocity = (0.0, 0.0)
            leg.angularVelocity = 0.0

    # Gymnasium's reset steps once with the legs far from their joints; Box2D
    # warm-starts the next step with those joint impulses. Flush them with
    # one weightless step from our start, then start for real.
    place()
    gravity = env.world.gravity
    env.world.gravity = (0.0, 0.0)
    env.world.Step(1.0 / 50, 6 * 30, 2 * 30)
    env.world.gravity = gravity
    place()
    env.np_random = _NoDispersion()
    out = []
    for a in actions:
        env.step(a.astype(np.float32))
        b = env.lander
        c = b.worldCenter
        out.append([c.x, c.y, b.angle, b.linearVelocity.x, b.linearVelocity.y, b.angularVelocity])
    env.close()
    return np.array(out)


def test_trajectories_agree_with_box2d_for_two_seconds():
    config = '{"physics": {"dispersion": false, "initial_random": 0.0}}'
    core = _sasc.LanderCore(_sasc.preset_layout("open"), config)
    # Box2D's world is 20 m x 13.3 m with terrain below y = 6.7: start high.
    core.reset(0, np.array([10.0, 9.0, 0.0, 0.0, 0.0, 0.0]))
    actions = _actions()
    ref = _fly_box2d(core, actions)
    ours = np.array([(core.step(a), core.state)[1] for a in actions])
    err = np.abs(ours - ref)
    pos = np.hypot(err[:, 0], err[:, 1])
    # Agreement after 1 s and 2 s (100 steps): position (m), angle (rad).
    print(
        f"max |dpos| 1 s {pos[:50].max():.4f} m, 2 s {pos.max():.4f} m; "
        f"max |dtheta| {err[:, 2].max():.4f} rad; max |dv| {err[:, 3:5].max():.4f} m/s"
    )
    # Measured: 2.5 mm after 1 s, 0.14 m after 2 s (the tilt differs by
    # ~0.3% per side-engine step and the main engine turns tilt into drift).
    assert pos[:50].max() < 0.01
    assert pos.max() < 0.25
    assert err[:, 2].max() < 0.08
    assert err[:50, 3:5].max() < 0.05
    # The manoeuvre really moves the lander (the test is not trivially met).
    assert np.ptp(ref[:, 2]) > 0.3 and np.ptp(ref[:, 1]) > 1.0
