"""Behaviour cloning: discretisation, network shape, learning a known rule,
save/load, and the Rust forward pass agreeing with torch."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from sasc.errors import InvalidArgumentError, ModelFormatError
from sasc.imitation import (
    Discretisation,
    ILPolicy,
    PolicyConfig,
    TrainConfig,
    load_demonstrations,
    train_policy,
)
from sasc.imitation.dataset import from_trajectories
from sasc.imitation.export import export_mlp, load_mlp, to_rust
from sasc.imitation.policy import BCNet
from sasc.imitation.train import accuracy, split_by_trajectory
from synthetic_demos import write_run

FAST = dict(epochs=40, lr=3e-3, batch_size=128, patience=10)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return write_run(tmp_path_factory.mktemp("run"), n_participants=2, trials=6, steps=100)


@pytest.fixture(scope="module")
def trained(run_dir):
    demos = load_demonstrations(run_dir)
    return demos, train_policy(demos, TrainConfig(seed=3, **FAST), progress=False)


# -- discretisation and network -------------------------------------------------------


def test_discretisation_round_trip():
    d = Discretisation()
    assert d.values == (-1.0, -0.5, 0.0, 0.5, 1.0)
    v = np.array(d.values)
    np.testing.assert_array_equal(d.to_value(d.to_class(v)), v)
    # continuous -> nearest value
    u = np.array([[-0.9, 0.2], [0.74, -0.26], [0.3, 1.0]])
    np.testing.assert_array_equal(d.to_value(d.to_class(u)), [[-1.0, 0.0], [0.5, -0.5], [0.5, 1.0]])
    c = d.to_class(u)
    np.testing.assert_array_equal(d.split(d.joint(c)), c)
    assert set(d.joint(np.array([[i, j] for i in range(5) for j in range(5)]))) == set(range(25))
    with pytest.raises(InvalidArgumentError, match="classes"):
        d.to_value(np.array([5]))
    with pytest.raises(InvalidArgumentError, match="finite"):
        d.to_class(np.array([np.nan]))


@pytest.mark.parametrize("head,n_out", [("factored", 10), ("joint", 25)])
def test_network_shape(head, n_out):
    net = BCNet(PolicyConfig(head=head))
    widths = [(m.in_features, m.out_features) for m in net.linear_layers()]
    assert widths == [(6, 32), (32, 64), (64, 64), (64, n_out)]
    assert net(torch.zeros(7, 6)).shape == (7, n_out)
    pol = ILPolicy(net, PolicyConfig(head=head))
    a = pol.act_batch(np.random.default_rng(0).normal(size=(9, 6)))
    assert a.shape == (9, 2) and set(np.unique(a)) <= set(Discretisation().values)


def test_bad_config_and_states():
    with pytest.raises(InvalidArgumentError, match="head"):
        PolicyConfig(head="three")
    pol = ILPolicy(BCNet(PolicyConfig()), PolicyConfig())
    with pytest.raises(ValueError, match=r"shape \(n, 6\)"):
        pol.act_batch(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="finite"):
        pol.act_batch(np.full((2, 6), np.nan))
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        pol.act(np.zeros(7))


# -- data set --------------------------------------------------------------------------


def test_filters_select_trials(run_dir):
    all_ = load_demonstrations(run_dir, paradigm=None, outcome=None)
    shared = load_demonstrations(run_dir)
    assert len(all_.trajectories) == 2 * 2 * 6
    assert all(t.row["paradigm"] == "shared" and t.row["outcome"] == "success"
               for t in shared.trajectories)  # fmt: skip
    assert 0 < len(shared.trajectories) < 12
    p1 = load_demonstrations(run_dir, participant=1, outcome=None)
    assert {t.row["participant"] for t in p1.trajectories} == {1}
    assert len(load_demonstrations(run_dir, env="passage")) == 0
    # states are the pre-action states; labels are u_h unless asked otherwise
    tr = shared.trajectories[0]
    np.testing.assert_array_equal(shared.states[: tr.u.shape[0]], tr.states[:-1])
    np.testing.assert_array_equal(shared.actions[: tr.u.shape[0]], tr.u_h)
    assert load_demonstrations(run_dir, label="u").label == "u"
    with pytest.raises(ValueError, match="label"):
        load_demonstrations(run_dir, label="u_a")


def test_split_is_by_trajectory_and_seeded():
    tr, va = split_by_trajectory(10, 0.2, seed=1)
    assert len(va) == 2 and not set(tr) & set(va) and len(tr) + len(va) == 10
    np.testing.assert_array_equal(split_by_trajectory(10, 0.2, seed=1)[1], va)
    assert len(split_by_trajectory(1, 0.2, seed=1)[1]) == 0


def test_training_rejects_bad_data(run_dir):
    empty = load_demonstrations(run_dir, env="passage")
    with pytest.raises(ValueError, match="empty"):
        train_policy(empty, progress=False)
    demos = load_demonstrations(run_dir)
    tr = demos.trajectories[0]
    tr.states = tr.states.copy()
    tr.states[3, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        from_trajectories([tr])
    tr.states = tr.states[:, :5]
    with pytest.raises(ValueError, match="states"):
        from_trajectories([tr])
    demos2 = load_demonstrations(run_dir)
    demos2.states = demos2.states.copy()
    demos2.states[0, 0] = np.inf
    with pytest.raises(ValueError, match="finite"):
        train_policy(demos2, progress=False)
    with pytest.raises(ValueError, match="epochs"):
        TrainConfig(epochs=0)


# -- learning ----------------------------------------------------------------------------


def test_policy_imitates_scripted_pilot_on_held_out_trajectories(trained):
    demos, res = trained
    assert res.val_ids and not set(res.val_ids) & set(res.train_ids)
    val = demos.subset(i for i, t in enumerate(demos.trajectories) if t.trial_id in res.val_ids)
    acc = accuracy(res.policy, val.states, val.actions)
    # chance: the majority class of each axis in the held-out labels
    d = res.policy.config.discretisation
    cls = d.to_class(val.actions)
    majority = [np.bincount(cls[:, k]).max() / len(cls) for k in range(2)]
    assert acc["mean"] > 0.85, acc
    # the closed loop hovers, so main is mostly one class; side carries the test
    assert acc["main"] >= majority[0] and acc["side"] > majority[1] + 0.2, (acc, majority)
    assert res.history[-1]["train_loss"] < res.history[0]["train_loss"]


def test_training_is_seeded(run_dir):
    demos = load_demonstrations(run_dir, participant=0)
    cfg = TrainConfig(seed=5, epochs=3, batch_size=64)
    a = train_policy(demos, cfg, progress=False).policy
    b = train_policy(demos, cfg, progress=False).policy
    sa, sb = a.net.state_dict(), b.net.state_dict()
    assert sa.keys() == sb.keys()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)


def test_joint_head_trains_and_round_trips(run_dir, tmp_path):
    demos = load_demonstrations(run_dir, participant=0)
    cfg = TrainConfig(seed=0, epochs=3, policy=PolicyConfig(head="joint"))
    pol = train_policy(demos, cfg, progress=False).policy
    assert pol.logits(demos.states[:4]).shape == (4, 25)
    back = ILPolicy.load(pol.save(tmp_path / "joint")[0])
    assert back.config.head == "joint"
    np.testing.assert_array_equal(back.act_batch(demos.states), pol.act_batch(demos.states))


def test_save_load_round_trip(trained, tmp_path):
    _, res = trained
    pt, js = res.policy.save(tmp_path / "policy-open")
    cfg = json.loads(js.read_text())
    assert cfg["architecture"]["hidden"] == [32, 64, 64]
    assert cfg["discretisation"]["values"] == [-1.0, -0.5, 0.0, 0.5, 1.0]
    assert len(cfg["normalisation"]["mean"]) == 6 and cfg["training"]["label"] == "u_h"
    # the weights file loads without unpickling code
    assert "input_mean" in torch.load(pt, weights_only=True)
    back = ILPolicy.load(pt)
    x = np.random.default_rng(1).normal(size=(50, 6)) * 3
    np.testing.assert_array_equal(back.logits(x), res.policy.logits(x))
    js.write_text(json.dumps({**cfg, "format": "other"}))
    with pytest.raises(ModelFormatError):
        ILPolicy.load(pt)


# -- Rust inference ----------------------------------------------------------------------


@pytest.mark.parametrize("head", ["factored", "joint"])
def test_rust_matches_torch(trained, tmp_path, head):
    demos, res = trained
    if head == "factored":
        pol = res.policy
    else:
        torch.manual_seed(0)
        pol = ILPolicy(BCNet(PolicyConfig(head="joint"), demos.states.mean(0), demos.states.std(0)),
                       PolicyConfig(head="joint"))  # fmt: skip
    rust = load_mlp(export_mlp(pol, tmp_path / "p.mlp.json"))
    assert rust.widths == [6, 32, 64, 64, pol.config.n_outputs] and rust.head == head
    rng = np.random.default_rng(2)
    near = demos.states[::3] + rng.normal(size=(len(demos.states[::3]), 6)) * demos.states.std(0)
    far = rng.normal(size=(200, 6)) * 5 * demos.states.std(0)
    x = np.concatenate([near, far])
    want = pol.logits(x)
    # torch computes in f32 and Rust in f64: within 1e-5 where the demonstrations live,
    # and within f32's relative rounding (logits of order 100) far outside them
    n = len(near)
    np.testing.assert_allclose(rust.logits(x[:n]), want[:n], atol=1e-5, rtol=0)
    np.testing.assert_allclose(rust.logits(x), want, atol=1e-5, rtol=1e-6)
    np.testing.assert_allclose(rust.logits(x[0]), want[0], atol=1e-5, rtol=0)
    # actions agree except where two logits tie within float32 rounding
    got = rust.act_batch(x)
    ref = pol.act_batch(x)
    srt = np.sort(want if head == "joint" else want[:, :5], axis=1)
    clear = (srt[:, -1] - srt[:, -2]) > 1e-4
    np.testing.assert_array_equal(got[clear], ref[clear])
    assert np.mean(np.all(got == ref, axis=1)) > 0.99
    np.testing.assert_array_equal(rust.act(x[3]), got[3])
    # f64 torch forward (same weights) agrees to rounding of f64
    net64 = pol.net.double()
    with torch.no_grad():
        w64 = net64(torch.as_tensor(x)).numpy()
    pol.net.float()
    np.testing.assert_allclose(rust.logits(x), w64, atol=1e-9)


def test_rust_rejects_bad_input(trained):
    rust = to_rust(trained[1].policy)
    with pytest.raises(ValueError, match="state"):
        rust.act(np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        rust.act(np.array([0, 0, np.nan, 0, 0, 0.0]))
    with pytest.raises(ValueError, match=r"\(n, 6\)"):
        rust.act_batch(np.zeros((4, 3)))
    assert rust.act_batch(np.zeros((4, 6), dtype=np.float32)).shape == (4, 2)
    with pytest.raises(ModelFormatError):
        type(rust).from_json('{"format": "sasc-mlp"}')
