"""``ControllerOptions`` is the binding's option list, typed: same names, and values the
binding accepts; a misspelt option fails at construction and at type-check."""

from __future__ import annotations

import re
import typing

import gymnasium as gym
import pytest
import sasc.envs  # noqa: F401  (registers the ids)
from sasc.control import (
    ControllerOptions,
    SafetyAutonomy,
    SafetyController,
    SharedControl,
    SharedPolicy,
    default_model,
)
from sasc.control.options import Nominal, OnDisagree, Preset
from sasc.control.vector import SharedControlVector
from sasc.envs import LanderVectorEnv
from sasc.errors import InvalidArgumentError

MODEL = default_model("open")


def _accepted_names() -> set[str]:
    """The names the binding lists when it refuses an unknown option."""
    with pytest.raises(InvalidArgumentError) as err:
        SafetyController(MODEL, **{"not_an_option": 1.0})
    listed = re.search(r"expected one of (.*), got", str(err.value))
    assert listed is not None, str(err.value)
    return set(listed.group(1).split(", "))


def test_keys_are_exactly_the_bindings_option_names():
    keys = set(ControllerOptions.__optional_keys__)
    assert not ControllerOptions.__required_keys__
    assert keys == _accepted_names()
    assert keys == set(SafetyController(MODEL).config)


def test_literal_values_are_the_ones_the_binding_accepts():
    assert list(typing.get_args(Preset)) == SafetyController.presets()
    for name, values in (("nominal", Nominal), ("on_disagree", OnDisagree)):
        for v in typing.get_args(values):
            assert SafetyController(MODEL, **{name: v}).config[name] == v
        with pytest.raises(InvalidArgumentError, match=name):
            SafetyController(MODEL, **{name: "no_such_value"})


def test_a_reported_config_is_a_valid_set_of_options():
    # Every option the binding reports feeds back into it (the TypedDict's value types).
    config = SafetyController(MODEL, preset="paper").config
    assert SafetyController(MODEL, **config).config == config


def test_a_misspelt_option_is_refused_at_construction_naming_it():
    def bad(**kw):
        return {"horizn": 0.5, **kw}

    with pytest.raises(InvalidArgumentError, match="`horizn`: expected one of horizon"):
        SharedControl(gym.make("sasc/LanderOpen-v0"), **bad())
    with pytest.raises(InvalidArgumentError, match="horizn"):
        SharedControl(gym.make("sasc/LanderOpen-v0"), preset="paper", **bad())
    with pytest.raises(InvalidArgumentError, match="horizn"):
        SharedControlVector(LanderVectorEnv(2, layout="open"), **bad())
    for cls in (SafetyAutonomy, SharedPolicy):
        with pytest.raises(InvalidArgumentError, match="horizn"):
            cls(MODEL, **bad())


def test_a_misspelt_option_fails_at_type_check(tmp_path):
    api = pytest.importorskip("mypy.api")
    src = tmp_path / "typo.py"
    src.write_text(
        "import gymnasium as gym\n"
        "from sasc.control import SharedControl\n"
        "SharedControl(gym.make('sasc/LanderOpen-v0'), horizon=0.5, nominal='hover')\n"
        "SharedControl(gym.make('sasc/LanderOpen-v0'), horizn=0.5)\n"
        "SharedControl(gym.make('sasc/LanderOpen-v0'), nominal='hovr')\n"
    )
    out, _, status = api.run(
        [str(src), "--cache-dir", str(tmp_path / "cache"), "--follow-imports", "silent"]
    )
    assert status == 1
    errors = [line for line in out.splitlines() if ": error:" in line]
    assert len(errors) == 2, out
    assert 'typo.py:4: error: Unexpected keyword argument "horizn"' in errors[0]
    assert "typo.py:5:" in errors[1] and "hovr" in errors[1]
