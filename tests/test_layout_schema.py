"""The layout schema is defined twice, as the core's serde structs
(crates/sasc-core/src/layout.rs, scene.rs) and as the dataclasses of
``sasc.envs.layout``: the two must agree field for field, type for type and default
for default, and every preset must survive the round trip through the dataclasses."""

from __future__ import annotations

import dataclasses
import json
import re
import typing
from pathlib import Path

import pytest
from sasc import _sasc
from sasc.envs import layout as pylayout

CORE = Path(__file__).resolve().parent.parent / "crates" / "sasc-core" / "src"
#: Python dataclass -> Rust struct (Obstacle is a static Circle: no velocity field).
PAIRS = {
    "Layout": "Layout",
    "Spawner": "Spawner",
    "StartRegion": "StartRegion",
    "Obstacle": "Circle",
}
#: Rust field type -> the Python annotation it must have.
RUST_TO_PY = {
    "f64": float,
    "String": str,
    "Side": str,
    "[f64; 2]": tuple[float, float],
    "[f64; 4]": tuple[float, float, float, float],
    "Vec<Circle>": tuple[pylayout.Obstacle, ...],
    "Option<Spawner>": typing.Optional[pylayout.Spawner],  # noqa: UP045 - as get_type_hints
    "StartRegion": pylayout.StartRegion,
}
#: Rust serde defaults, as Python values.
RUST_DEFAULTS = {"default_name": "custom", "": None}


def _rust_structs() -> dict[str, dict[str, tuple[str, str | None]]]:
    """``{struct: {field: (type, serde default or None)}}`` of the serde structs."""
    text = (CORE / "layout.rs").read_text() + (CORE / "scene.rs").read_text()
    out = {}
    for name, body in re.findall(r"pub struct (\w+) \{(.*?)\n\}", text, re.S):
        fields, default = {}, None
        for line in body.splitlines():
            line = line.strip()
            m = re.match(r'#\[serde\(default(?: = "(\w+)")?\)\]', line)
            if m:
                default = m.group(1) or ""
                continue
            m = re.match(r"pub (\w+): (.+),$", line)
            if m:
                fields[m.group(1)] = (m.group(2), default)
                default = None
        out[name] = fields
    return out


@pytest.mark.parametrize("py_name", sorted(PAIRS))
def test_dataclass_fields_match_the_serde_struct(py_name):
    rust = dict(_rust_structs()[PAIRS[py_name]])
    cls = getattr(pylayout, py_name)
    hints = typing.get_type_hints(cls)
    py_fields = {f.name: f for f in dataclasses.fields(cls)}
    if py_name == "Obstacle":
        assert rust.pop("velocity") == ("[f64; 2]", ""), "a static obstacle's velocity is 0"
    assert set(py_fields) == set(rust)
    for name, (rust_type, rust_default) in rust.items():
        assert hints[name] == RUST_TO_PY[rust_type], (py_name, name)
        if rust_default is None:
            continue  # required in JSON (the dataclass may still offer a default)
        f = py_fields[name]
        value = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        expected = RUST_DEFAULTS.get(rust_default, rust_default)
        if rust_default == "" and rust_type.startswith(("[", "Vec")):
            expected = (0.0, 0.0) if rust_type.startswith("[") else ()
        assert value == expected, (py_name, name)


@pytest.mark.parametrize("name", pylayout.PRESETS)
def test_presets_round_trip_field_for_field(name):
    rust = json.loads(_sasc.preset_layout(name))
    assert pylayout.Layout.preset(name).to_dict() == rust
