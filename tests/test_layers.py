"""The package's layering: core below io below api below cli, the command line only parsing
and printing, and no module importing itself back."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "rtcli"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Every rtcli module → the rtcli modules it imports anywhere (lazy and TYPE_CHECKING
    imports included: a cycle hidden behind either is still a cycle of the design)."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            found |= {t for t in targets if t in modules and t != name}
        graph[name] = found - {"rtcli"}
    return graph


LAYERS = ("rtcli.core", "rtcli.io", "rtcli.api", "rtcli.cli")
"""Lowest first: a module imports from its own layer and those below it."""


def _layer(module: str) -> int:
    return next((i for i, prefix in enumerate(LAYERS) if module.startswith(prefix)), -1)


def test_each_layer_imports_only_the_layers_below_it() -> None:
    for name, imports in import_graph().items():
        if _layer(name) < 0:
            continue  # the package's own namespace re-exports the API
        above = sorted(i for i in imports if _layer(i) > _layer(name))
        assert not above, f"{name} imports {above}"


def _runtime_imports(tree: ast.AST) -> set[str]:
    """The modules a module imports when it runs: not those under ``if TYPE_CHECKING:``."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING":
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


CLI_MAY_IMPORT = ("rtcli.cli", "rtcli.api", "rtcli.core.errors")
"""What a command-line module imports at run time: the API, the error types every layer
raises, and itself. core and io it names only for types (under TYPE_CHECKING): the
workflow lives in the API, not in the commands."""


def test_the_command_line_holds_no_workflow() -> None:
    for path in sorted((PACKAGE / "cli").glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        rtcli_imports = {m for m in _runtime_imports(tree) if m.startswith("rtcli.")}
        outside = sorted(m for m in rtcli_imports if not m.startswith(CLI_MAY_IMPORT))
        assert not outside, f"{path.name} imports {outside} at run time"


def test_no_import_cycles() -> None:
    graph = import_graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(name: str, path: list[str]) -> None:
        state[name] = 1
        for nxt in sorted(graph[name]):
            assert state.get(nxt) != 1, " -> ".join([*path, name, nxt])
            if nxt not in state:
                visit(nxt, [*path, name])
        state[name] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [])


SUBJECTS = ("mechanics", "paths", "control", "ros2_control", "teach", "study")
"""core's subjects, lowest first: a subject imports the shared types at core's root and the
subjects before it here, never one after it (no arrow back up, no circle). The shared
types import no subject."""


def _subject(module: str) -> int:
    """-1 for core's root modules (the shared types), else the subject's rank."""
    parts = module.split(".")
    if len(parts) < 4 or parts[:2] != ["rtcli", "core"]:
        return -1
    return SUBJECTS.index(parts[2])


def test_each_subject_of_core_imports_only_the_subjects_below_it() -> None:
    for name, imports in import_graph().items():
        if not name.startswith("rtcli.core"):
            continue
        core_imports = [i for i in imports if i.startswith("rtcli.core.")]
        above = sorted(i for i in core_imports if _subject(i) > _subject(name))
        assert not above, f"{name} imports {above}"


def test_core_is_laid_out_by_subject() -> None:
    core = PACKAGE / "core"
    folders = sorted(p.name for p in core.iterdir() if p.is_dir() and p.name != "__pycache__")
    assert folders == sorted(SUBJECTS)
    assert len(list(core.glob("*.py"))) <= 8
