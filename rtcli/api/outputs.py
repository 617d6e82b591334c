"""Writing results: `write` (any result to its MCAP file) and the output contract the
command line keeps (`rtcli.io.atomic`: an output is checked before the work, written
whole or not at all, never over a file without `force` nor over anything but a regular
file with it, and no two outputs of one command are the same file)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from rtcli.io.atomic import check_distinct, check_target, commit_begun, forget_commits

if TYPE_CHECKING:
    from rtcli.api.results import Result

__all__ = ["check_distinct", "check_target", "commit_begun", "forget_commits", "write"]


def write(result: Result, path: str | Path, *, force: bool = False) -> Path:
    """Write a result (`NominalPath`, `TeachSession`, `Voltages` or `Run`) as the MCAP file
    the command line writes for it; an existing file is refused unless `force`.

    Example: ``rtcli.write(rtcli.replay(load=50, adaptive=True), "run.mcap")``
    """
    return result.to_mcap(path, force=force)
