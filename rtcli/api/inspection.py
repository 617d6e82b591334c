"""`rtcli inspect`: what any MCAP file holds (rtcli's, a ROS 2 bag, anyone's)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rtcli.io.cdr import Columns
from rtcli.io.mcap import McapContents, read_mcap
from rtcli.io.message_sample import Sample, first_messages

__all__ = ["Columns", "Inspection", "inspect"]


@dataclass(frozen=True)
class Inspection:
    """An MCAP file's layout, topics, metadata and attachments (`contents`) and the first
    message of each topic, decoded where rtcli can (`samples`; a `Columns` value is a
    sequence of messages held column by column)."""

    contents: McapContents
    samples: tuple[Sample, ...]


def inspect(file: str | Path) -> Inspection:
    """Read any MCAP file whole (every CRC checked; a damaged file is an
    `InvalidInputError`) and decode the first message of each topic: CDR with a ros2msg
    schema (any ROS 2 type) and JSON.

    Example: ``[t.topic for t in rtcli.inspect("run.mcap").contents.topics]``
    """
    contents = read_mcap(Path(file), known_types_only=False)
    return Inspection(contents, tuple(first_messages(contents)))
