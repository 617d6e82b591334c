"""`rtcli inspect FILE.mcap`: topics, types, counts, time span, metadata and attachments."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from rtcli.cli.errors import user_errors

if TYPE_CHECKING:
    from rich.console import Console

    from rtcli.io.mcap_file import McapContents


def _seconds(t_ns: int | None) -> str:
    return "-" if t_ns is None else f"{t_ns / 1e9:.3f}"


def show(contents: McapContents, console: Console) -> None:
    """Print the tables for one file."""
    from rich.markup import escape
    from rich.table import Table

    title = f"{contents.path}  (MCAP profile '{contents.profile}', written by {contents.library})"
    topics = Table(title=escape(title))
    for column in ("topic", "type", "messages", "first (s)", "last (s)"):
        topics.add_column(
            column, justify="right" if column[0] in "mfl" else "left", overflow="fold"
        )
    for info in contents.topics:
        topics.add_row(
            escape(info.topic),
            escape(info.type_name),
            str(info.count),
            _seconds(info.start_ns),
            _seconds(info.end_ns),
        )
    console.print(topics)
    start, end = contents.start_ns, contents.end_ns
    if start is None or end is None:
        console.print("time span: no messages")
    else:
        span = (end - start) / 1e9
        console.print(f"time span: {_seconds(start)} s .. {_seconds(end)} s ({span:.3f} s)")
    if contents.metadata:
        console.print("metadata (empty values left out):")
        for name, pairs in contents.metadata.items():  # one key a line: no record wraps
            console.print(f"  {name}:", markup=False, highlight=False)
            for key, value in pairs.items():
                if value:
                    console.print(f"    {key}={value}", markup=False, highlight=False)
    if contents.attachments:
        attachments = Table(title="attachments")
        for column in ("name", "media type", "size (B)"):
            attachments.add_column(
                column, justify="right" if column[0] == "s" else "left", overflow="fold"
            )
        for attachment in contents.attachments.values():
            attachments.add_row(
                escape(attachment.name), escape(attachment.media_type), str(len(attachment.data))
            )
        console.print(attachments)


def inspect(
    file: Annotated[
        Path, typer.Argument(metavar="FILE.mcap", help="An MCAP file written by rtcli.")
    ],
) -> None:
    """Show an MCAP file's topics, types, message counts, time span, metadata and attachments.

    The whole file is read and every CRC checked: a damaged or foreign file exits 1.

    Example: rtcli inspect run.mcap
    """
    from rich.console import Console

    from rtcli.io.mcap_file import read_mcap

    with user_errors():
        contents = read_mcap(file)
    console = Console()
    if not console.is_terminal:  # piped: keep names whole rather than fit 80 columns
        console = Console(width=160)
    show(contents, console)
