"""`rtcli inspect FILE.mcap`: what any MCAP file holds — its layout, topics with their types,
encodings, counts and time spans, the first message of each topic decoded where rtcli can,
metadata and attachments."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from rtcli.cli.errors import user_errors

if TYPE_CHECKING:
    from rich.console import Console

    from rtcli.api.inspection import Inspection

_ITEMS = 6
"""Items of a list shown in a sample before the rest is counted."""


def _seconds(t_ns: int | None) -> str:
    return "-" if t_ns is None else f"{t_ns / 1e9:.3f}"


def _size(count: int) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if count >= scale:
            return f"{count / scale:.1f} {unit}"
    return f"{count} B"


def render_value(value: Any, width: int) -> str:
    """A decoded message as one line of at most `width` characters: nested fields in braces,
    long lists cut with their length, a sequence of messages as `N × {first}`."""
    text = _render(value, width + 1)
    return text if len(text) <= width else text[: width - 1] + "…"


def _render(value: Any, budget: int) -> str:
    import numpy as np

    from rtcli.api.inspection import Columns

    if budget <= 0:
        return ""
    if isinstance(value, Columns):
        first = {name: _row(column) for name, column in value.fields.items()}
        return f"{value.length} × " + _render(first, budget - 8)
    if isinstance(value, dict):
        parts, used = [], 2
        for key, item in value.items():
            if used > budget:
                parts.append("…")
                break
            part = f"{key}: {_render(item, budget - used)}"
            parts.append(part)
            used += len(part) + 2
        return "{" + ", ".join(parts) + "}"
    if isinstance(value, np.ndarray | list | tuple):
        items = list(value[:_ITEMS])
        shown = ", ".join(_render(item, budget // max(len(items), 1)) for item in items)
        more = f", … ({len(value)} items)" if len(value) > _ITEMS else ""
        return f"[{shown}{more}]"
    if isinstance(value, str):
        return repr(value if len(value) <= budget else value[:budget] + "…")
    if isinstance(value, float | np.floating):
        return f"{float(value):.6g}"
    if isinstance(value, np.generic):
        return str(value.item())
    return str(value)


def _row(column: Any) -> Any:
    """The first element of a column of `Columns`."""
    from rtcli.api.inspection import Columns

    if isinstance(column, Columns):
        return {name: _row(inner) for name, inner in column.fields.items()}
    return column[0]


def show(inspection: Inspection, console: Console) -> None:
    """Print what one file holds."""
    from rich.markup import escape
    from rich.table import Table

    contents = inspection.contents
    width = console.width
    layout = contents.container
    messages = sum(t.count for t in contents.topics)
    console.print(
        f"{contents.path}: MCAP file, MCAP profile {contents.profile or '(none)'!r}, "
        f"written by {contents.library or '(unnamed)'!r}",
        markup=False,
        highlight=False,
    )
    chunked = (
        f"in {layout.chunks} chunk(s) ({', '.join(layout.compressions)}, "
        f"{_size(layout.chunk_bytes)} uncompressed)"
        if layout.chunks
        else "outside chunks"
    )
    if layout.chunks and layout.unchunked_messages:
        chunked += f", {layout.unchunked_messages:,} outside chunks"
    summary = "a summary section" if layout.summary else "no summary section"
    console.print(
        f"  {len(contents.topics)} topic(s), {messages:,} message(s) {chunked}; {summary}",
        markup=False,
        highlight=False,
    )
    start, end = contents.start_ns, contents.end_ns
    if start is None or end is None:
        console.print("  time span: no messages")
    else:
        span = (end - start) / 1e9
        console.print(f"  time span: {_seconds(start)} s .. {_seconds(end)} s ({span:.3f} s)")

    if contents.topics:
        topics = Table(title="topics", title_justify="left")
        for column in ("topic", "type", "encoding", "messages", "first (s)", "last (s)"):
            right = column in ("messages", "first (s)", "last (s)")
            topics.add_column(column, justify="right" if right else "left", overflow="fold")
        for info in contents.topics:
            encoding = info.message_encoding or "-"
            if info.schema_encoding:
                encoding += f" / {info.schema_encoding}"
            topics.add_row(
                escape(info.topic),
                escape(info.type_name or "(no schema)"),
                escape(encoding),
                f"{info.count:,}",
                _seconds(info.start_ns),
                _seconds(info.end_ns),
            )
        console.print(topics)

    samples = inspection.samples
    if samples:
        console.print("first message of each topic:")
        for sample in samples:
            head = f"  {sample.topic}  "
            room = max(20, width - len(head))
            body = sample.note if sample.value is None else render_value(sample.value, room)
            console.print(head + body, markup=False, highlight=False, no_wrap=True, crop=True)

    if contents.metadata:
        console.print("metadata:")
        for name, pairs in contents.metadata.items():
            console.print(f"  {name}", markup=False, highlight=False)
            filled = {k: v for k, v in pairs.items() if v != ""}
            key_width = min(24, max((len(k) for k in filled), default=0))
            for key, value in filled.items():
                head = f"    {key:<{key_width}}  "
                room = max(20, width - len(head))
                shown = value.replace("\n", "⏎")
                if len(shown) > room:
                    shown = shown[: room - 18] + f"… ({len(value):,} chars)"
                console.print(head + shown, markup=False, highlight=False, no_wrap=True, crop=True)
            empty = [k for k, v in pairs.items() if v == ""]
            if empty:
                console.print(f"    (empty: {', '.join(empty)})", markup=False, highlight=False)
    if contents.attachments:
        attachments = Table(title="attachments", title_justify="left")
        for column in ("name", "media type", "size"):
            attachments.add_column(
                column, justify="right" if column == "size" else "left", overflow="fold"
            )
        for attachment in contents.attachments.values():
            attachments.add_row(
                escape(attachment.name), escape(attachment.media_type), _size(len(attachment.data))
            )
        console.print(attachments)


def inspect(
    file: Annotated[
        Path,
        typer.Argument(
            metavar="FILE.mcap",
            help="Any MCAP file (rtcli's or a ROS 2 bag's), or a rosbag2 bag folder.",
        ),
    ],
) -> None:
    """Show what an MCAP file holds: topics, types, encodings, message counts, time span,
    the first message of each topic, metadata and attachments.

    Any MCAP file: CDR messages with a ros2msg schema (any ROS 2 type) and JSON messages are
    decoded, and what is not is said. The whole file is read and every CRC checked: a
    damaged file exits 1.

    Example: rtcli inspect run.mcap
    """
    from rich.console import Console

    from rtcli.api.inspection import inspect as read_whole

    with user_errors():
        inspection = read_whole(file)
        console = Console()
        if not console.is_terminal:  # piped: keep names whole rather than fit 80 columns
            console = Console(width=160)
        show(inspection, console)
