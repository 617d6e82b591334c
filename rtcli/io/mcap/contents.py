"""What a validated MCAP file holds (`McapContents`) and its decoded views: the topics,
metadata and attachments, and each channel's messages: the arrays its builder kept (flat
types, JointState, WrenchStamped of one layout: `rtcli.io.mcap.channels`), or its payloads
decoded one by one (a JointTrajectory's points all at once) when a view asks.

The arrays a view returns are the channel's own, read-only and shared by every call (no
copy is made: a caller that changes them copies first)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtcli.io import ros2_types
from rtcli.io.cdr import CdrError, Columns, decode
from rtcli.io.mcap.channels import ChannelData, schema_known
from rtcli.io.mcap.records import (
    NS_PER_S,
    CorruptFileError,
    TopicNotFoundError,
    UnsupportedContentError,
)
from rtcli.io.ros2_types import FLAT_TYPES, MSG_DEFS, FlatType


@dataclass(frozen=True)
class TopicInfo:
    """One channel: topic, message type, encoding, message count and first/last log time (ns);
    schema_encoding is the schema's (``ros2msg``, ``jsonschema``, ... or '' without one)."""

    topic: str
    type_name: str
    message_encoding: str
    count: int
    start_ns: int | None
    end_ns: int | None
    schema_encoding: str = ""


@dataclass(frozen=True)
class Attachment:
    """An attachment record: name, media type and bytes."""

    name: str
    media_type: str
    data: bytes


@dataclass(frozen=True)
class Container:
    """How a file is laid out: chunks and their compressions, the uncompressed bytes of the
    chunks, messages outside chunks, and whether it has a summary section."""

    chunks: int
    compressions: tuple[str, ...]
    chunk_bytes: int
    unchunked_messages: int
    summary: bool


@dataclass(frozen=True, eq=False)
class FlatSeries:
    """N messages of a flat type: `t_ns` (N,) int64 log times and {field: (N,) array}."""

    type_name: str
    t_ns: NDArray[np.int64]
    values: Mapping[str, NDArray[Any]]

    @property
    def t(self) -> NDArray[np.float64]:
        """Log times in s, (N,)."""
        return self.t_ns / NS_PER_S

    def matrix(self) -> NDArray[np.float64]:
        """All fields as float64, (N, fields) in declaration order."""
        return np.column_stack([np.asarray(v, dtype=np.float64) for v in self.values.values()])


@dataclass(frozen=True, eq=False)
class JointStates:
    """N JointState messages: names; position, velocity, effort (N, n); effort may be (N, 0)."""

    t_ns: NDArray[np.int64]
    names: tuple[str, ...]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]

    @property
    def t(self) -> NDArray[np.float64]:
        """Log times in s, (N,)."""
        return self.t_ns / NS_PER_S


@dataclass(frozen=True, eq=False)
class Wrenches:
    """N WrenchStamped messages: force (N, 3) in N, torque (N, 3) in N m."""

    t_ns: NDArray[np.int64]
    frame_id: str
    force: NDArray[np.float64]
    torque: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """One JointTrajectory: M points, arrays (M, n); empty fields are (M, 0)."""

    t_ns: int
    stamp_ns: int
    joint_names: tuple[str, ...]
    time_from_start_ns: NDArray[np.int64]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    accelerations: NDArray[np.float64]
    effort: NDArray[np.float64]

    @property
    def time_from_start(self) -> NDArray[np.float64]:
        """Point times in s, (M,)."""
        return self.time_from_start_ns / NS_PER_S


@dataclass(frozen=True, eq=False)
class McapContents:
    """A validated MCAP file: topics, metadata, attachments and typed accessors.

    `strict` marks a file written by rtcli (every CRC required, messages numbered 0, 1, 2,
    ... per channel). In such a file, and in any file that says it is rtcli's (an ``rtcli``
    metadata record), the messages must be stamped with their log times: a header's stamp is
    the time the message is logged at, so that swapped log times are damage, not data.
    """

    path: Path
    profile: str
    library: str
    topics: tuple[TopicInfo, ...]
    metadata: Mapping[str, Mapping[str, str]]
    attachments: Mapping[str, Attachment]
    container: Container
    strict: bool
    _channels: tuple[ChannelData, ...] = field(repr=False)
    _by_topic: Mapping[str, tuple[ChannelData, ...]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        by_topic: dict[str, tuple[ChannelData, ...]] = {}
        for c in self._channels:
            by_topic[c.definition.topic] = (*by_topic.get(c.definition.topic, ()), c)
        object.__setattr__(self, "_by_topic", by_topic)

    @property
    def start_ns(self) -> int | None:
        """First log time of any message (ns), None without messages."""
        starts = [t.start_ns for t in self.topics if t.start_ns is not None]
        return min(starts) if starts else None

    @property
    def end_ns(self) -> int | None:
        """Last log time of any message (ns), None without messages."""
        ends = [t.end_ns for t in self.topics if t.end_ns is not None]
        return max(ends) if ends else None

    def topic_type(self, topic: str) -> str:
        """The message type on `topic`; TopicNotFoundError if absent."""
        return self._find(topic).definition.type_name

    def has_topic(self, topic: str) -> bool:
        return topic in self._by_topic

    def schema(self, topic: str) -> tuple[str, str, str]:
        """(name, encoding, text) of the schema of `topic` ('' for each without one)."""
        d = self._find(topic).definition
        return d.type_name, d.schema_encoding, d.schema_text

    def payload(self, topic: str, index: int) -> bytes:
        """The bytes of message `index` (in log-time order) on `topic` (of a fixed-layout
        channel beyond its first message: rebuilt, padding as zeros)."""
        return self._find(topic).payload(index)

    def message_size(self, topic: str, index: int) -> int:
        """The size of message `index` on `topic` in bytes (its payload's)."""
        return self._find(topic).message_size(index)

    def _find(self, topic: str) -> ChannelData:
        found = self._by_topic.get(topic, ())
        if not found:
            have = ", ".join(sorted(self._by_topic)[:20]) or "none"
            if len(self._by_topic) > 20:
                have += f", ... ({len(self._by_topic):,} in all)"
            raise TopicNotFoundError(f"{self.path}: no topic {topic} (topics: {have})")
        if len(found) > 1:
            raise UnsupportedContentError(f"{self.path}: topic {topic} is on {len(found)} channels")
        return found[0]

    def _channel(self, topic: str, expected: str | None = None) -> ChannelData:
        c = self._find(topic)
        d = c.definition
        if d.message_encoding != "cdr":
            raise UnsupportedContentError(
                f"{self.path}: topic {topic} is {d.message_encoding or 'un'}-encoded; "
                "rtcli reads ROS 2 CDR messages only"
            )
        if expected is not None and d.type_name != expected:
            raise UnsupportedContentError(
                f"{self.path}: topic {topic} holds {d.type_name or 'schemaless messages'}, "
                f"expected {expected}"
            )
        if not schema_known(d.type_name, d.schema_encoding, d.schema_text):
            raise UnsupportedContentError(
                f"{self.path}: topic {topic}: unknown schema {d.type_name!r} "
                f"({d.schema_encoding or 'no encoding'}); its definition is not rtcli's"
            )
        return c

    def _decode(self, c: ChannelData, i: int) -> dict[str, Any]:
        d = c.definition
        if c.decoded is not None:
            return c.decoded[i]
        try:
            return decode(MSG_DEFS, d.type_name, c.payload(i))
        except CdrError as error:
            raise CorruptFileError(
                f"{self.path}: message {i} on {d.topic} is not a valid {d.type_name}: {error}"
            ) from None

    def _fixed(self, c: ChannelData) -> Mapping[str, NDArray[Any]] | None:
        """The numeric fields of `c` if all its messages have one fixed layout, else None;
        in a file of rtcli's, each message's header stamp must be its log time."""
        if c.layout is None:
            return None
        if self._stamped and c.stamps.index.size:
            stamped = c.stamps.stamped_ns()
            wrong = np.flatnonzero(stamped != c.log_time[c.stamps.index])
            if wrong.size:
                k = int(wrong[0])
                self._stamp_error(c, int(c.stamps.index[k]), int(stamped[k]), wrong.size)
        return c.columns

    @property
    def _stamped(self) -> bool:
        """Whether headers must hold the log times (see the class's docstring)."""
        return self.strict or "rtcli" in self.metadata

    def _stamp_error(self, c: ChannelData, k: int, stamped: int, count: int) -> None:
        raise CorruptFileError(
            f"{self.path}: message {k} on {c.definition.topic} is stamped {stamped} ns but "
            f"logged at {int(c.log_time[k])} ns (in {count} messages); in a file "
            "of rtcli's the two are the same"
        )

    def _check_stamps(self, c: ChannelData, stamped: NDArray[np.int64]) -> None:
        wrong = np.flatnonzero(stamped != c.log_time)
        if wrong.size:
            k = int(wrong[0])
            self._stamp_error(c, k, int(stamped[k]), wrong.size)

    def _varying(self, c: ChannelData, what: str) -> UnsupportedContentError:
        return UnsupportedContentError(
            f"{self.path}: {what} changes between messages on {c.definition.topic}"
        )

    def _messages(self, c: ChannelData) -> list[dict[str, Any]]:
        """Every message on `c`, decoded one by one (messages of varying layouts)."""
        messages = [self._decode(c, i) for i in range(c.count)]
        if self._stamped:
            stamps = [m["header"]["stamp"] for m in messages]
            self._check_stamps(
                c, np.array([s["sec"] * NS_PER_S + s["nanosec"] for s in stamps], dtype=np.int64)
            )
        return messages

    def messages(
        self, topic: str, type_name: str
    ) -> tuple[NDArray[np.int64], list[dict[str, Any]]]:
        """Log times (N,) and every message on `topic`, of `type_name`, decoded one by one
        (in a file of rtcli's, each stamped with its log time)."""
        c = self._channel(topic, type_name)
        return c.log_time, self._messages(c)

    def flat(self, topic: str, msg_type: FlatType | str | None = None) -> FlatSeries:
        """The messages of a flat type on `topic` (of `msg_type` if given)."""
        expected = msg_type.name if isinstance(msg_type, FlatType) else msg_type
        c = self._channel(topic, expected)
        type_name = c.definition.type_name
        ftype = FLAT_TYPES.get(type_name)
        if ftype is None:
            raise UnsupportedContentError(
                f"{self.path}: topic {topic} holds {type_name}, not an rtcli flat type"
            )
        columns = self._fixed(c)
        values: dict[str, NDArray[Any]] = {}
        if columns is not None:
            values = {name: columns[name] for name, _ in ftype.fields}
        elif c.count == 0:
            layout = ros2_types.flat_layout(ftype)
            for name, ftype_name in ftype.fields:
                kind = bool if ftype_name == "bool" else layout.dtype[name]
                values[name] = np.zeros(0, dtype=kind)
        else:
            self._decode(c, 0)
            messages = self._messages(c)
            for name, ftype_name in ftype.fields:
                column = np.array([m[name] for m in messages])
                values[name] = column.astype(bool if ftype_name == "bool" else column.dtype)
        return FlatSeries(type_name, c.log_time, values)

    def joint_states(self, topic: str) -> JointStates:
        """The JointState messages on `topic`; the names must be the same in every message."""
        c = self._channel(topic, "sensor_msgs/msg/JointState")
        n = c.count
        if n == 0:
            empty = np.zeros((0, 0))
            return JointStates(c.log_time, (), empty, empty, empty)
        columns = self._fixed(c)
        arrays: list[NDArray[np.float64]] = []
        if columns is not None:
            names = c.names
            for key in ("position", "velocity", "effort"):
                arrays.append(columns[key] if key in columns else np.zeros((n, 0)))
        else:
            first = self._decode(c, 0)
            names = tuple(first["name"])
            messages = self._messages(c)
            if any(tuple(m["name"]) != names for m in messages):
                raise self._varying(c, "the list of joint names")
            for key in ("position", "velocity", "effort"):
                if len({len(m[key]) for m in messages}) != 1:
                    raise self._varying(c, f"the length of {key}")
                arrays.append(np.array([m[key] for m in messages], dtype=np.float64))
        return JointStates(c.log_time, names, *arrays)

    def wrenches(self, topic: str) -> Wrenches:
        """The WrenchStamped messages on `topic`."""
        c = self._channel(topic, "geometry_msgs/msg/WrenchStamped")
        if c.count == 0:
            return Wrenches(c.log_time, "", np.zeros((0, 3)), np.zeros((0, 3)))
        columns = self._fixed(c)
        if columns is not None:
            frame_id, force, torque = c.frame_id, columns["force"], columns["torque"]
        else:
            frame_id = self._decode(c, 0)["header"]["frame_id"]
            messages = self._messages(c)
            if any(m["header"]["frame_id"] != frame_id for m in messages):
                raise self._varying(c, "frame_id")
            xyz = ("x", "y", "z")
            force = np.array([[m["wrench"]["force"][k] for k in xyz] for m in messages])
            torque = np.array([[m["wrench"]["torque"][k] for k in xyz] for m in messages])
        return Wrenches(c.log_time, frame_id, force, torque)

    def joint_trajectory(self, topic: str) -> JointTrajectory:
        """The one JointTrajectory message on `topic` (its points decoded all at once when
        they share one layout, as rtcli writes them)."""
        c = self._channel(topic, "trajectory_msgs/msg/JointTrajectory")
        if c.count != 1:
            raise UnsupportedContentError(
                f"{self.path}: topic {topic} holds {c.count} trajectories, expected one"
            )
        message = self._messages(c)[0]
        points = message["points"]
        names = tuple(message["joint_names"])
        m = len(points)
        if not isinstance(points, Columns):
            points = _point_columns(points, len(names), self.path, topic)
        arrays: list[NDArray[np.float64]] = []
        for key in ("positions", "velocities", "accelerations", "effort"):
            column = np.asarray(points[key], dtype=np.float64).reshape(m, -1)
            if column.shape[1] not in (0, len(names)):
                raise UnsupportedContentError(
                    f"{self.path}: {topic}: {key} of the points do not all have "
                    f"{len(names)} or 0 values"
                )
            arrays.append(column)
        duration = points["time_from_start"]
        tfs = np.asarray(duration["sec"], dtype=np.int64) * NS_PER_S + np.asarray(
            duration["nanosec"], dtype=np.int64
        )
        stamp = message["header"]["stamp"]
        return JointTrajectory(
            int(c.log_time[0]),
            stamp["sec"] * NS_PER_S + stamp["nanosec"],
            names,
            tfs.reshape(m),
            *arrays,
        )


def _point_columns(
    points: Sequence[Mapping[str, Any]], joints: int, path: Path, topic: str
) -> Columns:
    """Points decoded one by one (0 or 1 of them, or of varying lengths) as Columns; each
    field must have `joints` or 0 values in every point."""
    fields: dict[str, Any] = {}
    for key in ("positions", "velocities", "accelerations", "effort"):
        lengths = {len(p[key]) for p in points}
        if not lengths <= {0, joints} or len(lengths) > 1:
            raise UnsupportedContentError(
                f"{path}: {topic}: {key} of the points do not all have {joints} or 0 values"
            )
        width = lengths.pop() if lengths else joints
        fields[key] = np.array([p[key] for p in points], dtype=np.float64).reshape(-1, width)
    times = [p["time_from_start"] for p in points]
    fields["time_from_start"] = Columns(
        len(points),
        {
            "sec": np.array([t["sec"] for t in times], dtype=np.int64),
            "nanosec": np.array([t["nanosec"] for t in times], dtype=np.int64),
        },
    )
    return Columns(len(points), fields)
