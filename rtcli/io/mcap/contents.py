"""What a validated MCAP file holds (`McapContents`) and its decoded views: the topics,
metadata and attachments, and each channel's messages decoded for all samples at once
(flat types, JointState, WrenchStamped, JointTrajectory) from offsets into one buffer."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtcli.io import ros2_types
from rtcli.io.cdr import CdrError, Columns, FixedLayout, decode
from rtcli.io.mcap.records import (
    _GATHER_BLOCK,
    _MESSAGE_PREFIX,
    NS_PER_S,
    CorruptFileError,
    TopicNotFoundError,
    UnsupportedContentError,
)
from rtcli.io.ros2_types import FLAT_TYPES, MSG_DEFS, FlatType, known_schema


def _gather(buf: NDArray[np.uint8], starts: NDArray[np.int64], width: int) -> NDArray[np.uint8]:
    """(N, width) bytes: buf[starts[i] : starts[i] + width] for each i.

    Gathered 8 bytes at a time through an overlapping (unaligned) uint64 view of `buf`,
    which must therefore extend `_PADDING` bytes past the last row; in blocks, so that the
    fancy index never outgrows `_GATHER_BLOCK` entries.
    """
    words = -(-width // 8)
    view = np.ndarray((buf.shape[0] - 7,), dtype="<u8", buffer=buf, strides=(1,))
    out = np.empty((starts.shape[0], words), dtype="<u8")
    step = max(1, _GATHER_BLOCK // max(words, 1))
    columns = 8 * np.arange(words, dtype=np.int64)
    for lo in range(0, starts.shape[0], step):
        out[lo : lo + step] = view[starts[lo : lo + step, None] + columns]
    rows = out.view(np.uint8).reshape(starts.shape[0], 8 * words)
    return rows if width == 8 * words else np.ascontiguousarray(rows[:, :width])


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
class _ChannelData:
    topic: str
    type_name: str
    schema_encoding: str
    schema_text: str
    message_encoding: str
    start: NDArray[np.int64]  # record starts in the blob, in log-time order
    length: NDArray[np.int64]  # record lengths (opcode and length fields included)
    log_time: NDArray[np.int64]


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
    _blob: NDArray[np.uint8] = field(repr=False)
    _channels: tuple[_ChannelData, ...] = field(repr=False)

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
        return self._channel(topic).type_name

    def has_topic(self, topic: str) -> bool:
        return any(c.topic == topic for c in self._channels)

    def schema(self, topic: str) -> tuple[str, str, str]:
        """(name, encoding, text) of the schema of `topic` ('' for each without one)."""
        c = self._find(topic)
        return c.type_name, c.schema_encoding, c.schema_text

    def payload(self, topic: str, index: int) -> bytes:
        """The bytes of message `index` (in log-time order) on `topic`."""
        return self._payload(self._find(topic), index)

    def message_size(self, topic: str, index: int) -> int:
        """The size of message `index` on `topic` in bytes (its payload's)."""
        return int(self._find(topic).length[index]) - _MESSAGE_PREFIX

    def _find(self, topic: str) -> _ChannelData:
        found = [c for c in self._channels if c.topic == topic]
        if not found:
            have = ", ".join(sorted({c.topic for c in self._channels})) or "none"
            raise TopicNotFoundError(f"{self.path}: no topic {topic} (topics: {have})")
        if len(found) > 1:
            raise UnsupportedContentError(f"{self.path}: topic {topic} is on {len(found)} channels")
        return found[0]

    def _channel(self, topic: str, expected: str | None = None) -> _ChannelData:
        c = self._find(topic)
        if c.message_encoding != "cdr":
            raise UnsupportedContentError(
                f"{self.path}: topic {topic} is {c.message_encoding or 'un'}-encoded; "
                "rtcli reads ROS 2 CDR messages only"
            )
        if expected is not None and c.type_name != expected:
            raise UnsupportedContentError(
                f"{self.path}: topic {topic} holds {c.type_name or 'schemaless messages'}, "
                f"expected {expected}"
            )
        if not known_schema(c.type_name, c.schema_encoding, c.schema_text):
            raise UnsupportedContentError(
                f"{self.path}: topic {topic}: unknown schema {c.type_name!r} "
                f"({c.schema_encoding or 'no encoding'}); its definition is not rtcli's"
            )
        return c

    def _payloads(self, c: _ChannelData, size: int) -> NDArray[np.uint8] | None:
        """(N, size) payloads if every message on `c` has exactly `size` bytes, else None."""
        if np.any(c.length - _MESSAGE_PREFIX != size):
            return None
        return _gather(self._blob, c.start + _MESSAGE_PREFIX, size)

    def _payload(self, c: _ChannelData, i: int) -> bytes:
        lo = int(c.start[i]) + _MESSAGE_PREFIX
        return self._blob[lo : int(c.start[i] + c.length[i])].tobytes()

    def _decode(self, c: _ChannelData, i: int) -> dict[str, Any]:
        try:
            return decode(MSG_DEFS, c.type_name, self._payload(c, i))
        except CdrError as error:
            raise CorruptFileError(
                f"{self.path}: message {i} on {c.topic} is not a valid {c.type_name}: {error}"
            ) from None

    def _fixed(self, c: _ChannelData, layout: FixedLayout) -> NDArray[Any] | None:
        """The structured records of `c` if all messages have `layout`, else None; in a
        file of rtcli's, each record's header stamp must be its log time."""
        payloads = self._payloads(c, layout.size)
        if payloads is None or layout.first_mismatch(payloads) >= 0:
            return None
        records = layout.view(payloads)
        if self._stamped:
            stamped = records["sec"].astype(np.int64) * NS_PER_S + records["nanosec"]
            self._check_stamps(c, stamped)
        return records

    @property
    def _stamped(self) -> bool:
        """Whether headers must hold the log times (see the class's docstring)."""
        return self.strict or "rtcli" in self.metadata

    def _check_stamps(self, c: _ChannelData, stamped: NDArray[np.int64]) -> None:
        wrong = np.flatnonzero(stamped != c.log_time)
        if wrong.size:
            k = int(wrong[0])
            raise CorruptFileError(
                f"{self.path}: message {k} on {c.topic} is stamped {int(stamped[k])} ns but "
                f"logged at {int(c.log_time[k])} ns (in {wrong.size} messages); in a file "
                "of rtcli's the two are the same"
            )

    def _varying(self, c: _ChannelData, what: str) -> UnsupportedContentError:
        return UnsupportedContentError(f"{self.path}: {what} changes between messages on {c.topic}")

    def _messages(self, c: _ChannelData) -> list[dict[str, Any]]:
        """Every message on `c`, decoded one by one (messages of varying layouts)."""
        messages = [self._decode(c, i) for i in range(c.log_time.shape[0])]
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
        return c.log_time.copy(), self._messages(c)

    def flat(self, topic: str, msg_type: FlatType | str | None = None) -> FlatSeries:
        """The messages of a flat type on `topic` (of `msg_type` if given)."""
        expected = msg_type.name if isinstance(msg_type, FlatType) else msg_type
        c = self._channel(topic, expected)
        ftype = FLAT_TYPES.get(c.type_name)
        if ftype is None:
            raise UnsupportedContentError(
                f"{self.path}: topic {topic} holds {c.type_name}, not an rtcli flat type"
            )
        n = c.log_time.shape[0]
        frame_id = self._decode(c, 0)["header"]["frame_id"] if n else ""
        records = self._fixed(c, ros2_types.flat_layout(ftype, frame_id))
        values: dict[str, NDArray[Any]] = {}
        if records is not None or n == 0:
            layout = ros2_types.flat_layout(ftype)
            for name, ftype_name in ftype.fields:
                column = (
                    records[name].copy()
                    if records is not None
                    else np.zeros(0, dtype=layout.dtype[name])
                )
                values[name] = column != 0 if ftype_name == "bool" else column
        else:
            messages = self._messages(c)
            for name, ftype_name in ftype.fields:
                column = np.array([m[name] for m in messages])
                values[name] = column.astype(bool if ftype_name == "bool" else column.dtype)
        return FlatSeries(c.type_name, c.log_time.copy(), values)

    def joint_states(self, topic: str) -> JointStates:
        """The JointState messages on `topic`; the names must be the same in every message."""
        c = self._channel(topic, "sensor_msgs/msg/JointState")
        n = c.log_time.shape[0]
        if n == 0:
            empty = np.zeros((0, 0))
            return JointStates(c.log_time.copy(), (), empty, empty, empty)
        first = self._decode(c, 0)
        names = tuple(first["name"])
        counts = (len(first["position"]), len(first["velocity"]), len(first["effort"]))
        layout = ros2_types.joint_state_layout(names, counts, first["header"]["frame_id"])
        records = self._fixed(c, layout)
        arrays: list[NDArray[np.float64]] = []
        if records is not None:
            for key, count in zip(("position", "velocity", "effort"), counts, strict=True):
                arrays.append(records[key].copy() if count else np.zeros((n, 0)))
        else:
            messages = self._messages(c)
            if any(tuple(m["name"]) != names for m in messages):
                raise self._varying(c, "the list of joint names")
            for key in ("position", "velocity", "effort"):
                if len({len(m[key]) for m in messages}) != 1:
                    raise self._varying(c, f"the length of {key}")
                arrays.append(np.array([m[key] for m in messages], dtype=np.float64))
        return JointStates(c.log_time.copy(), names, *arrays)

    def wrenches(self, topic: str) -> Wrenches:
        """The WrenchStamped messages on `topic`."""
        c = self._channel(topic, "geometry_msgs/msg/WrenchStamped")
        n = c.log_time.shape[0]
        if n == 0:
            return Wrenches(c.log_time.copy(), "", np.zeros((0, 3)), np.zeros((0, 3)))
        frame_id: str = self._decode(c, 0)["header"]["frame_id"]
        records = self._fixed(c, ros2_types.wrench_layout(frame_id))
        if records is not None:
            force, torque = records["force"].copy(), records["torque"].copy()
        else:
            messages = self._messages(c)
            if any(m["header"]["frame_id"] != frame_id for m in messages):
                raise self._varying(c, "frame_id")
            xyz = ("x", "y", "z")
            force = np.array([[m["wrench"]["force"][k] for k in xyz] for m in messages])
            torque = np.array([[m["wrench"]["torque"][k] for k in xyz] for m in messages])
        return Wrenches(c.log_time.copy(), frame_id, force, torque)

    def joint_trajectory(self, topic: str) -> JointTrajectory:
        """The one JointTrajectory message on `topic` (its points decoded all at once when
        they share one layout, as rtcli writes them)."""
        c = self._channel(topic, "trajectory_msgs/msg/JointTrajectory")
        if c.log_time.shape[0] != 1:
            raise UnsupportedContentError(
                f"{self.path}: topic {topic} holds {c.log_time.shape[0]} trajectories, expected one"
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
