"""The shipped type stub `sasc/_sasc.pyi` names exactly what the compiled module has."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import sasc._sasc as ext

STUB = Path(ext.__file__).with_name("_sasc.pyi")
if not STUB.exists():  # an installed wheel keeps the stub beside the package sources
    STUB = Path(__file__).parents[1] / "python" / "sasc" / "_sasc.pyi"


def _stub_api() -> dict[str, set[str] | None]:
    tree = ast.parse(STUB.read_text())
    api: dict[str, set[str] | None] = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            api[node.name] = None
        elif isinstance(node, ast.ClassDef):
            api[node.name] = {
                n.name
                for n in node.body
                if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")
            }
    return api


def _runtime_api() -> dict[str, set[str] | None]:
    api: dict[str, set[str] | None] = {}
    for name, obj in vars(ext).items():
        if name.startswith("_"):
            continue
        if inspect.isclass(obj):
            api[name] = {m for m in vars(obj) if not m.startswith("_")}
        elif callable(obj):
            api[name] = None
    return api


def test_stub_and_extension_agree():
    stub, runtime = _stub_api(), _runtime_api()
    assert set(stub) == set(runtime), (
        f"only in stub: {sorted(set(stub) - set(runtime))}; "
        f"only in extension: {sorted(set(runtime) - set(stub))}"
    )
    for name, methods in runtime.items():
        if methods is not None:
            assert stub[name] == methods, (
                f"{name}: stub {sorted(stub[name] or [])} != {sorted(methods)}"
            )
