"""The examples run (tiny budgets here; full budgets in docs/ecosystem.md)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).parents[1] / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_sb3_ppo_trains_alone_and_under_shared_control():
    pytest.importorskip("stable_baselines3", reason="stable-baselines3 is not installed")
    result = _load("sb3_ppo").main(["--timesteps", "64", "--num-envs", "4"])
    assert set(result) == {"alone", "shared"}


def test_own_world_shared_control_keeps_a_blind_operator_alive():
    result = _load("own_world").main(["--episodes", "1"])
    assert result["alone"][0].startswith("crash") or result["alone"][0] == "out_of_bounds"
    assert not result["shared"][0].startswith("crash")


def test_minari_bc_writes_loads_and_trains(tmp_path):
    pytest.importorskip("minari")
    pytest.importorskip("torch")
    args = ["--out", str(tmp_path), "--participants", "2", "--trials", "1"]
    args += ["--max-time", "8", "--epochs", "2", "--episodes", "1"]
    result = _load("minari_bc").main(args)
    assert result["episodes"] == 2 and result["pairs"] > 0
