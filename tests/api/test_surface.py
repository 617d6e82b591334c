"""The public surface `rtcli.__all__`: documented, lazily imported, and changed only with
the version (tests/api_surface.json records it; RTCLI_WRITE_API_SURFACE=1 rewrites it)."""

from __future__ import annotations

import ast
import inspect
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import rtcli

SNAPSHOT = Path(__file__).resolve().parents[1] / "api_surface.json"
INIT = Path(rtcli.__file__)


def _member(value: Any) -> str:
    if isinstance(value, property | type(rtcli.Run.statistics)):  # property, cached_property
        return "property"
    if callable(value):
        return f"method{inspect.signature(value)}"
    return "attribute"


def _entry(value: Any) -> dict[str, Any]:
    if inspect.isclass(value):
        members = {  # inherited ones too: a method moved to a base class is still there
            name: _member(inspect.getattr_static(value, name))
            for name in sorted(dir(value))
            if not name.startswith("_") and not issubclass(value, BaseException)
        }
        return {"kind": "class", "signature": str(inspect.signature(value)), "members": members}
    if callable(value):
        return {"kind": "function", "signature": str(inspect.signature(value))}
    return {"kind": "constant", "value": repr(value)}


def surface() -> dict[str, Any]:
    """Every public name: its kind and signature (a class's members too)."""
    return {
        "version": rtcli.__version__,
        "names": {name: _entry(getattr(rtcli, name)) for name in rtcli.__all__},
    }


def test_the_surface_changes_only_with_the_version() -> None:
    current = surface()
    if os.environ.get("RTCLI_WRITE_API_SURFACE") == "1":
        SNAPSHOT.write_text(json.dumps(current, indent=2, ensure_ascii=False) + "\n")
    recorded = json.loads(SNAPSHOT.read_text())
    if recorded["version"] != current["version"]:
        return  # a new version may change the surface; rewrite the snapshot with it
    for name, entry in recorded["names"].items():
        assert name in current["names"], f"rtcli.{name} disappeared in {rtcli.__version__}"
        assert current["names"][name] == entry, f"rtcli.{name} changed in {rtcli.__version__}"
    added = sorted(set(current["names"]) - set(recorded["names"]))
    assert not added, f"new public names {added}: record them (RTCLI_WRITE_API_SURFACE=1)"


def test_every_public_function_is_documented_with_an_example() -> None:
    for name in rtcli.__all__:
        value = getattr(rtcli, name)
        if inspect.isfunction(value):
            doc = inspect.getdoc(value) or ""
            assert "Example:" in doc, f"rtcli.{name} has no example"
            keyword_only = {
                p.name
                for p in inspect.signature(value).parameters.values()
                if p.kind is p.KEYWORD_ONLY
            }
            positional = [
                p.name
                for p in inspect.signature(value).parameters.values()
                if p.kind is not p.KEYWORD_ONLY
            ]
            assert len(positional) <= 2 or not keyword_only, name  # options are keywords
        elif inspect.isclass(value):
            assert inspect.getdoc(value), f"rtcli.{name} has no docstring"


def test_type_checkers_see_every_lazy_name() -> None:
    """The TYPE_CHECKING imports of rtcli/__init__.py, the lazy map and __all__ agree."""
    tree = ast.parse(INIT.read_text(encoding="utf-8"))
    typed: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING":
            for imp in node.body:
                assert isinstance(imp, ast.ImportFrom) and imp.module
                for alias in imp.names:
                    assert alias.asname == alias.name  # an explicit re-export
                    typed[alias.name] = imp.module
    assert typed == rtcli._EXPORTS
    assert sorted(rtcli.__all__) == sorted(typed)


def test_import_rtcli_is_light() -> None:
    """`import rtcli` loads none of the heavy modules until a name is used."""
    code = (
        "import sys, rtcli; heavy = {'numpy', 'scipy', 'numba', 'mcap', 'matplotlib'}; "
        "print(sorted(heavy & set(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
