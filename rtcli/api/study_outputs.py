"""What `rtcli study paper` writes (its runs, figures and claims, by name) and the checks of
its folder before any work: the folder is one, or can be made; nothing in it is in the way.

Light to import (no numpy, no matplotlib): the command checks its folder in a moment.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rtcli.api import arguments
from rtcli.core.errors import ArgumentError, InvalidInputError, Option
from rtcli.io.atomic import check_target

__all__ = [
    "FIGURES",
    "FIGURE_RUNS",
    "RUN_NAMES",
    "check_study_targets",
    "study_folder",
    "study_targets",
]

RUN_NAMES = (
    "fixed-0kg", "fixed-0kg-pd-alone", "fixed-50kg", "adaptive-0kg", "adaptive-50kg",
    "four-waves-fixed", "four-waves-adaptive",
)  # fmt: skip
"""The runs the study writes (runs/NAME.mcap)."""
FIGURES: tuple[tuple[str, str, str], ...] = (
    ("fig6", "path", "the desired trajectory (Fig. 6 path)"),
    ("fig7", "log", "fixed gains with and without the feedforward, 0 kg (|e|, log scale)"),
    ("fig8", "errors", "fixed gains, 0 and 50 kg (the y-scale of fig10)"),
    ("fig9", "errors", "adaptive against fixed gains, 0 kg"),
    ("fig10", "errors", "adaptive at 0 and 50 kg beside fixed gains at 50 kg (claim 2; the "
     "y-scale of fig8)"),
    ("fig11", "errors", "four-wave path, model 30 % low, 20 kg, extended plant"),
    ("parameters", "parameters", "the adaptation: every control parameter over the adaptive "
     "50 kg run of fig10"),
)  # fmt: skip
"""The figures the study draws: file stem, what, caption."""

FIGURE_RUNS: Mapping[str, tuple[str, ...]] = {
    "fig6": ("fixed-0kg",),
    "fig7": ("fixed-0kg", "fixed-0kg-pd-alone"),
    "fig8": ("fixed-0kg", "fixed-50kg"),
    "fig9": ("fixed-0kg", "adaptive-0kg"),
    "fig10": ("adaptive-0kg", "adaptive-50kg", "fixed-50kg"),
    "fig11": ("four-waves-fixed", "four-waves-adaptive"),
    "parameters": ("adaptive-50kg",),
}
"""The runs (by name) each figure draws."""


def study_folder(folder: Any) -> Path:
    """The study's folder argument: a non-empty path (an empty one would be the current
    folder by accident)."""
    if isinstance(folder, str) and not folder.strip():
        raise ArgumentError("folder", folder, "an empty name names no folder",
                            hint=("give the folder to write into, e.g. ",
                                  Option("folder", "study")))  # fmt: skip
    return arguments.path("folder", folder)


def check_study_targets(
    root: Path, runs: Mapping[str, Any] | Sequence[str] = RUN_NAMES, force: bool = False
) -> None:
    """Refuse a study folder that cannot be written, before any work: a link that leads
    nowhere, a file in the way (of the folder, of runs/, of a folder above it), a folder
    above it that cannot be written; and any file `write_study` would write that exists
    (unless `force`)."""
    try:
        _check_folder(root)
        runs_folder = root / "runs"
        if runs_folder.is_symlink() and not runs_folder.exists():
            to = os.readlink(runs_folder)
            raise InvalidInputError(
                f"{runs_folder}: is a symbolic link to {to}, which does not exist"
            )
        if runs_folder.exists() and not runs_folder.is_dir():
            raise InvalidInputError(f"{runs_folder}: exists and is not a folder; the study "
                                    "writes its runs into it")  # fmt: skip
        for target in study_targets(root, runs):
            if target.parent.is_dir():
                check_target(target, force)
    except OSError as error:
        raise InvalidInputError(f"{root}: cannot write: {error.strerror or error}") from None


def _refuse_dangling(folder: Path) -> None:
    """A symbolic link that leads nowhere is no folder to write into."""
    if folder.is_symlink() and not folder.exists():
        raise InvalidInputError(
            f"{folder}: is a symbolic link to {os.readlink(folder)}, which does not exist",
            hint="remove the link, or give the folder it should lead to",
        )


def _check_folder(root: Path) -> None:
    """The study's folder is one, or can be made."""
    _refuse_dangling(root)
    if root.exists():
        if not root.is_dir():
            raise InvalidInputError(f"{root}: exists and is not a folder")
        return
    above = root.absolute().parent
    while not above.exists() and not above.is_symlink():
        above = above.parent
    if not above.is_dir():
        raise InvalidInputError(f"{root}: cannot make the folder: {above} is not a folder")
    if not os.access(above, os.W_OK | os.X_OK):
        raise InvalidInputError(f"{root}: cannot make the folder: {above} is not writable")


def study_targets(root: Path, runs: Mapping[str, Any] | Sequence[str]) -> list[Path]:
    """Every file `write_study` writes into `root`."""
    names = list(runs)
    return (
        [root / "runs" / f"{name}.mcap" for name in names]
        + [root / f"{stem}.png" for stem, _, _ in FIGURES]
        + [root / "claims.json", root / "claims.md"]
    )
