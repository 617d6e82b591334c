"""Every run-time dependency serves rtcli: each name in `[project.dependencies]` is imported
by some module of the package (a library only the tests use belongs to the test extra)."""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IMPORT_NAMES = {"pyyaml": "yaml"}
"""Distributions whose import name is not their own."""


def _imported_roots() -> set[str]:
    roots: set[str] = set()
    for path in (ROOT / "rtcli").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                roots.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                roots.add(node.module.split(".")[0])
    return roots


def test_every_declared_dependency_is_imported_by_rtcli() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    names = [re.split(r"[<>=!~\[; ]", d, maxsplit=1)[0].lower() for d in project["dependencies"]]
    imported = _imported_roots()
    unused = [n for n in names if IMPORT_NAMES.get(n, n.replace("-", "_")) not in imported]
    assert not unused, f"declared but never imported by rtcli: {unused}"
