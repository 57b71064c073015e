"""Evaluation of pi_il / pi_il-sc: path deviation, the allocator-consistency check,
and (with the env and control rooms installed) rollouts in the real envs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from sasc.imitation.evaluate import Episode, summarise
from sasc.imitation.scores import PATH_SPACING_M, allocator_violations, path_deviation


def test_path_deviation_is_distance_to_nearest_demo():
    x = np.linspace(0, 10, 50)
    demo_low = np.stack([x, np.zeros_like(x)], 1)
    demo_high = np.stack([x, np.full_like(x, 5.0)], 1)
    rep = np.stack([x, np.full_like(x, 1.0)], 1)
    # distances are to the demos resampled every PATH_SPACING_M: within half a spacing
    tol = PATH_SPACING_M / 2
    assert path_deviation(rep, [demo_low, demo_high]) == pytest.approx(1.0, abs=tol)
    assert path_deviation(demo_high, [demo_low, demo_high]) == pytest.approx(0.0, abs=1e-12)
    # distance is to the polyline, not to its vertices
    coarse = np.array([[0.0, 0.0], [10.0, 0.0]])
    assert path_deviation(rep, [coarse]) == pytest.approx(1.0, abs=tol)
    assert math.isnan(path_deviation(rep, []))
    with pytest.raises(ValueError, match="path"):
        path_deviation(np.zeros((3, 3)), [demo_low])


def _traj(uh, ua, u, mode):
    return {"u_h": np.array(uh, float), "u_a": np.array(ua, float), "u": np.array(u, float),
            "mode": np.array(mode, np.int8)}  # fmt: skip


def test_allocator_violations_detects_every_wrong_step():
    uh = [[1.0, 0.5], [1.0, 0.5], [0.5, -1.0]]
    ua = [[0.2, 0.1], [-1.0, -0.2], [0.3, 0.3]]
    ok = _traj(uh, ua, [[1.0, 0.5], [0.0, 0.0], [0.3, 0.3]], [0, 1, 2])
    assert allocator_violations(ok) == 0
    # accepted but applied something else; blocked though <u_h, u_a> >= 0; replaced wrongly
    cases = [
        ([[0.5, 0.5], [0.0, 0.0], [0.3, 0.3]], [0, 1, 2]),
        ([[0.0, 0.0], [0.0, 0.0], [0.3, 0.3]], [1, 1, 2]),
        ([[1.0, 0.5], [0.0, 0.0], [0.5, -1.0]], [0, 1, 2]),
    ]
    for u, mode in cases:
        assert allocator_violations(_traj(uh, ua, u, mode)) == 1, (u, mode)


def test_summary_counts_outcomes():
    s = np.zeros((5, 6))
    s[:, 0] = np.arange(5)
    base = {"states": s, "clearance": np.array([3.0, 2.0, 1.5, 2.0, 2.5]),
            "u_h": np.zeros((4, 2)), "u_a": np.zeros((4, 2)), "u": np.zeros((4, 2)),
            "mode": np.zeros(4, np.int8)}  # fmt: skip
    eps = [Episode("passage", "pi_il_sc", i, o, dict(base))
           for i, o in enumerate(["success", "success", "crash_obstacle", "timeout"])]  # fmt: skip
    m = summarise(eps, [s[:, :2]])
    assert m["n"] == 4 and m["success"] == 0.5 and m["crash_obstacle"] == 0.25
    assert m["timeout"] == 0.25 and m["crash_ground"] == 0.0
    assert m["min_clearance"] == 1.5 and m["path_deviation_m"] == 0.0
    assert m["allocator_violations"] == 0
    json.dumps(m)


# -- with the env and control rooms ------------------------------------------------------


@pytest.fixture(scope="module")
def small_policy():
    pytest.importorskip("sasc.envs")
    import tempfile

    from sasc.imitation import TrainConfig, load_demonstrations, train_policy
    from synthetic_demos import write_run

    with tempfile.TemporaryDirectory() as d:
        demos = load_demonstrations(write_run(d, trials=3, steps=60))
    return train_policy(demos, TrainConfig(epochs=5, seed=0), progress=False).policy


@pytest.mark.parametrize("env_key", ["moving", "passage"])
def test_pi_il_sc_applies_only_allocator_decisions(small_policy, env_key):
    pytest.importorskip("sasc.control")
    from sasc.imitation.evaluate import rollout
    from sasc.imitation.export import to_rust

    rust = to_rust(small_policy)
    ep = rollout(env_key, rust, shared=True, seed=3, max_time_s=4.0)
    tr = ep.traj
    assert len(tr["mode"]) > 0
    # the command in front of the allocator is pi_il's action at the recorded state
    np.testing.assert_array_equal(tr["u_h"], small_policy.act_batch(tr["states"][:-1]))
    assert allocator_violations(tr) == 0


@pytest.mark.parametrize("env_key", ["open", "moving", "passage"])
def test_pi_il_alone_flies_the_real_env(small_policy, env_key):
    from sasc.imitation.evaluate import rollout
    from sasc.imitation.export import to_rust

    ep = rollout(env_key, to_rust(small_policy), shared=False, seed=3, max_time_s=2.0)
    tr = ep.traj
    assert len(tr["u"]) > 0 and np.all(np.isfinite(tr["states"]))
    # without shared control pi_il's command is applied as is, and it is pi_il's action
    np.testing.assert_array_equal(tr["u"], np.clip(tr["u_h"], -1, 1))
    np.testing.assert_array_equal(tr["u_h"], small_policy.act_batch(tr["states"][:-1]))
    assert ep.outcome in ("success", "crash_ground", "crash_obstacle", "out_of_bounds", "timeout")


def test_cli_train_writes_policy_files(tmp_path):
    from sasc.cli import main
    from sasc.imitation import ILPolicy
    from sasc.imitation.export import load_mlp
    from synthetic_demos import write_run

    run = write_run(tmp_path / "run", trials=3, steps=50)
    assert main(["il", "train", str(run), "--epochs", "3", "--seed", "1", "--quiet"]) == 0
    # one policy per environment by default: the run only has "open" demonstrations
    assert (run / "il" / "policy-open.mlp.json").exists()
    assert not (run / "il" / "policy-moving.json").exists()
    args = ["il", "train", str(run), "--pooled", "--epochs", "3", "--seed", "1", "--quiet"]
    assert main(args) == 0
    stem = run / "il" / "policy-all"
    pol = ILPolicy.load(stem)
    rust = load_mlp(stem.with_suffix(".mlp.json"))
    x = np.random.default_rng(0).normal(size=(20, 6))
    np.testing.assert_allclose(rust.logits(x), pol.logits(x), atol=1e-5)
    assert pol.metadata["config"]["seed"] == 1
    assert main(["il", "train", str(run), "--env", "passage", "--quiet"]) == 2  # empty set


def test_evaluate_run_writes_summary_and_figures(small_policy, tmp_path):
    pytest.importorskip("sasc.control")
    from sasc.imitation.evaluate import evaluate_run
    from sasc.imitation.export import export_mlp
    from synthetic_demos import write_run

    run = write_run(tmp_path / "run", trials=2, steps=40)
    small_policy.save(run / "il" / "policy-open")
    export_mlp(small_policy, run / "il" / "policy-open.mlp.json")
    path = evaluate_run(run, episodes=1, progress=False, max_time_s=2.0)
    summary = json.loads(path.read_text())
    m = summary["per_env"]["open"]
    assert set(m) == {"pi_il", "pi_il_sc"} and m["pi_il_sc"]["allocator_violations"] == 0
    assert m["pi_il"]["n"] == 1 and np.isfinite(m["pi_il"]["path_deviation_m"])
    assert (run / "il" / "open.png").stat().st_size > 0


def test_pi_il_rollouts_fly_the_runs_world_on_both_backends():
    # A run's --option env_kwargs='{"config": ...}' is the world pi_il is evaluated in,
    # on the core as on the Gymnasium env.
    from sasc.imitation.evaluate import rollout

    class Hover:
        def act(self, state):
            return np.array([0.6, 0.0])

    still = {"env_kwargs": {"config": {"physics": {"initial_random": 0.0, "dispersion": False}}}}
    for backend in ("core", "gym"):
        kw = {"shared": False, "seed": 6, "max_time_s": 2.0, "backend": backend}
        x = rollout("open", Hover(), options=still, **kw).traj["states"][:, 0]
        assert np.all(x == x[0]), backend
        pushed = rollout("open", Hover(), **kw).traj["states"][:, 0]
        assert np.ptp(pushed) > 1e-3, backend


# -- bad input is refused before any rollout ---------------------------------------------


def test_time_limit_takes_an_explicit_zero_as_a_limit_to_refuse():
    from sasc.errors import InvalidArgumentError
    from sasc.imitation.evaluate import rollout, time_limit
    from sasc.operators.trial import DEFAULT_MAX_TIME_S

    assert time_limit(None) == DEFAULT_MAX_TIME_S
    assert time_limit(None, {"max_time_s": 5}) == 5.0
    assert time_limit(2.5, {"max_time_s": 5}) == 2.5
    # `max_time_s or ...` used to fly 0 s as the run's limit (or 60 s)
    for bad in (0, 0.0, -1.0, math.inf, math.nan, True, "5"):
        with pytest.raises(InvalidArgumentError, match="max_time_s: expected finite seconds"):
            time_limit(bad, {"max_time_s": 5})
    with pytest.raises(InvalidArgumentError, match="max_time_s"):
        rollout("open", None, shared=False, seed=0, max_time_s=0.0)


def test_evaluate_run_refuses_an_asked_env_it_cannot_evaluate(tmp_path):
    # --env used to skip an env without a policy or demonstrations silently.
    from sasc.errors import InvalidArgumentError
    from sasc.imitation.evaluate import evaluate_run
    from synthetic_demos import write_run

    run = write_run(tmp_path / "run", trials=2, steps=20)  # "open" demonstrations only
    with pytest.raises(InvalidArgumentError, match="'open' has no trained policy"):
        evaluate_run(run, envs=["open"], progress=False)
    (run / "il").mkdir(exist_ok=True)
    (run / "il" / "policy-open.mlp.json").write_text("not read: refused first")
    with pytest.raises(InvalidArgumentError, match="'moving' has no trained policy"):
        evaluate_run(run, envs=["open", "moving"], progress=False)
    with pytest.raises(InvalidArgumentError, match=r"'open' has no trained policy \(il/policy-all"):
        evaluate_run(run, envs=["open"], pooled=True, progress=False)
    (run / "il" / "policy-all.mlp.json").write_text("not read: refused first")
    with pytest.raises(InvalidArgumentError, match="'moving' has no successful demonstrations"):
        evaluate_run(run, envs=["open", "moving"], progress=False)
    with pytest.raises(InvalidArgumentError, match="envs: expected keys of"):
        evaluate_run(run, envs=["moon"], progress=False)
    with pytest.raises(InvalidArgumentError, match="max_time_s: expected finite seconds"):
        evaluate_run(run, max_time_s=0.0, progress=False)
