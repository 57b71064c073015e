"""Koopman fitting, the SafetyController API, and the Sa-MDA rule (property
tests) through the Python binding."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sasc import FitError, InvalidArgumentError, ModelFormatError
from sasc._sasc import Edmd, KoopmanModel, SafetyController
from sasc.control import collect, default_model, fit

CTX = {"ground_y": 3.3, "bounds": np.array([0.0, 20.0, 0.0, 21.3]), "obstacles": np.zeros((0, 5))}


@pytest.fixture(scope="module")
def data():
    env = gym.make("LunarLanderContinuous-v3")
    train = collect(env, 4000, seed=1)
    test = collect(env, 1500, seed=2)
    return train, test


def test_heldout_prediction_error_is_small_and_engine_input_helps(data):
    train, test = data
    errs = {}
    for kind in ("action", "engine"):
        m = fit(train, dt=0.02, input=kind)
        pairs = [(t.states, t.inputs(kind)) for t in test]
        errs[kind] = [m.prediction_error(pairs, s) for s in (1, 25, 50)]
    one, half, full = errs["engine"]
    assert np.all(one < [0.01, 0.01, 0.01, 0.1, 0.15, 0.1])
    assert np.all(half < full + 1e-12) or half[1] < full[1]
    assert half[:3].max() < 0.5, "0.5 s position/angle error should stay below 0.5"
    # Fitting on the applied engine command beats the commanded action at 0.5 s.
    assert errs["engine"][1].sum() < errs["action"][1].sum()


def test_fit_is_incremental_and_never_pairs_across_trajectories(data):
    train, _ = data
    a = Edmd(0.02, input="engine")
    for t in train:
        a.add_trajectory(t.states, t.engines)
    b = Edmd(0.02, input="engine")
    states = np.concatenate([t.states for t in train])
    assert a.n_samples == sum(len(t.actions) for t in train)
    assert a.n_trajectories == len(train)
    # One long array would create bogus transitions at the joins: different fit.
    joined = np.concatenate([np.vstack([t.engines, t.engines[-1:]]) for t in train])[:-1]
    b.add_trajectory(states, joined)
    assert b.n_samples == a.n_samples + len(train) - 1
    assert not np.allclose(a.fit().coefficients, b.fit().coefficients)


def test_save_load_roundtrip(tmp_path, data):
    m = fit(data[0], dt=0.02)
    p = tmp_path / "m.json"
    m.save(p)
    doc = json.loads(p.read_text())
    assert doc["format"] == "sasc-koopman" and doc["basis"] == "paper" and len(doc["w"]) == 6
    m2 = KoopmanModel.load(p)
    x, u = np.array([10, 8, 0.1, 0.5, -0.2, 0.1]), np.array([0.7, -0.6])
    np.testing.assert_array_equal(m.predict(x, u), m2.predict(x, u))
    doc["basis_dim"] = 7
    with pytest.raises(ModelFormatError, match="dimensions"):
        KoopmanModel.from_json(json.dumps(doc))
    with pytest.raises(ModelFormatError):
        KoopmanModel.from_json("{not json")


def test_jacobians_match_finite_differences(data):
    m = fit(data[0], dt=0.02)
    x, u = np.array([9.0, 8.0, 0.2, 0.4, -0.3, 0.2]), np.array([0.6, 0.7])
    a, b = m.jacobians(x, u)
    h = 1e-6
    fd_a = np.column_stack(
        [(m.predict(x + h * e, u) - m.predict(x - h * e, u)) / (2 * h) for e in np.eye(6)]
    )
    fd_b = np.column_stack(
        [(m.predict(x, u + h * e) - m.predict(x, u - h * e)) / (2 * h) for e in np.eye(2)]
    )
    np.testing.assert_allclose(a, fd_a, atol=1e-6)
    np.testing.assert_allclose(b, fd_b, atol=1e-6)
    xs = m.rollout(x, np.tile(u, (5, 1)))
    assert xs.shape == (6, 6)
    np.testing.assert_allclose(xs[1], m.predict(x, u))


def test_bad_training_data_is_refused_clearly():
    e = Edmd(0.02)
    with pytest.raises(FitError, match="at least 25 transitions"):
        e.fit()
    rng = np.random.default_rng(0)
    s = rng.normal(size=(101, 6))
    with pytest.raises(InvalidArgumentError, match="actions"):
        e.add_trajectory(s, rng.normal(size=(99, 2)))
    with pytest.raises(InvalidArgumentError, match="states"):
        e.add_trajectory(rng.normal(size=(101, 5)), rng.normal(size=(100, 2)))
    bad = s.copy()
    bad[3, 2] = np.nan
    with pytest.raises(InvalidArgumentError, match="finite"):
        e.add_trajectory(bad, rng.normal(size=(100, 2)))
    assert e.n_samples == 0
    # Engines never fired: the u terms are all zero (rank deficient).
    e.add_trajectory(s, np.zeros((100, 2)))
    with pytest.raises(FitError, match="constant|rank"):
        e.fit()
    m = e.fit(ridge=1e-6)  # regularised: the unused terms get zero weight
    assert np.all(np.isfinite(m.coefficients))
    assert np.abs(m.coefficients[:, 7:]).max() < 1e-9
    with pytest.raises(InvalidArgumentError, match="ridge"):
        e.fit(ridge=-1.0)
    with pytest.raises(InvalidArgumentError, match="dt"):
        Edmd(0.0)
    with pytest.raises(InvalidArgumentError, match="input"):
        Edmd(0.02, input="thrust")


def test_sparse_fit_reports_terms(data):
    train, test = data
    e = Edmd(0.02, input="engine")
    for t in train:
        e.add_trajectory(t.states, t.engines)
    model, report = e.fit_sparse(threshold=0.05, ridge=1e-8)
    assert len(report["terms"]) == 25
    # Kinematics: x' = x + dt vx needs vx (x4) in the x row, omega in theta's.
    assert "x4" in report["kept"]["x"] and "x6" in report["kept"]["theta"]
    assert len(report["kept"]["x"]) < 25
    pairs = [(t.states, t.engines) for t in test]
    dense = e.fit(1e-8).prediction_error(pairs, 25)
    assert model.prediction_error(pairs, 25).sum() < 2.0 * dense.sum()


def test_controller_rejects_bad_input():
    m = default_model("box2d")
    c = SafetyController(m)
    x = np.array([10, 8, 0, 0, 0, 0.0])
    with pytest.raises(InvalidArgumentError, match="state"):
        c.decide(np.array([np.nan, 8, 0, 0, 0, 0]), CTX, np.zeros(2))
    with pytest.raises(InvalidArgumentError, match="state"):
        c.decide(np.zeros(5), CTX, np.zeros(2))
    with pytest.raises(InvalidArgumentError, match="u_h"):
        c.decide(x, CTX, np.zeros(3))
    with pytest.raises(InvalidArgumentError, match="context"):
        c.decide(x, {"ground_y": 0.0}, np.zeros(2))
    with pytest.raises(InvalidArgumentError, match="obstacles"):
        c.decide(x, {**CTX, "obstacles": np.zeros((2, 4))}, np.zeros(2))
    with pytest.raises(InvalidArgumentError, match="horizon"):
        SafetyController(m, horizon=0.0)
    with pytest.raises(InvalidArgumentError, match="nominal"):
        SafetyController(m, nominal="bang")
    with pytest.raises(InvalidArgumentError, match="unknown option"):
        SafetyController(m, horizn=1.0)
    assert SafetyController(m, lookahead=0.0).config["lookahead"] is None  # 0 is off


def test_decide_batch_matches_decide():
    m = default_model("box2d")
    c = SafetyController(m)
    rng = np.random.default_rng(4)
    xs = np.column_stack(
        [
            rng.uniform(3, 17, 40),
            rng.uniform(5, 15, 40),
            rng.uniform(-0.4, 0.4, 40),
            rng.normal(0, 1, (40, 3)),
        ]
    )
    uh = rng.uniform(-1, 1, (40, 2))
    out = c.decide_batch(xs, CTX, uh)
    codes = {"accepted": 0, "blocked": 1, "replaced": 2}
    for i in range(40):
        d = c.decide(xs[i], CTX, uh[i])
        np.testing.assert_array_equal(d["u"], out["u"][i])
        assert codes[d["mode"]] == out["mode"][i] and d["reason"] == out["reason"][i]
    # Spread over threads or on one, the same decisions.
    one = c.decide_batch(xs, CTX, uh, threads=1)
    for k in ("u", "u_a", "mode"):
        np.testing.assert_array_equal(one[k], out[k])
    assert one["reason"] == out["reason"]
    with pytest.raises(InvalidArgumentError, match="threads"):
        c.decide_batch(xs, CTX, uh, threads=0)


def _hull_clearance(x, centre, radius):
    """Clearance of the lander's outline (sasc_core::cost::BODY_POINTS) to a circle."""
    pts = np.array(
        [
            [-0.467, 0.47], [0.467, 0.47], [-0.567, -0.097], [0.567, -0.097],
            [-0.567, -0.43], [0.567, -0.43], [-0.78, -0.57], [0.78, -0.57],
            [-0.985, -0.71], [0.985, -0.71],
        ]
    )  # fmt: skip
    c, s = np.cos(x[2]), np.sin(x[2])
    w = x[:2] + pts @ np.array([[c, s], [-s, c]])
    return float(np.min(np.hypot(w[:, 0] - centre[0], w[:, 1] - centre[1])) - radius)


def test_obstacle_repels_the_autonomy():
    """Next to an obstacle the autonomy's closed loop (on its model) never lets
    the hull touch it and gains clearance (barrier on the hull outline); without
    the obstacle it holds its height."""
    m = default_model("box2d")

    def run(obstacles, steps=150):
        c = SafetyController(m)
        ctx = {**CTX, "obstacles": obstacles}
        x = np.array([10.0, 10.0, 0.0, 0.0, 0.0, 0.0])
        clear = []
        for _ in range(steps):
            x = m.predict(x, _engine(c.autonomy(x, ctx)))
            if len(obstacles):
                clear.append(_hull_clearance(x, obstacles[0, :2], obstacles[0, 2]))
        return x, clear

    for ox in (11.8, 12.0):
        start = _hull_clearance(np.array([10.0, 10, 0, 0, 0, 0]), (ox, 10.0), 1.0)
        assert start < 0.25
        _, clear = run(np.array([[ox, 10.0, 1.0, 0.0, 0.0]]))
        assert min(clear) > 0.0 and clear[-1] > 0.5, (ox, min(clear), clear[-1])
    free, _ = run(np.zeros((0, 5)), 50)
    assert abs(free[1] - 10.0) < 1.0 and abs(free[2]) < 0.2


def _engine(a):
    from sasc.control.adapters import box2d_engine

    return box2d_engine(a)


finite = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    st.tuples(finite, finite),
    st.floats(0.0, 20.0),
    st.floats(4.0, 20.0),
    st.floats(-0.5, 0.5),
    st.sampled_from(["zero", "autonomy", "project"]),
)
def test_sa_mda_rule(uh, px, py, th, on_disagree):
    # The fixed limits (off by default, where recoverability decides) set, so the
    # static part of the predicate is checked too.
    limits = {"tilt": 0.6, "ground_distance": 1.0, "edge_distance": 1.0}
    c = SafetyController(default_model("box2d"), on_disagree=on_disagree, **limits)
    x = np.array([px, py, th, 0.0, 0.0, 0.0])
    d = c.decide(x, CTX, np.array(uh))
    u, ua, uh = d["u"], d["u_a"], np.array(uh)
    assert np.all(np.abs(u) <= 1.0) and np.all(np.abs(ua) <= 1.0)
    if d["mode"] == "replaced":
        np.testing.assert_array_equal(u, ua)
        assert d["reason"] not in ("agree", "disagree")
    elif d["mode"] == "accepted":
        np.testing.assert_array_equal(u, uh)
        assert uh @ ua >= 0.0 and d["reason"] == "agree"
    else:
        assert uh @ ua < 0.0 and d["reason"] == "disagree"
        if on_disagree == "zero":
            np.testing.assert_array_equal(u, 0.0)
        elif on_disagree == "autonomy":
            np.testing.assert_array_equal(u, ua)
        else:
            assert abs(u @ ua) < 1e-9 or np.any(np.abs(u) == 1.0)
    # Static predicate: tilted past the limit or low above the ground is unsafe.
    if abs(th) > 0.6 or py - CTX["ground_y"] < 1.0 or px < 1.0 or px > 19.0:
        assert d["mode"] == "replaced"


def test_docstring_examples_run():
    import doctest

    import sasc.control.controllers
    import sasc.control.wrapper

    for mod in (sasc.control.wrapper, sasc.control.controllers):
        failed, tried = doctest.testmod(mod, raise_on_error=False)
        assert tried > 0 and failed == 0, mod.__name__
