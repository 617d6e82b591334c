"""A sweep's result: its table and what made it, written as MCAP or as a table for pandas
and polars, read back from a sweep file."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rtcli.api import arguments
from rtcli.api.display import figure
from rtcli.api.results import McapResult
from rtcli.core.errors import InvalidInputError
from rtcli.core.study.sweep import AXES, COLUMN_NAMES, SweepTable
from rtcli.io.atomic import check_target, write_atomically
from rtcli.io.mcap import McapContents, McapOutput, read_mcap
from rtcli.io.profile_yaml import LoadedProfile
from rtcli.io.robot_files import Provenance, read_provenance, write_provenance
from rtcli.io.sweep_file import (
    SWEEP_ATTACHMENT,
    read_table,
    table_bytes,
    table_format,
    write_table,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["Sweep", "read_sweep", "sweep_of", "table_format"]


@dataclass(frozen=True, eq=False, repr=False)
class Sweep(McapResult):
    """A sweep's table (`table`: one row per run, `rtcli.core.study.sweep.COLUMNS`), what made
    it (the spec's text and description, the profile, the digests of its paths) and the
    command that did (`command`, `options`). `to_mcap`, `to_table` write it; `worst`,
    `best` find runs; `plot` draws the heat map of RMS over load × model error."""

    table: SweepTable
    profile: LoadedProfile
    spec_text: str
    description: str
    path_digests: Mapping[str, str]
    command: str = "rtcli.sweep"
    options: Mapping[str, str] = field(default_factory=dict)

    def headline(self) -> str:
        counts = self.counts
        worst = {axis: self.worst(axis) for axis in ("turntable", "arm")}
        figures = ", ".join(
            f"worst {axis} {figure(row[f'rms_{axis}'], UNITS[axis])}"
            for axis, row in worst.items() if row is not None
        )  # fmt: skip
        return (
            f"{len(self.table.rows)} runs, {counts['diverged']} diverged, "
            f"{counts['failed']} failed" + (f", {figures}" if figures else "")
        )

    def summary(self) -> str:
        lines = [repr(self)]
        if self.description:
            lines.append(f"description: {self.description}")
        for axis in AXES:
            row = self.worst(axis)
            if row is not None:
                lines.append(f"worst {axis}: {figure(row[f'rms_{axis}'], UNITS[axis])} "
                             f"(run {row['index']}: {_settings_text(row)})")  # fmt: skip
        return "\n".join(lines)

    @property
    def rows(self) -> tuple[dict[str, Any], ...]:
        """Every run as {column: value}."""
        return tuple(self.table.records())

    def worst(self, axis: str = "turntable") -> dict[str, Any] | None:
        """The run of largest RMS error on `axis` among those that replayed (None if
        none did; `counts` tells how many diverged or failed)."""
        row = self.table.extreme(_axis(axis), worst=True)
        return None if row is None else dict(zip(COLUMN_NAMES, row, strict=True))

    def best(self, axis: str = "turntable") -> dict[str, Any] | None:
        """The run of smallest RMS error on `axis`."""
        row = self.table.extreme(_axis(axis), worst=False)
        return None if row is None else dict(zip(COLUMN_NAMES, row, strict=True))

    @property
    def counts(self) -> dict[str, int]:
        """Runs per outcome: ok, diverged, failed."""
        return self.table.counts()

    def compose(self, out: McapOutput, command: str | None, options: Mapping[str, str] | None
                ) -> None:  # fmt: skip
        """The sweep file's content into `out`."""
        provenance = Provenance(
            "sweep", command or self.command, self.options if options is None else options,
            None, self.profile,
        )  # fmt: skip
        write_provenance(out, provenance)
        out.add_attachment(SWEEP_ATTACHMENT, "application/yaml", self.spec_text.encode())
        counts = self.counts
        out.add_metadata(
            "sweep",
            {"description": self.description, "runs": str(len(self.table.rows)),
             **{k: str(v) for k, v in counts.items()},
             "paths": json.dumps(dict(self.path_digests), sort_keys=True)},
        )  # fmt: skip
        write_table(out, self.table)

    def to_table(self, path: str | PathLike[str], *, force: bool = False) -> Path:
        """Write the table as .csv or .parquet (by `path`'s suffix), for pandas or polars."""
        target = arguments.path("path", path)
        force = arguments.flag("force", force)
        fmt = table_format(target)
        check_target(target, force)
        write_atomically(target, table_bytes(self.table, fmt), force)
        return target

    def plot(self, axis: str | None = None) -> Figure:
        """The heat map of RMS error over load × model error (the worst run of each cell),
        of the turntable and the arm, or of `axis`."""
        from rtcli.api.figures import sweep_figure

        return sweep_figure(self.table, arguments.optional(arguments.choice_of(AXES), "axis", axis),
                            self.description)  # fmt: skip


UNITS = {"turntable": "rad", "arm": "m", "rotation_motor": "rad"}
SHOWN_SETTINGS = ("load", "model_error", "plant", "adaptive", "seed", "generations")
"""Settings a summary names a run by."""


def _settings_text(row: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} {row[k]:g}" if isinstance(row[k], float) else f"{k} {row[k]}"
                     for k in SHOWN_SETTINGS if k in row)  # fmt: skip


def _axis(axis: str) -> str:
    return arguments.choice("axis", axis, AXES)


def read_sweep(file: str | PathLike[str]) -> Sweep:
    """A sweep file, its table validated (see `rtcli.io.sweep_file.read_table`).

    Example: ``rtcli.read_sweep("sweep.mcap").counts`` → {'ok': 154, 'diverged': 0, …}
    """
    return sweep_of(read_mcap(arguments.path("file", file)))


def sweep_of(contents: McapContents) -> Sweep:
    """`read_sweep` of a file already read."""
    info = read_provenance(contents)
    if info.kind != "sweep":
        raise InvalidInputError(
            f"{contents.path}: a {info.kind} file, not a sweep", hint="make one with `rtcli sweep`"
        )
    table = read_table(contents)
    record = contents.metadata.get("sweep", {})
    try:
        digests = json.loads(record.get("paths", "{}"))
    except json.JSONDecodeError:
        digests = {}
    from rtcli.api.inputs import profile_for_file

    profile = profile_for_file(contents, None, strict=False)
    attachment = contents.attachments.get(SWEEP_ATTACHMENT)
    spec_text = attachment.data.decode("utf-8", "replace") if attachment is not None else ""
    return Sweep(
        table, profile, spec_text, record.get("description", ""),
        {str(k): str(v) for k, v in digests.items()} if isinstance(digests, dict) else {},
        info.command, dict(info.options),
    )  # fmt: skip
