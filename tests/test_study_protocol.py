"""The study protocol: balanced groups, counterbalanced env orders, trial sequence, seeds."""

from __future__ import annotations

import collections

import pytest
from sasc.study.protocol import ENVS, build_protocol, trial_id, trial_seed


def test_paper_protocol_shape_and_balanced_groups():
    p = build_protocol()
    assert len(p.trials()) == len(p) == 20 * 3 * 2 * 10
    assert len(p.group("A")) == len(p.group("B")) == 10
    for plan in p.participants:
        assert len(plan.trials) == 60
        assert [t.position for t in plan.trials] == list(range(60))
        # One paradigm entirely first, then the other, in the group's order.
        first = {t.paradigm for t in plan.trials[:30]}
        assert first == {"user" if plan.group == "A" else "shared"}
        # Same env order in both paradigms, 10 consecutive trials per block.
        envs = [t.env for t in plan.trials]
        expect = [e for e in plan.env_order for _ in range(10)] * 2
        assert envs == expect
        assert [t.block for t in plan.trials] == [i // 10 for i in range(60)]
        assert [t.trial for t in plan.trials] == list(range(10)) * 6


def test_env_orders_counterbalanced_within_each_group():
    p = build_protocol(n_participants=12, trials_per_cell=1, seed=3)
    for g in ("A", "B"):
        plans = [pl for pl in p.participants if pl.group == g]
        # 6 participants per group: each of the 6 permutations exactly once.
        assert len({pl.env_order for pl in plans}) == 6
        for pos in range(3):
            counts = collections.Counter(pl.env_order[pos] for pl in plans)
            assert set(counts.values()) == {2}
    p20 = build_protocol()
    for g in ("A", "B"):
        plans = [pl for pl in p20.participants if pl.group == g]
        # First 9 participants of the group: 3 Latin squares, so 3 per env per position.
        for pos in range(3):
            counts = collections.Counter(pl.env_order[pos] for pl in plans[:9])
            assert set(counts.values()) == {3}


def test_same_seed_same_protocol_other_seed_other_groups():
    a, b = build_protocol(seed=7), build_protocol(seed=7)
    assert a.trials() == b.trials()
    groups = {tuple(build_protocol(seed=s).group("A")) for s in range(5)}
    assert len(groups) > 1


def test_trial_ids_and_seeds():
    p = build_protocol(n_participants=4, trials_per_cell=3)
    ids = [t.trial_id for t in p.trials()]
    seeds = [t.seed for t in p.trials()]
    assert len(set(ids)) == len(ids) and len(set(seeds)) == len(seeds)
    t = p.participants[3].trials[0]
    assert t.trial_id == trial_id(3, t.env, t.paradigm, 0) == f"p03-{t.env}-{t.paradigm}-00"
    assert all(0 <= s < 2**63 for s in seeds)
    # A trial's seed depends on its identity only, not on which envs are run.
    sub = build_protocol(n_participants=4, trials_per_cell=3, envs=("passage",))
    s = next(x for x in sub.trials() if x.trial_id == "p01-passage-user-02")
    assert s.seed == trial_seed(0, 1, "passage", "user", 2)
    full = next(x for x in p.trials() if x.trial_id == "p01-passage-user-02")
    assert full.seed == s.seed


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_participants": 3}, "even"),
        ({"n_participants": 0}, "n_participants"),
        ({"n_participants": 2.0}, "n_participants must be an int"),
        ({"trials_per_cell": 0}, "trials_per_cell"),
        ({"seed": -1}, "seed"),
        ({"envs": ()}, "at least one"),
        ({"envs": ("open", "open")}, "repeat"),
        ({"envs": ("moon",)}, "unknown"),
        ({"envs": "open"}, "string"),
    ],
)
def test_bad_arguments_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        build_protocol(**kwargs)


def test_env_keys_are_the_contract_keys():
    assert ENVS == ("open", "moving", "passage")
