"""`rtcli inspect`: what any MCAP file holds (rtcli's, a ROS 2 bag, anyone's)."""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike

from rtcli.api import arguments
from rtcli.api.display import Shown
from rtcli.io.cdr import Columns
from rtcli.io.mcap import McapContents, read_mcap
from rtcli.io.message_sample import Sample, first_messages

__all__ = ["Columns", "Inspection", "inspect"]


@dataclass(frozen=True, repr=False)
class Inspection(Shown):
    """An MCAP file's layout, topics, metadata and attachments (`contents`) and the first
    message of each topic, decoded where rtcli can (`samples`; a `Columns` value is a
    sequence of messages held column by column)."""

    contents: McapContents
    samples: tuple[Sample, ...]

    def headline(self) -> str:
        c = self.contents
        messages = sum(t.count for t in c.topics)
        span = ""
        if c.start_ns is not None and c.end_ns is not None:
            span = f", {(c.end_ns - c.start_ns) / 1e9:.3g} s"
        return f"{c.path.name}: {len(c.topics)} topics, {messages:,} messages{span}"

    def summary(self) -> str:
        c = self.contents
        lines = [repr(self), f"profile {c.profile!r}, written by {c.library!r}"]
        lines += [f"{t.topic}: {t.type_name}, {t.count:,} messages" for t in c.topics]
        lines += [f"metadata {name!r}: {len(record)} keys" for name, record in c.metadata.items()]
        lines += [f"attachment {name!r}" for name in c.attachments]
        return "\n".join(lines)


def inspect(file: str | PathLike[str]) -> Inspection:
    """Read any MCAP file whole (every CRC checked; a damaged file is an
    `InvalidInputError`) and decode the first message of each topic: CDR with a ros2msg
    schema (any ROS 2 type) and JSON. A rosbag2 bag folder is read as its .mcap.

    Example: ``[t.topic for t in rtcli.inspect("run.mcap").contents.topics]``
    """
    from rtcli.io.rosbag2.recording import storage_file

    contents = read_mcap(storage_file(arguments.path("file", file)), known_types_only=False)
    return Inspection(contents, tuple(first_messages(contents)))
