"""Surrogate operators: each degrades the competent pilot the way its name says."""

from __future__ import annotations

import numpy as np
import pytest
from sasc.errors import InvalidArgumentError
from sasc.operators import surrogates as s
from sasc.operators.base import Operator

STATE = np.array([10.0, 8.0, 0.1, 0.5, -0.2, 0.0])
INFO = {
    "obstacles": np.array([[14.0, 8.0, 1.0, -3.0, 0.0]]),
    "safety_context": {"ground_y": 1.0, "bounds": np.array([0, 40, 0, 20.0])},
}


class ConstantPilot:
    def __init__(self):
        self.calls = []

    def act(self, state, info):
        self.calls.append(np.array(state))
        return np.array([0.2, 0.3])


def test_every_surrogate_is_an_operator():
    pilot = ConstantPilot()
    ops = [
        s.PilotOperator(pilot),
        s.NoisyOperator(pilot),
        s.LaggyOperator(pilot),
        s.BangBangOperator(pilot),
        s.RandomOperator(),
        s.AdversarialOperator(),
    ]
    for op in ops:
        assert isinstance(op, Operator)
        op.reset(INFO)
        a = op.act(STATE, INFO)
        assert a.shape == (2,) and np.all(np.abs(a) <= 1.0)


def test_noisy_and_laggy_probabilities():
    pilot = ConstantPilot()
    assert np.array_equal(s.NoisyOperator(pilot, p=0.0).act(STATE, INFO), [0.2, 0.3])
    noisy = s.NoisyOperator(pilot, p=1.0, seed=1)
    assert len({tuple(noisy.act(STATE, INFO)) for _ in range(5)}) == 5
    share = np.mean([not np.array_equal(s.NoisyOperator(pilot, 0.3, k).act(STATE, INFO), [0.2, 0.3])
                     for k in range(400)])  # fmt: skip
    assert 0.22 < share < 0.38
    laggy = s.LaggyOperator(s.RandomOperator(seed=0), p=1.0)
    first = laggy.act(STATE, INFO)
    assert all(np.array_equal(laggy.act(STATE, INFO), first) for _ in range(5))
    with pytest.raises(InvalidArgumentError, match="p must be a probability"):
        s.NoisyOperator(pilot, p=1.5)


def test_bang_bang_is_delayed_and_on_off():
    pilot = ConstantPilot()
    op = s.BangBangOperator(pilot, delay_s=0.1, noise=0.0)
    states = [STATE + k for k in range(8)]
    actions = [op.act(x, INFO) for x in states]
    assert all(set(a[0:1]) <= {-1.0, 1.0} and a[1] in (-1.0, 0.0, 1.0) for a in actions)
    np.testing.assert_array_equal(pilot.calls[-1], states[-1 - 5])  # 0.1 s = 5 steps late
    np.testing.assert_array_equal(actions[-1], [1.0, 0.0])  # 0.2 -> on, 0.3 -> side dead


def test_adversary_targets_the_nearest_obstacle_then_the_ground():
    adv = s.AdversarialOperator()
    assert adv.target(STATE, INFO) == (14.0, 8.0)
    no_obstacles = {**INFO, "obstacles": np.zeros((0, 5))}
    assert adv.target(STATE, no_obstacles) == (10.0, 0.0)
    assert adv.act(STATE, no_obstacles)[0] == -1.0  # falls: main off
