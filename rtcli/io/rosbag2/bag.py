"""Writing a rosbag2 bag: the folder's files as bytes (`bag_files`), what
``ros2 bag record -s mcap`` would have written had it recorded these messages.

The ``.mcap`` is written as rosbag2's MCAP storage plugin writes it
(rosbag2_storage_mcap/src/mcap_storage.cpp): header profile ``ros2``; per type a schema of
encoding ``ros2msg`` holding the type's full text (`ros2_types.schema_text`); per topic a
CDR channel whose metadata holds ``offered_qos_profiles`` (the publishers' QoS, as YAML
text) and ``topic_type_hash`` (RIHS01); log time = publish time = the message's time; a
metadata record ``rosbag2`` whose ``serialized_metadata`` is the bag's metadata. Chunks are
left uncompressed (the plugin's default: rosbag2 compresses whole files or messages, or
its storage with a preset, none of which ``-s mcap`` chooses), and every CRC is filled in
(rosbag2 leaves the chunks' out; readers check them when present). Same messages, same
bytes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtcli.io.mcap import McapOutput
from rtcli.io.ros2_types import MSG_DEFS
from rtcli.io.rosbag2.metadata import (
    METADATA_FILE,
    BagMetadata,
    FileInformation,
    Qos,
    TopicInformation,
    metadata_text,
    qos_text,
    serialized_metadata,
)
from rtcli.io.type_hash import type_hash


@dataclass(frozen=True, eq=False)
class BagTopic:
    """One topic of a bag: its name, message type and publishers' QoS, and its messages
    (each a mapping of the type's fields, a header included where the type has one) at
    their log times (M,) int64 ns."""

    name: str
    type: str
    qos: tuple[Qos, ...]
    log_times: NDArray[np.int64]
    messages: Sequence[Mapping[str, Any]]


def channel_metadata(type_name: str, qos: tuple[Qos, ...]) -> dict[str, str]:
    """An MCAP channel's metadata as rosbag2's MCAP storage writes it."""
    return {
        "offered_qos_profiles": qos_text(qos),
        "topic_type_hash": type_hash(MSG_DEFS, type_name),
    }


def bag_metadata(
    file_name: str, topics: Sequence[BagTopic], custom_data: Mapping[str, str]
) -> BagMetadata:
    """The metadata of a bag of one storage file holding `topics`."""
    times = [t.log_times for t in topics if t.log_times.size]
    start = int(min(int(t.min()) for t in times)) if times else 0
    end = int(max(int(t.max()) for t in times)) if times else 0
    count = sum(int(t.log_times.shape[0]) for t in topics)
    return BagMetadata(
        storage_identifier="mcap",
        duration=end - start,
        starting_time=start,
        message_count=count,
        topics=tuple(
            TopicInformation(
                t.name, t.type, "cdr", t.qos, type_hash(MSG_DEFS, t.type), int(t.log_times.shape[0])
            )
            for t in topics
        ),
        relative_file_paths=(file_name,),
        files=(FileInformation(file_name, start, end - start, count),),
        custom_data=dict(custom_data),
    )


def bag_files(
    name: str, topics: Sequence[BagTopic], custom_data: Mapping[str, str]
) -> dict[str, bytes]:
    """The files of a bag called `name`: {"metadata.yaml": …, "<name>_0.mcap": …}."""
    file_name = f"{name}_0.mcap"
    meta = bag_metadata(file_name, topics, custom_data)
    out = McapOutput(Path(file_name), compression="")
    for topic in topics:
        out.write_messages(
            topic.name,
            topic.type,
            topic.log_times,
            topic.messages,
            channel_metadata=channel_metadata(topic.type, topic.qos),
        )
    out.add_metadata("rosbag2", {"serialized_metadata": serialized_metadata(meta)})
    return {METADATA_FILE: metadata_text(meta).encode("utf-8"), file_name: out.to_bytes()}
