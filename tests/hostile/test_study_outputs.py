"""`rtcli study paper -o DIR` where DIR cannot be written: each a one-line error before any
replay (no traceback, nothing left behind, bounded memory)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from tests.hostile.checks import refused_in_child

CASES: list[tuple[str, Callable[[Path], object], str]] = [
    ("st", lambda d: (d / "st").symlink_to(d / "gone"), "st: is a symbolic link to"),
    ("st", lambda d: (d / "st").write_text("in the way"), "st: exists and is not a folder"),
    ("f/st", lambda d: (d / "f").write_text(""), "f/st: cannot make the folder:"),
    ("st", lambda d: ((d / "st").mkdir(), (d / "st" / "runs").write_text("")),
     "st/runs: exists and is not a folder"),
    ("st", lambda d: ((d / "st").mkdir(), (d / "st" / "runs").symlink_to(d / "gone")),
     "st/runs: is a symbolic link to"),
    ("", lambda d: None, "-o '': an empty name names no folder"),
    ("st", lambda d: ((d / "st").mkdir(), (d / "st" / "claims.md").mkdir()),
     "st/claims.md: is a folder, not a file"),
]  # fmt: skip


@pytest.mark.parametrize(("output", "setup", "needle"), CASES)
def test_a_study_folder_that_cannot_be_written_is_refused_at_once(
    tmp_path: Path, output: str, setup: Callable[[Path], object], needle: str
) -> None:
    folder = tmp_path / "work"
    folder.mkdir()
    setup(folder)
    text = refused_in_child(["study", "paper", "-o", output], folder, 1, needle)
    assert "measuring" not in text
