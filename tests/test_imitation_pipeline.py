"""The imitation pipeline of a study run: ``sasc study run --with-il`` end to end,
per-environment training without stale policies, held-out start seeds, the fast
path-deviation index, and a CLI that does not import torch to parse arguments."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from sasc.imitation.evaluate import start_seeds
from sasc.imitation.scores import PathIndex, path_deviation


def _exact_deviation(path, demos):
    """Brute-force point-to-segment distances (the definition)."""
    best = np.inf
    for d in demos:
        a, b = d[:-1], d[1:]
        ab = b - a
        t = np.clip(np.einsum("mnk,nk->mn", path[:, None] - a[None], ab) / np.sum(ab * ab, 1), 0, 1)
        closest = a[None] + t[..., None] * ab[None]
        best = min(best, np.mean(np.min(np.linalg.norm(path[:, None] - closest, axis=2), 1)))
    return best


def test_path_index_is_within_half_a_spacing_of_the_exact_distance():
    rng = np.random.default_rng(4)
    demos = [np.cumsum(rng.normal(size=(60, 2)), axis=0) for _ in range(5)]
    path = np.cumsum(rng.normal(size=(80, 2)), axis=0)
    exact = _exact_deviation(path, demos)
    for spacing in (0.05, 0.2):
        got = PathIndex(demos, spacing=spacing).deviation(path)
        assert exact - 1e-12 <= got <= exact + spacing / 2
    assert path_deviation(path, demos) == pytest.approx(exact, abs=0.025)
    with pytest.raises(ValueError, match=r"demos\[0\]"):
        PathIndex([np.zeros((3, 3))])


def test_fresh_start_seeds_are_seeded_and_avoid_the_runs_seeds():
    a = start_seeds(None, 5, seed=1)
    assert a == start_seeds(None, 5, seed=1) and len(set(a)) == 5
    assert start_seeds(None, 5, seed=1, exclude={a[0], a[2]})[:3] == [a[1], a[3], a[4]]
    with pytest.raises(ValueError, match="starts"):
        start_seeds(None, 2, 0, source="sometimes")


def test_demonstration_starts_cycle_the_demonstrations_seeds(tmp_path):
    from sasc.imitation import load_demonstrations
    from synthetic_demos import write_run

    demos = load_demonstrations(write_run(tmp_path / "run", trials=2, steps=30))
    seeds = [t.seed for t in demos.trajectories]
    got = start_seeds(demos, len(seeds) + 1, 0, source="demonstrations")
    assert got == [*seeds, seeds[0]]


def test_per_env_training_removes_a_stale_policy(tmp_path):
    from sasc.imitation.pipeline import policy_stem, train_run
    from sasc.imitation.train import TrainConfig
    from synthetic_demos import write_run

    run = write_run(tmp_path / "run", trials=2, steps=40)
    stale = policy_stem(run, "moving").with_suffix(".mlp.json")
    stale.parent.mkdir(exist_ok=True)
    stale.write_text("{}")
    done = train_run(run, config=TrainConfig(epochs=2), progress=False, log=None)
    assert [p.env for p in done] == ["open"] and done[0].n_demonstrations > 0
    assert not stale.exists()
    with pytest.raises(ValueError, match="no successful"):
        train_run(run, envs=["passage"], progress=False, log=None)


def test_cli_parser_does_not_import_torch():
    code = "import sys, sasc.cli; sasc.cli.build_parser(); print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_study_run_with_il_writes_the_report_with_the_imitation_section(tmp_path):
    """The README's main job on a tiny protocol: study, IL train + eval, report."""
    pytest.importorskip("sasc.control")
    from sasc.cli import main

    run = tmp_path / "run"
    args = ["study", "run", "--out", str(run), "--participants", "2", "--trials", "1",
            "--workers", "1", "--no-progress", "--with-il", "--il-epochs", "3",
            "--il-episodes", "1"]  # fmt: skip
    assert main(args) == 0
    summary = json.loads((run / "il" / "summary.json").read_text())
    assert summary["per_env"], "no environment was evaluated"
    report = (run / "report" / "report.md").read_text()
    assert "## Imitation learning" in report
    for env, pols in summary["per_env"].items():
        assert set(pols) == {"pi_il", "pi_il_sc"}
        assert pols["pi_il_sc"]["allocator_violations"] == 0
        assert (run / "il" / f"{env}.png").stat().st_size > 0
        assert f"](../il/{env}.png)" in report
        # the policy evaluated in an env was trained on that env's demonstrations only
        assert summary["policies"][env]["envs"] == [env]


def test_sweep_with_il_aggregates_imitation_over_seeds_and_resumes(tmp_path):
    """``sasc study sweep --with-il``: pi_il per seed, evaluated on starts from that seed."""
    pytest.importorskip("sasc.control")
    import numpy as np
    from sasc.cli import main

    out = tmp_path / "sw"
    args = ["study", "sweep", "--seeds", "7", "8", "--out", str(out), "--participants", "2",
            "--trials", "1", "--envs", "open", "--workers", "1", "--no-progress",
            "--with-il", "--il-epochs", "2", "--il-episodes", "2"]  # fmt: skip
    assert main(args) == 0
    per = {}
    for s in (7, 8):
        il = json.loads((out / f"seed_{s}" / "il" / "summary.json").read_text())
        assert il["settings"]["seed"] == s and il["settings"]["episodes"] == 2
        per[s] = il["per_env"]["open"]
    sweep = json.loads((out / "sweep.json").read_text())
    for pol in ("pi_il", "pi_il_sc"):
        cell = sweep["imitation"]["open"][pol]["success"]
        assert cell["n"] == 2
        assert cell["mean"] == pytest.approx(np.mean([per[s][pol]["success"] for s in per]))
    assert "## Imitation: pi_il vs pi_il-sc" in (out / "sweep.md").read_text()
    stamp = (out / "seed_7" / "il" / "summary.json").stat().st_mtime_ns
    assert main(args) == 0  # resumes: the stored imitation summary is kept
    assert (out / "seed_7" / "il" / "summary.json").stat().st_mtime_ns == stamp
