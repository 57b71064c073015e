"""``ControllerOptions`` is the core's option list (``SafetyController.options()``), typed:
same names in the same order, value types the binding accepts, docs/control.md's table
generated from it; a misspelt option fails at construction and at type-check."""

from __future__ import annotations

import re
import types
import typing
from collections.abc import Sequence
from pathlib import Path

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
from sasc.control.options import Nominal, OnDisagree, OnUnsafe, Preset, markdown_table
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


def test_keys_are_exactly_the_cores_option_names_in_order():
    # Fails when an option is added to (or renamed in) a core config struct and not here.
    core = list(SafetyController.options())
    assert list(ControllerOptions.__annotations__) == core
    assert not ControllerOptions.__required_keys__
    assert set(ControllerOptions.__optional_keys__) == _accepted_names() == set(core)
    assert list(SafetyController(MODEL).config) == core


def _accepts(hint: object, value: object) -> bool:
    """Whether `value` is of the TypedDict value type `hint` (the types it uses)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_accepts(a, value) for a in args)
    if origin is typing.Literal:
        return value in args
    if origin is Sequence:
        return isinstance(value, list) and all(_accepts(args[0], v) for v in value)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is type(None):
        return value is None
    return isinstance(value, hint)  # type: ignore[arg-type]


@pytest.mark.parametrize("preset", SafetyController.presets())
def test_value_types_hold_the_cores_values_and_none_where_the_core_takes_it(preset):
    hints = typing.get_type_hints(ControllerOptions)
    for name, value in SafetyController.options(preset).items():
        assert _accepts(hints[name], value), (name, hints[name], value)
        try:
            SafetyController(MODEL, **{name: None})
            takes_none = True
        except InvalidArgumentError as e:
            assert f"`{name}`" in str(e)
            takes_none = False
        assert _accepts(hints[name], None) == takes_none, name


def test_docs_option_table_is_the_cores():
    doc = (Path(__file__).parents[1] / "docs" / "control.md").read_text()
    table = markdown_table()
    assert table in doc, "docs/control.md's option table is stale; paste:\n" + table
    for name, value in SafetyController.options().items():
        assert f"| {name} | {value!r} |" in doc, name


def test_literal_values_are_the_ones_the_binding_accepts():
    assert list(typing.get_args(Preset)) == SafetyController.presets()
    for name, values in (
        ("nominal", Nominal),
        ("on_disagree", OnDisagree),
        ("on_unsafe", OnUnsafe),
    ):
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
