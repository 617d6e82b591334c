"""A rosbag2 bag's ``metadata.yaml``: written as rosbag2 writes version 9, read strictly as
rosbag2 reads versions 5 (Humble) to 9 (Jazzy on), and as `rosbags` writes 8 and 9.

The layout is rosbag2_storage's (include/rosbag2_storage/yaml.hpp, src/rosbag2_storage/
qos.cpp, ros2/rosbag2 at 25304dd): under ``rosbag2_bagfile_information``, the version, the
storage (``mcap``), the bag's duration and starting time (ns), its message count, per topic
its metadata (name, type, serialization format, the QoS profiles its publishers offered,
from version 7 its type description hash) and message count, the compression (format and
mode: whole files or messages, which rosbag2 does apart from the storage), the files
(from version 5 each with its own span and count), from 6 ``custom_data`` (what
``ros2 bag record --custom-data KEY=VALUE`` stores), from 8 the ROS distribution. QoS
profiles are a list from version 9 (policies by name: ``keep_last``, ``transient_local``),
before it a YAML text inside the YAML (policies by rmw's numbers); rosbag2 reads either
form, and so does this.

Reading refuses, each in one line naming the key: anything missing that the file's
version requires, a key rosbag2 does not know, a value of the wrong type or outside its
range, file paths that leave the bag's folder, and counts that do not add up.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from rtcli.core.errors import InvalidInputError
from rtcli.io.rosbag2.yaml_values import YamlValue, shown
from rtcli.io.strict_yaml import compose_yaml, read_yaml_file

VERSION = 9
"""The version rtcli writes (rosbag2's BagMetadata::version since Jazzy)."""
MIN_VERSION = 5
"""The oldest rtcli reads: Humble's ``ros2 bag record``."""
METADATA_FILE = "metadata.yaml"
WRAPPER = "rosbag2_bagfile_information"
INFINITE = (9223372036, 854775807)
"""RMW_DURATION_INFINITE as rosbag2 writes it (sec, nsec)."""

HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = (
    "system_default",
    "automatic",
    "manual_by_node",
    "manual_by_topic",
    "unknown",
    "best_available",
)
"""rmw's QoS policies: each one's name at its enum value (rmw/types.h), as rosbag2 writes
them by name (version 9) or by number (before)."""


@dataclass(frozen=True)
class Qos:
    """One QoS profile a publisher offered (durations (sec, nsec))."""

    history: str = "keep_last"
    depth: int = 1
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = INFINITE
    lifespan: tuple[int, int] = INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = INFINITE
    avoid_ros_namespace_conventions: bool = False


LATCHED = Qos(durability="transient_local")
"""What a latched publisher offers (robot_state_publisher's /robot_description): reliable,
transient local, the last message kept, so that a subscriber joining later gets it."""
VOLATILE = Qos()
"""A plain publisher: reliable, volatile, the last message kept."""


@dataclass(frozen=True)
class TopicInformation:
    """A topic of the bag and how many messages it holds."""

    name: str
    type: str
    serialization_format: str = "cdr"
    offered_qos_profiles: tuple[Qos, ...] = ()
    type_description_hash: str = ""
    message_count: int = 0


@dataclass(frozen=True)
class FileInformation:
    """One storage file: its name in the bag's folder, first message (ns since the epoch),
    span (ns) and message count."""

    path: str
    starting_time: int
    duration: int
    message_count: int


@dataclass(frozen=True)
class BagMetadata:
    """A bag's metadata (times in ns)."""

    storage_identifier: str
    duration: int
    starting_time: int
    message_count: int
    topics: tuple[TopicInformation, ...]
    relative_file_paths: tuple[str, ...]
    files: tuple[FileInformation, ...]
    compression_format: str = ""
    compression_mode: str = ""
    custom_data: Mapping[str, str] = field(default_factory=dict)
    ros_distro: str = ""
    version: int = VERSION


# --- writing -------------------------------------------------------------------------------

_PLAIN = re.compile(r"[A-Za-z_/][A-Za-z0-9_./:+-]*")
_SPECIAL = frozenset({"y", "n", "~", "null"} | {w.lower() for w in ("true", "yes", "on")})
_SPECIAL |= {"false", "no", "off"}


def _scalar(text: str, quoted: bool = False) -> str:
    """Text as a YAML scalar: plain where no reader can take it for anything else, else
    double-quoted (JSON's escapes are YAML's)."""
    if not quoted and _PLAIN.fullmatch(text) and text.lower() not in _SPECIAL:
        return text
    return json.dumps(text)


def _qos_lines(profiles: tuple[Qos, ...], indent: str) -> list[str]:
    lines: list[str] = []
    for q in profiles:
        entries: list[tuple[str, object]] = [
            ("history", q.history),
            ("depth", q.depth),
            ("reliability", q.reliability),
            ("durability", q.durability),
            ("deadline", q.deadline),
            ("lifespan", q.lifespan),
            ("liveliness", q.liveliness),
            ("liveliness_lease_duration", q.liveliness_lease_duration),
            ("avoid_ros_namespace_conventions", q.avoid_ros_namespace_conventions),
        ]
        for n, (key, value) in enumerate(entries):
            lead = indent + ("- " if n == 0 else "  ")
            if isinstance(value, tuple):
                lines += [f"{lead}{key}:", f"{indent}    sec: {value[0]}"]
                lines.append(f"{indent}    nsec: {value[1]}")
            elif isinstance(value, bool):
                lines.append(f"{lead}{key}: {'true' if value else 'false'}")
            else:
                lines.append(f"{lead}{key}: {value}")
    return lines


def qos_text(profiles: tuple[Qos, ...]) -> str:
    """QoS profiles as rosbag2's MCAP storage puts them in a channel's
    ``offered_qos_profiles`` metadata (version 9's list, as YAML text)."""
    return "\n".join(_qos_lines(profiles, ""))


def _span(key: str, sub: str, value: int, indent: str) -> list[str]:
    return [f"{indent}{key}:", f"{indent}  {sub}: {value}"]


def _body_lines(meta: BagMetadata, indent: str) -> list[str]:
    """The metadata's keys in rosbag2's order (convert<BagMetadata>::encode)."""
    i = indent
    lines = [
        f"{i}version: {meta.version}",
        f"{i}storage_identifier: {_scalar(meta.storage_identifier)}",
    ]
    lines += _span("duration", "nanoseconds", meta.duration, i)
    lines += _span("starting_time", "nanoseconds_since_epoch", meta.starting_time, i)
    lines.append(f"{i}message_count: {meta.message_count}")
    lines.append(f"{i}topics_with_message_count:" + ("" if meta.topics else " []"))
    for t in meta.topics:
        lines += [
            f"{i}  - topic_metadata:",
            f"{i}      name: {_scalar(t.name)}",
            f"{i}      type: {_scalar(t.type)}",
            f"{i}      serialization_format: {_scalar(t.serialization_format)}",
            f"{i}      offered_qos_profiles:" + ("" if t.offered_qos_profiles else " []"),
            *_qos_lines(t.offered_qos_profiles, f"{i}        "),
            f"{i}      type_description_hash: {_scalar(t.type_description_hash)}",
            f"{i}    message_count: {t.message_count}",
        ]
    lines.append(f"{i}compression_format: {_scalar(meta.compression_format)}")
    lines.append(f"{i}compression_mode: {_scalar(meta.compression_mode)}")
    lines.append(f"{i}relative_file_paths:" + ("" if meta.relative_file_paths else " []"))
    lines += [f"{i}  - {_scalar(p)}" for p in meta.relative_file_paths]
    lines.append(f"{i}files:" + ("" if meta.files else " []"))
    for f in meta.files:
        lines.append(f"{i}  - path: {_scalar(f.path)}")
        lines += _span("starting_time", "nanoseconds_since_epoch", f.starting_time, f"{i}    ")
        lines += _span("duration", "nanoseconds", f.duration, f"{i}    ")
        lines.append(f"{i}    message_count: {f.message_count}")
    lines.append(f"{i}custom_data:" + ("" if meta.custom_data else " ~"))
    lines += [f"{i}  {_scalar(k, True)}: {_scalar(v, True)}" for k, v in meta.custom_data.items()]
    lines.append(f"{i}ros_distro: {_scalar(meta.ros_distro)}")
    return lines


def metadata_text(meta: BagMetadata) -> str:
    """The ``metadata.yaml`` of a bag (rosbag2's MetadataIo::write_metadata)."""
    return "\n".join([f"{WRAPPER}:", *_body_lines(meta, "  ")]) + "\n"


def serialized_metadata(meta: BagMetadata) -> str:
    """The metadata as rosbag2's MCAP storage keeps it inside the file (metadata record
    ``rosbag2``, key ``serialized_metadata``): the same, without the wrapper."""
    return "\n".join(_body_lines(meta, ""))


# --- reading -------------------------------------------------------------------------------

_TOP = (
    "version",
    "storage_identifier",
    "duration",
    "starting_time",
    "message_count",
    "topics_with_message_count",
    "compression_format",
    "compression_mode",
    "relative_file_paths",
    "files",
    "custom_data",
    "ros_distro",
)
_TOPIC = ("name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash")
_QOS = (
    "history",
    "depth",
    "reliability",
    "durability",
    "deadline",
    "lifespan",
    "liveliness",
    "liveliness_lease_duration",
    "avoid_ros_namespace_conventions",
)
_FILE_NAME = re.compile(r"[^/\\\x00]+")
_U32 = 2**32 - 1


def _nanoseconds(value: YamlValue, key: str) -> int:
    entries = value.mapping((key,))
    return value.required(entries, key).integer()


def _duration(value: YamlValue) -> tuple[int, int]:
    entries = value.mapping(("sec", "nsec"))
    sec = value.required(entries, "sec").integer()
    return sec, value.required(entries, "nsec").integer()


def _policy(value: YamlValue, names: tuple[str, ...]) -> str:
    """A policy by name (version 9) or by rmw's number (before)."""
    node = value.node
    if getattr(node, "style", None) is None and re.fullmatch(r"[0-9]+", str(node.value)):
        number = value.integer(0, len(names) - 1)
        return names[number]
    text = value.text()
    if text not in names:
        raise value.error(f"{shown(text)} is not one of {', '.join(names)}")
    return text


def _qos(value: YamlValue) -> Qos:
    e = value.mapping(_QOS)

    def get(key: str) -> YamlValue:
        return value.required(e, key)

    return Qos(
        history=_policy(get("history"), HISTORY),
        depth=get("depth").integer(0, _U32),
        reliability=_policy(get("reliability"), RELIABILITY),
        durability=_policy(get("durability"), DURABILITY),
        deadline=_duration(get("deadline")),
        lifespan=_duration(get("lifespan")),
        liveliness=_policy(get("liveliness"), LIVELINESS),
        liveliness_lease_duration=_duration(get("liveliness_lease_duration")),
        avoid_ros_namespace_conventions=get("avoid_ros_namespace_conventions").boolean(),
    )


def parse_qos(value: YamlValue, version: int) -> tuple[Qos, ...]:
    """A topic's offered QoS profiles: a list (version 9), or before it the YAML text of
    one (empty: none)."""
    if version >= 9:
        return tuple(_qos(item) for item in value.sequence())
    text = value.text()
    if not text.strip():
        return ()
    inner = compose_yaml(text, f"{value.source}: {value.path}")
    if inner is None:
        return ()
    return tuple(_qos(item) for item in YamlValue(inner, value.path, value.source).sequence())


def _topic(value: YamlValue, version: int) -> TopicInformation:
    entries = value.mapping(("topic_metadata", "message_count"))
    meta = value.required(entries, "topic_metadata")
    count = value.required(entries, "message_count").integer()
    e = meta.mapping(_TOPIC)
    name = meta.required(e, "name").text()
    kind = meta.required(e, "type").text()
    for key, text in (("name", name), ("type", kind)):
        if not text:
            raise meta.required(e, key).error("empty")
    qos = parse_qos(meta.required(e, "offered_qos_profiles"), version)
    digest = ""
    if version >= 7 or "type_description_hash" in e:
        digest = meta.required(e, "type_description_hash").text()
    return TopicInformation(
        name, kind, meta.required(e, "serialization_format").text(), qos, digest, count
    )


def _file_name(value: YamlValue) -> str:
    text = value.text()
    if not _FILE_NAME.fullmatch(text) or text in (".", ".."):
        raise value.error(f"{shown(text)} is not a file name in the bag's folder")
    return text


def _file(value: YamlValue) -> FileInformation:
    e = value.mapping(("path", "starting_time", "duration", "message_count"))
    return FileInformation(
        _file_name(value.required(e, "path")),
        _nanoseconds(value.required(e, "starting_time"), "nanoseconds_since_epoch"),
        _nanoseconds(value.required(e, "duration"), "nanoseconds"),
        value.required(e, "message_count").integer(),
    )


def _custom_data(value: YamlValue) -> dict[str, str]:
    if value.is_null():
        return {}
    return {key: item.text() for key, item in value.mapping(None).items()}


def parse_metadata(text: str, source: str, *, wrapped: bool = True) -> BagMetadata:
    """The metadata of a ``metadata.yaml`` text (or, not `wrapped`, of an MCAP file's
    ``serialized_metadata``); InvalidInputError naming the key for anything malformed."""
    node = compose_yaml(text, source)
    if node is None:
        raise InvalidInputError(f"{source}: empty: not rosbag2 metadata")
    root = YamlValue(node, "", source)
    if wrapped:
        root = root.required(root.mapping((WRAPPER,)), WRAPPER)
    e = root.mapping(_TOP)

    def get(key: str) -> YamlValue:
        return root.required(e, key)

    version = get("version").integer(0, 2**31 - 1)
    if not MIN_VERSION <= version <= VERSION:
        raise get("version").error(
            f"{version}: rtcli reads rosbag2 metadata of versions {MIN_VERSION} to {VERSION} "
            "(Humble's ros2 bag to Jazzy's and later)"
        )
    storage = get("storage_identifier").text()
    if not storage:
        raise get("storage_identifier").error("empty")
    topics = tuple(_topic(item, version) for item in get("topics_with_message_count").sequence())
    names = [t.name for t in topics]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise get("topics_with_message_count").error(f"the topic {shown(name)} is listed twice")
    paths = tuple(_file_name(item) for item in get("relative_file_paths").sequence())
    files = tuple(_file(item) for item in get("files").sequence())
    meta = BagMetadata(
        storage_identifier=storage,
        duration=_nanoseconds(get("duration"), "nanoseconds"),
        starting_time=_nanoseconds(get("starting_time"), "nanoseconds_since_epoch"),
        message_count=get("message_count").integer(),
        topics=topics,
        relative_file_paths=paths,
        files=files,
        compression_format=get("compression_format").text(),
        compression_mode=get("compression_mode").text(),
        custom_data=_custom_data(get("custom_data")) if version >= 6 else {},
        ros_distro=get("ros_distro").text() if version >= 8 else "",
        version=version,
    )
    _check_counts(meta, get)
    return meta


def _check_counts(meta: BagMetadata, get: Callable[[str], YamlValue]) -> None:
    """The topics' and the files' counts add up to the bag's; the files are its files."""
    counted = sum(t.message_count for t in meta.topics)
    if counted != meta.message_count:
        raise get("message_count").error(
            f"{meta.message_count}, but its topics hold {counted} messages"
        )
    listed = tuple(f.path for f in meta.files)
    if listed != meta.relative_file_paths:
        raise get("files").error(
            f"names {list(listed)[:4]}, relative_file_paths {list(meta.relative_file_paths)[:4]}"
        )
    in_files = sum(f.message_count for f in meta.files)
    if in_files != meta.message_count:
        raise get("files").error(
            f"hold {in_files} messages, the bag's message_count {meta.message_count}"
        )


def read_metadata(folder: Path) -> BagMetadata:
    """The metadata.yaml of a bag's folder (at most MAX_YAML_BYTES, UTF-8, strict)."""
    file = Path(folder) / METADATA_FILE
    return parse_metadata(read_yaml_file(file, "rosbag2 metadata"), str(file))
