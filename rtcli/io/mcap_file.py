"""MCAP files in and out: the one module that knows the container.

Every file rtcli writes has header profile ``ros2``; every channel is CDR with a ``ros2msg``
schema (see `rtcli.io.ros2_types`). Log time = publish time = simulated time in ns; sequence
numbers run 0..N-1 per channel. Messages of all channels are merged in log-time order into
zstd chunks with message indexes, followed by metadata, attachments and a summary (schemas,
channels, statistics, chunk/attachment/metadata indexes, summary offsets), with every CRC
(data section, chunks, attachments, summary) filled in. No wall clock: same inputs, same bytes.

Fixed-layout messages (flat types, JointState with fixed names, WrenchStamped) are encoded and
decoded for all samples at once with numpy; the container is written and parsed here too,
so that one pass validates every CRC and every record bound and no exception of a library
reaches the user: every read failure is an `McapFileError` naming the file.
"""

from __future__ import annotations

import itertools
import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rtcli import __version__
from rtcli.core.errors import InvalidInputError
from rtcli.io import ros2_types
from rtcli.io.atomic import check_target, write_atomically
from rtcli.io.cdr import CdrError, FixedLayout, decode, encode
from rtcli.io.ros2_types import FLAT_TYPES, MSG_DEFS, FlatType, known_schema, schema_text

MAGIC = b"\x89MCAP0\r\n"
LIBRARY = f"rtcli/{__version__}"
PROFILE = "ros2"
NS_PER_S = 1_000_000_000

_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_MESSAGE_INDEX, _CHUNK_INDEX, _ATTACHMENT, _ATTACHMENT_INDEX = 0x07, 0x08, 0x09, 0x0A
_STATISTICS, _METADATA, _METADATA_INDEX, _SUMMARY_OFFSET, _DATA_END = 0x0B, 0x0C, 0x0D, 0x0E, 0x0F
_FOOTER_SIZE = 1 + 8 + 20  # opcode, length, summary_start, summary_offset_start, summary_crc
_MESSAGE_PREFIX = 1 + 8 + 22  # opcode, length, channel, sequence, log and publish time

_MESSAGE_HEADER = np.dtype(
    [
        ("opcode", "u1"),
        ("length", "<u8"),
        ("channel", "<u2"),
        ("sequence", "<u4"),
        ("log_time", "<u8"),
        ("publish_time", "<u8"),
    ]
)
_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])
_MAX_T_NS = (2**31 - 1) * NS_PER_S  # header stamps hold int32 seconds
_MAX_CHUNK = 1 << 32  # bytes: a larger uncompressed chunk is taken for a damaged size field


class McapFileError(InvalidInputError):
    """An MCAP file cannot be read or written as rtcli needs (exit 1)."""


class CorruptFileError(McapFileError):
    """Not an MCAP file, truncated, or damaged (a CRC or a record bound does not hold)."""


class UnsupportedContentError(McapFileError):
    """A valid MCAP file whose content rtcli does not read (encoding, schema, type)."""


class TopicNotFoundError(McapFileError):
    """The file has no such topic."""


# --- record encoding --------------------------------------------------------------------------


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def _string(value: str) -> bytes:
    data = value.encode("utf-8")
    return struct.pack("<I", len(data)) + data


def _string_map(values: Mapping[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in values.items())
    return struct.pack("<I", len(body)) + body


def _id_map(values: Mapping[int, int]) -> bytes:
    body = b"".join(struct.pack("<HQ", k, v) for k, v in values.items())
    return struct.pack("<I", len(body)) + body


def _compress(data: bytes, compression: str) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdCompressor(level=3).compress(data)
    if compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        compressed: bytes = lz4.frame.compress(data)
        return compressed
    return data


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "zstd":
        import zstandard

        if zstandard.frame_content_size(data) not in (-1, size):
            raise ValueError("a zstd frame's size differs from its chunk's")
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        out: bytes = lz4.frame.decompress(data)
        return out
    if compression == "":
        return data
    raise ValueError(f"unsupported chunk compression {compression!r}")


# --- writing ----------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _PendingChannel:
    topic: str
    type_name: str
    log_time: NDArray[np.int64]
    fixed: NDArray[np.uint8] | None  # (N, size) payloads of one layout
    variable: tuple[bytes, ...] = ()

    @property
    def count(self) -> int:
        return int(self.log_time.shape[0])


def _times(t_ns: ArrayLike, what: str) -> NDArray[np.int64]:
    t = np.asarray(t_ns)
    if t.ndim != 1 or not (np.issubdtype(t.dtype, np.integer) or t.size == 0):
        raise ValueError(f"{what}: t_ns must be a 1-D integer array (ns), got {t.dtype} {t.shape}")
    t = t.astype(np.int64)
    if t.size and (t.min() < 0 or t.max() > _MAX_T_NS):
        raise ValueError(f"{what}: times must lie in 0 .. {_MAX_T_NS} ns")
    if np.any(np.diff(t) < 0):
        raise ValueError(f"{what}: times must not decrease")
    return t


def _matrix(values: ArrayLike, shape: tuple[int, int], what: str) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"{what}: expected shape {shape}, got {array.shape}")
    return array


def _stamp(records: NDArray[Any], t: NDArray[np.int64]) -> None:
    records["sec"] = t // NS_PER_S
    records["nanosec"] = t % NS_PER_S


def _merge_messages(
    channels: Sequence[_PendingChannel], chunk_size: int
) -> tuple[NDArray[np.uint8], dict[str, NDArray[Any]]]:
    """All message records in (log time, channel, sequence) order, as one byte stream.

    Returns the stream and, per record in stream order: its start offset, channel id,
    log time and the chunk it belongs to.
    """
    ids = np.arange(1, len(channels) + 1)
    counts = np.array([c.count for c in channels], dtype=np.int64)
    sizes = [
        np.full(c.count, c.fixed.shape[1], dtype=np.int64)
        if c.fixed is not None
        else np.array([len(p) for p in c.variable], dtype=np.int64)
        for c in channels
    ]
    log_time = np.concatenate([c.log_time for c in channels])
    channel = np.repeat(ids, counts)
    sequence = np.concatenate([np.arange(c.count, dtype=np.int64) for c in channels])
    length = np.concatenate(sizes) + _MESSAGE_PREFIX
    order = np.lexsort((sequence, channel, log_time))
    start_sorted = np.concatenate([[0], np.cumsum(length[order])[:-1]]).astype(np.int64)
    start = np.empty_like(start_sorted)
    start[order] = start_sorted
    stream = np.empty(int(length.sum()), dtype=np.uint8)

    first = 0
    for cid, c in zip(ids, channels, strict=True):
        part = slice(first, first + c.count)
        first += c.count
        header = np.empty(c.count, dtype=_MESSAGE_HEADER)
        header["opcode"] = _MESSAGE
        header["length"] = length[part] - 9
        header["channel"] = cid
        header["sequence"] = sequence[part]
        header["log_time"] = c.log_time
        header["publish_time"] = c.log_time
        head = header.view(np.uint8).reshape(c.count, _MESSAGE_PREFIX)
        if c.fixed is not None:
            records = np.concatenate([head, c.fixed], axis=1)
            width = records.shape[1]
            stream[start[part][:, None] + np.arange(width)] = records
        else:
            for row, offset, payload in zip(head, start[part], c.variable, strict=True):
                stream[offset : offset + _MESSAGE_PREFIX] = row
                stream[offset + _MESSAGE_PREFIX : offset + _MESSAGE_PREFIX + len(payload)] = (
                    np.frombuffer(payload, dtype=np.uint8)
                )
    _, chunk = np.unique(start_sorted // chunk_size, return_inverse=True)
    per_record = {
        "start": start_sorted,
        "channel": channel[order],
        "log_time": log_time[order],
        "chunk": chunk.reshape(-1),
    }
    return stream, per_record


class McapOutput:
    """Write one MCAP file atomically: ``with McapOutput(path, force=False) as out: ...``.

    Messages are collected in memory; when the ``with`` block ends without an exception the
    file is written to a temporary file in the target folder and renamed into place. On any
    exception (Ctrl-C included) nothing is written and an existing target is left untouched.
    An existing target is refused unless `force`.
    """

    def __init__(
        self,
        path: Path,
        *,
        force: bool = False,
        compression: str = "zstd",
        chunk_size: int = 1 << 20,
    ) -> None:
        if compression not in ("zstd", "lz4", ""):
            raise ValueError(f"compression must be 'zstd', 'lz4' or '', got {compression!r}")
        self.path = Path(path)
        self.force = force
        self._compression = compression
        self._chunk_size = chunk_size
        self._channels: list[_PendingChannel] = []
        self._metadata: list[tuple[str, dict[str, str]]] = []
        self._attachments: list[tuple[str, str, bytes]] = []

    def __enter__(self) -> McapOutput:
        self._check_target()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self._commit(self.to_bytes())

    def _check_target(self) -> None:
        check_target(self.path, self.force)

    def _commit(self, data: bytes) -> None:
        write_atomically(self.path, data, self.force)

    # -- content ------------------------------------------------------------------------------

    def _add(self, channel: _PendingChannel) -> None:
        if not channel.topic.startswith("/"):
            raise ValueError(f"topic {channel.topic!r} must start with '/'")
        if any(c.topic == channel.topic for c in self._channels):
            raise ValueError(f"topic {channel.topic} is written twice")
        self._channels.append(channel)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """A metadata record: a name and string key/value pairs (order kept)."""
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in data.items()):
            raise ValueError(f"metadata {name!r}: keys and values must be strings")
        self._metadata.append((name, dict(data)))

    def add_attachment(self, name: str, media_type: str, data: bytes) -> None:
        """An attachment (log and create time 0, so that the bytes stay deterministic)."""
        self._attachments.append((name, media_type, bytes(data)))

    def write_flat(
        self,
        topic: str,
        msg_type: FlatType | str,
        t_ns: ArrayLike,
        values: ArrayLike | Mapping[str, ArrayLike],
    ) -> None:
        """N messages of a flat type: `t_ns` (N,) int ns; `values` (N, fields) or {field: (N,)}."""
        ftype = FLAT_TYPES[msg_type] if isinstance(msg_type, str) else msg_type
        t = _times(t_ns, topic)
        n = t.shape[0]
        if isinstance(values, Mapping):
            if set(values) != set(ftype.field_names):
                raise ValueError(
                    f"{topic}: fields {sorted(values)} differ from {ftype.name}'s "
                    f"{list(ftype.field_names)}"
                )
            columns = [np.asarray(values[f]) for f in ftype.field_names]
            if any(c.shape != (n,) for c in columns):
                raise ValueError(f"{topic}: every field must have shape ({n},)")
        else:
            matrix = np.asarray(values)
            if matrix.shape != (n, len(ftype.fields)):
                raise ValueError(
                    f"{topic}: expected values of shape {(n, len(ftype.fields))}, "
                    f"got {matrix.shape}"
                )
            columns = list(matrix.T)
        layout = ros2_types.flat_layout(ftype)

        def fill(records: NDArray[Any]) -> None:
            _stamp(records, t)
            for (name, ftype_name), column in zip(ftype.fields, columns, strict=True):
                if ftype_name == "bool":
                    records[name] = np.asarray(column) != 0
                elif ftype_name.startswith(("float", "double")):
                    records[name] = column
                else:
                    cast = np.asarray(column).astype(records.dtype[name])
                    if not np.array_equal(cast, column):
                        raise ValueError(f"{topic}: field {name} does not fit {ftype_name}")
                    records[name] = cast

        self._add(_PendingChannel(topic, ftype.name, t, layout.encode(n, fill)))

    def write_joint_states(
        self,
        topic: str,
        t_ns: ArrayLike,
        names: Sequence[str],
        *,
        position: ArrayLike,
        velocity: ArrayLike,
        effort: ArrayLike | None = None,
    ) -> None:
        """N JointState messages; arrays (N, len(names)); effort None -> empty effort arrays."""
        t = _times(t_ns, topic)
        shape = (t.shape[0], len(names))
        q = _matrix(position, shape, f"{topic} position")
        dq = _matrix(velocity, shape, f"{topic} velocity")
        tau = None if effort is None else _matrix(effort, shape, f"{topic} effort")
        counts = (len(names), len(names), 0 if tau is None else len(names))
        layout = ros2_types.joint_state_layout(tuple(names), counts)

        def fill(records: NDArray[Any]) -> None:
            _stamp(records, t)
            records["position"] = q
            records["velocity"] = dq
            if tau is not None:
                records["effort"] = tau

        self._add(
            _PendingChannel(topic, "sensor_msgs/msg/JointState", t, layout.encode(t.shape[0], fill))
        )

    def write_wrench(
        self, topic: str, t_ns: ArrayLike, frame_id: str, force: ArrayLike, torque: ArrayLike
    ) -> None:
        """N WrenchStamped messages: force (N, 3) in N, torque (N, 3) in N m."""
        t = _times(t_ns, topic)
        f = _matrix(force, (t.shape[0], 3), f"{topic} force")
        m = _matrix(torque, (t.shape[0], 3), f"{topic} torque")
        layout = ros2_types.wrench_layout(frame_id)

        def fill(records: NDArray[Any]) -> None:
            _stamp(records, t)
            records["force"] = f
            records["torque"] = m

        self._add(
            _PendingChannel(
                topic, "geometry_msgs/msg/WrenchStamped", t, layout.encode(t.shape[0], fill)
            )
        )

    def write_joint_trajectory(
        self,
        topic: str,
        t_ns: int,
        joint_names: Sequence[str],
        *,
        time_from_start: ArrayLike,
        positions: ArrayLike,
        velocities: ArrayLike,
        accelerations: ArrayLike,
    ) -> None:
        """One JointTrajectory message stamped `t_ns`: M points, arrays (M, len(joint_names)).

        `time_from_start` (M,) in s, stored rounded to whole ns.
        """
        t = _times([t_ns], topic)
        tfs = np.asarray(time_from_start, dtype=np.float64)
        if tfs.ndim != 1:
            raise ValueError(f"{topic}: time_from_start must be 1-D (s)")
        shape = (tfs.shape[0], len(joint_names))
        q = _matrix(positions, shape, f"{topic} positions")
        dq = _matrix(velocities, shape, f"{topic} velocities")
        ddq = _matrix(accelerations, shape, f"{topic} accelerations")
        tfs_ns = np.round(tfs * NS_PER_S).astype(np.int64)
        if tfs_ns.size and (tfs_ns.min() < 0 or tfs_ns.max() > _MAX_T_NS):
            raise ValueError(f"{topic}: time_from_start must lie in 0 .. 2^31 s")
        empty = np.zeros(0)
        message = {
            "header": {
                "stamp": {"sec": int(t[0] // NS_PER_S), "nanosec": int(t[0] % NS_PER_S)},
                "frame_id": "",
            },
            "joint_names": list(joint_names),
            "points": [
                {
                    "positions": q[i],
                    "velocities": dq[i],
                    "accelerations": ddq[i],
                    "effort": empty,
                    "time_from_start": {
                        "sec": int(tfs_ns[i] // NS_PER_S),
                        "nanosec": int(tfs_ns[i] % NS_PER_S),
                    },
                }
                for i in range(shape[0])
            ],
        }
        payload = encode(MSG_DEFS, "trajectory_msgs/msg/JointTrajectory", message)
        self._add(
            _PendingChannel(topic, "trajectory_msgs/msg/JointTrajectory", t, None, (payload,))
        )

    # -- serialisation -------------------------------------------------------------------------

    def to_bytes(self) -> bytes:
        """The whole MCAP file (what `__exit__` writes)."""
        sink = _Sink()
        sink.put(MAGIC)
        sink.put(_record(_HEADER, _string(PROFILE) + _string(LIBRARY)))
        schema_ids: dict[str, int] = {}
        schema_records: list[bytes] = []
        for c in self._channels:
            if c.type_name not in schema_ids:
                schema_ids[c.type_name] = len(schema_ids) + 1
                text = schema_text(c.type_name).encode("utf-8")
                body = struct.pack("<H", schema_ids[c.type_name]) + _string(c.type_name)
                body += _string("ros2msg") + struct.pack("<I", len(text)) + text
                schema_records.append(_record(_SCHEMA, body))
        channel_records = [
            _record(
                _CHANNEL,
                struct.pack("<HH", cid, schema_ids[c.type_name])
                + _string(c.topic)
                + _string("cdr")
                + _string_map({}),
            )
            for cid, c in enumerate(self._channels, start=1)
        ]
        for rec in schema_records + channel_records:
            sink.put(rec)
        chunk_indexes = self._put_chunks(sink)
        metadata_indexes = []
        for name, pairs in self._metadata:
            rec = _record(_METADATA, _string(name) + _string_map(pairs))
            start = sink.put(rec)
            index = struct.pack("<QQ", start, len(rec)) + _string(name)
            metadata_indexes.append(_record(_METADATA_INDEX, index))
        attachment_indexes = []
        for name, media_type, data in self._attachments:
            body = struct.pack("<QQ", 0, 0) + _string(name) + _string(media_type)
            body += struct.pack("<Q", len(data)) + data
            rec = _record(_ATTACHMENT, body + struct.pack("<I", zlib.crc32(body)))
            start = sink.put(rec)
            index = struct.pack("<QQQQQ", start, len(rec), 0, 0, len(data))
            attachment_indexes.append(
                _record(_ATTACHMENT_INDEX, index + _string(name) + _string(media_type))
            )
        sink.put(_record(_DATA_END, struct.pack("<I", sink.crc)))

        summary_start = sink.offset
        sink.crc = 0
        groups = [
            (_SCHEMA, schema_records),
            (_CHANNEL, channel_records),
            (_STATISTICS, [_record(_STATISTICS, self._statistics(len(chunk_indexes)))]),
            (_CHUNK_INDEX, chunk_indexes),
            (_ATTACHMENT_INDEX, attachment_indexes),
            (_METADATA_INDEX, metadata_indexes),
        ]
        summary_offsets = []
        for opcode, records in groups:
            if records:
                start = sink.offset
                for rec in records:
                    sink.put(rec)
                group = struct.pack("<BQQ", opcode, start, sink.offset - start)
                summary_offsets.append(_record(_SUMMARY_OFFSET, group))
        summary_offset_start = sink.offset
        for rec in summary_offsets:
            sink.put(rec)
        sink.put(struct.pack("<BQQQ", _FOOTER, 20, summary_start, summary_offset_start))
        sink.put(struct.pack("<I", sink.crc) + MAGIC)
        return b"".join(sink.parts)

    def _statistics(self, chunk_count: int) -> bytes:
        counts = {cid: c.count for cid, c in enumerate(self._channels, start=1)}
        times = [c.log_time for c in self._channels if c.count]
        first = int(min(t[0] for t in times)) if times else 0
        last = int(max(t[-1] for t in times)) if times else 0
        body = struct.pack(
            "<QHIIII",
            sum(counts.values()),
            len({c.type_name for c in self._channels}),
            len(self._channels),
            len(self._attachments),
            len(self._metadata),
            chunk_count,
        )
        return body + struct.pack("<QQ", first, last) + _id_map(counts)

    def _put_chunks(self, sink: _Sink) -> list[bytes]:
        """Chunks of message records, each followed by its message indexes; their indexes."""
        if sum(c.count for c in self._channels) == 0:
            return []
        stream, rec = _merge_messages(self._channels, self._chunk_size)
        ends = np.concatenate([rec["start"][1:], [stream.shape[0]]])
        chunk_indexes = []
        bounds = np.searchsorted(rec["chunk"], np.arange(int(rec["chunk"][-1]) + 2))
        for first, last in itertools.pairwise(bounds.tolist()):
            members = np.arange(first, last)
            lo, hi = int(rec["start"][members[0]]), int(ends[members[-1]])
            data = stream[lo:hi].tobytes()
            t = rec["log_time"][members]
            t0, t1 = int(t.min()), int(t.max())
            compressed = _compress(data, self._compression)
            body = struct.pack("<QQQI", t0, t1, len(data), zlib.crc32(data))
            body += _string(self._compression) + struct.pack("<Q", len(compressed)) + compressed
            chunk_record = _record(_CHUNK, body)
            chunk_start = sink.put(chunk_record)
            index_start = sink.offset
            index_offsets: dict[int, int] = {}
            channel = rec["channel"][members]
            for cid in np.unique(channel):
                mine = members[channel == cid]
                entries = np.empty(mine.shape[0], dtype=_INDEX_ENTRY)
                entries["log_time"] = rec["log_time"][mine]
                entries["offset"] = rec["start"][mine] - lo
                raw = entries.tobytes()
                index_offsets[int(cid)] = sink.put(
                    _record(_MESSAGE_INDEX, struct.pack("<HI", cid, len(raw)) + raw)
                )
            index = struct.pack("<QQQQ", t0, t1, chunk_start, len(chunk_record))
            index += _id_map(index_offsets) + struct.pack("<Q", sink.offset - index_start)
            index += _string(self._compression) + struct.pack("<QQ", len(compressed), len(data))
            chunk_indexes.append(_record(_CHUNK_INDEX, index))
        return chunk_indexes


class _Sink:
    """Bytes being written: the parts, the running offset and a running CRC-32."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.offset = 0
        self.crc = 0

    def put(self, data: bytes) -> int:
        """Append `data`; returns its offset in the file."""
        start = self.offset
        self.parts.append(data)
        self.offset += len(data)
        self.crc = zlib.crc32(data, self.crc)
        return start


# --- reading ----------------------------------------------------------------------------------


class _Cursor:
    """Bounds-checked little-endian reads within data[pos:end]."""

    def __init__(self, data: bytes, pos: int, end: int) -> None:
        self.data, self.pos, self.end = data, pos, end

    def take(self, size: int) -> int:
        start = self.pos
        if size < 0 or start + size > self.end:
            raise ValueError(f"a field at byte {start} runs past the end of its record")
        self.pos = start + size
        return start

    def unpack(self, fmt: str) -> tuple[Any, ...]:
        return struct.unpack_from(fmt, self.data, self.take(struct.calcsize(fmt)))

    def u16(self) -> int:
        value: int = self.unpack("<H")[0]
        return value

    def u32(self) -> int:
        value: int = self.unpack("<I")[0]
        return value

    def u64(self) -> int:
        value: int = self.unpack("<Q")[0]
        return value

    def raw(self, size: int) -> bytes:
        start = self.take(size)
        return self.data[start : start + size]

    def string(self) -> str:
        return self.raw(self.u32()).decode("utf-8")

    def string_map(self) -> dict[str, str]:
        size = self.u32()
        inner = _Cursor(self.data, self.take(size), self.pos)
        out: dict[str, str] = {}
        while inner.pos < inner.end:
            key = inner.string()
            out[key] = inner.string()
        return out


def _walk(data: bytes, pos: int, end: int) -> list[tuple[int, int, int]]:
    """The records in data[pos:end] as (opcode, record start, record end); must tile exactly."""
    records = []
    while pos < end:
        if pos + 9 > end:
            raise ValueError(f"a record header at byte {pos} runs past the end")
        opcode, length = struct.unpack_from("<BQ", data, pos)
        stop = pos + 9 + length
        if stop > end:
            raise ValueError(f"record (opcode 0x{opcode:02x}) at byte {pos} runs past the end")
        records.append((opcode, pos, stop))
        pos = stop
    return records


@dataclass(frozen=True)
class TopicInfo:
    """One channel: topic, message type, encoding, message count and first/last log time (ns)."""

    topic: str
    type_name: str
    message_encoding: str
    count: int
    start_ns: int | None
    end_ns: int | None


@dataclass(frozen=True)
class Attachment:
    """An attachment record: name, media type and bytes."""

    name: str
    media_type: str
    data: bytes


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
    """A validated MCAP file: topics, metadata, attachments and typed accessors."""

    path: Path
    profile: str
    library: str
    topics: tuple[TopicInfo, ...]
    metadata: Mapping[str, Mapping[str, str]]
    attachments: Mapping[str, Attachment]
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

    def _channel(self, topic: str, expected: str | None = None) -> _ChannelData:
        found = [c for c in self._channels if c.topic == topic]
        if not found:
            have = ", ".join(sorted({c.topic for c in self._channels})) or "none"
            raise TopicNotFoundError(f"{self.path}: no topic {topic} (topics: {have})")
        if len(found) > 1:
            raise UnsupportedContentError(f"{self.path}: topic {topic} is on {len(found)} channels")
        c = found[0]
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
        index = (c.start + _MESSAGE_PREFIX)[:, None] + np.arange(size)
        payloads: NDArray[np.uint8] = self._blob[index]
        return payloads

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
        """The structured records of `c` if all messages have `layout`, else None."""
        payloads = self._payloads(c, layout.size)
        if payloads is None or layout.first_mismatch(payloads) >= 0:
            return None
        return layout.view(payloads)

    def _varying(self, c: _ChannelData, what: str) -> UnsupportedContentError:
        return UnsupportedContentError(f"{self.path}: {what} changes between messages on {c.topic}")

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
            messages = [self._decode(c, i) for i in range(n)]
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
            messages = [self._decode(c, i) for i in range(n)]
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
            messages = [self._decode(c, i) for i in range(n)]
            if any(m["header"]["frame_id"] != frame_id for m in messages):
                raise self._varying(c, "frame_id")
            xyz = ("x", "y", "z")
            force = np.array([[m["wrench"]["force"][k] for k in xyz] for m in messages])
            torque = np.array([[m["wrench"]["torque"][k] for k in xyz] for m in messages])
        return Wrenches(c.log_time.copy(), frame_id, force, torque)

    def joint_trajectory(self, topic: str) -> JointTrajectory:
        """The one JointTrajectory message on `topic`."""
        c = self._channel(topic, "trajectory_msgs/msg/JointTrajectory")
        if c.log_time.shape[0] != 1:
            raise UnsupportedContentError(
                f"{self.path}: topic {topic} holds {c.log_time.shape[0]} trajectories, expected one"
            )
        message = self._decode(c, 0)
        points = message["points"]
        names = tuple(message["joint_names"])
        arrays: list[NDArray[np.float64]] = []
        for key in ("positions", "velocities", "accelerations", "effort"):
            lengths = {len(p[key]) for p in points}
            if not lengths <= {0, len(names)} or len(lengths) > 1:
                raise UnsupportedContentError(
                    f"{self.path}: {topic}: {key} of the points do not all have "
                    f"{len(names)} or 0 values"
                )
            width = lengths.pop() if lengths else len(names)
            rows = [p[key] for p in points]
            arrays.append(np.array(rows, dtype=np.float64).reshape(len(points), width))
        tfs = np.array(
            [
                p["time_from_start"]["sec"] * NS_PER_S + p["time_from_start"]["nanosec"]
                for p in points
            ],
            dtype=np.int64,
        )
        stamp = message["header"]["stamp"]
        return JointTrajectory(
            int(c.log_time[0]),
            stamp["sec"] * NS_PER_S + stamp["nanosec"],
            names,
            tfs,
            *arrays,
        )


def _read_bytes(path: Path) -> bytes:
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise McapFileError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise McapFileError(f"{path}: is a folder, not an MCAP file") from None
    except OSError as error:
        raise McapFileError(f"{path}: cannot read: {error.strerror or error}") from None


def read_mcap(path: Path, *, known_types_only: bool = True) -> McapContents:
    """Read and validate a whole MCAP file.

    Checks both magics, that the records tile the file, every CRC present (data section,
    chunks, attachments, summary; in a file rtcli wrote all must be present), and, unless
    `known_types_only` is False, that the profile is ``ros2`` and every channel is CDR with a
    schema rtcli defines. Every failure raises an `McapFileError` naming the file.
    """
    return parse_mcap(_read_bytes(path), Path(path), known_types_only=known_types_only)


def parse_mcap(data: bytes, path: Path, *, known_types_only: bool = True) -> McapContents:
    """`read_mcap` on bytes already read; `path` names the source in messages."""
    try:
        contents = _parse(path, data)
    except McapFileError:
        raise
    except Exception as error:  # any library or parsing failure is a damaged file
        raise CorruptFileError(
            f"{path}: damaged MCAP file ({error or type(error).__name__})"
        ) from None
    if known_types_only:
        _check_known(contents)
    return contents


def _check_known(contents: McapContents) -> None:
    path = contents.path
    if contents.profile != PROFILE:
        raise UnsupportedContentError(
            f"{path}: not a ROS 2 MCAP file (profile {contents.profile!r}, "
            f"written by {contents.library!r}); rtcli reads ROS 2 CDR messages only"
        )
    for c in contents._channels:
        contents._channel(c.topic)


def _corrupt(path: Path, what: str) -> CorruptFileError:
    return CorruptFileError(f"{path}: damaged MCAP file: {what}")


def _parse(path: Path, data: bytes) -> McapContents:
    n = len(data)
    if n == 0:
        raise CorruptFileError(f"{path}: empty file, not an MCAP file")
    if not data.startswith(MAGIC[: min(n, len(MAGIC))]):
        raise CorruptFileError(f"{path}: not an MCAP file (no MCAP magic at its start)")
    footer_pos = n - len(MAGIC) - _FOOTER_SIZE
    if footer_pos < len(MAGIC) or data[-len(MAGIC) :] != MAGIC:
        raise CorruptFileError(
            f"{path}: truncated or unfinished MCAP file (no MCAP magic at its end)"
        )
    opcode, length, summary_start, _, summary_crc = struct.unpack_from("<BQQQI", data, footer_pos)
    if opcode != _FOOTER or length != 20:
        raise _corrupt(path, "no footer record before the end magic")

    records = _walk(data, len(MAGIC), footer_pos)
    ends = [i for i, r in enumerate(records) if r[0] == _DATA_END]
    if not ends:
        raise _corrupt(path, "no DataEnd record")
    _, data_end_pos, data_end_stop = records[ends[0]]
    if data_end_stop - data_end_pos < 13 or not records or records[0][0] != _HEADER:
        raise _corrupt(path, "bad Header or DataEnd record")
    cursor = _Cursor(data, records[0][1] + 9, records[0][2])
    profile, library = cursor.string(), cursor.string()
    ours = library.startswith("rtcli/")

    (data_crc,) = struct.unpack_from("<I", data, data_end_pos + 9)
    if data_crc != 0 and zlib.crc32(memoryview(data)[:data_end_pos]) != data_crc:
        raise _corrupt(path, "the data section CRC does not match")
    if summary_start not in (0, data_end_stop) or (
        summary_start == 0 and ends[0] != len(records) - 1
    ):
        raise _corrupt(path, "the footer points to no summary section")
    crc = zlib.crc32(memoryview(data)[data_end_stop : footer_pos + _FOOTER_SIZE - 4])
    if summary_crc not in (0, crc):
        raise _corrupt(path, "the summary CRC does not match")
    if ours and (data_crc == 0 or summary_crc == 0):
        raise _corrupt(path, "a CRC is missing in a file written by rtcli")

    reader = _RecordReader(path, data, strict=ours)
    for opcode, start, stop in records[1 : ends[0]]:
        reader.read(opcode, start, stop, top_level=True)
    for opcode, start, _ in records[ends[0] + 1 :]:
        if opcode == _STATISTICS:
            (message_count,) = struct.unpack_from("<Q", data, start + 9)
            if message_count != len(reader.starts):
                raise _corrupt(
                    path,
                    f"the summary counts {message_count} messages, "
                    f"the data section holds {len(reader.starts)}",
                )
    return reader.contents(profile, library)


class _RecordReader:
    """Collects schemas, channels, messages, metadata and attachments, record by record."""

    def __init__(self, path: Path, data: bytes, strict: bool) -> None:
        self.path, self.data, self.strict = path, data, strict
        self.schemas: dict[int, tuple[str, str, str]] = {}
        self.channels: dict[int, tuple[int, str, str]] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: dict[str, Attachment] = {}
        self.parts: list[bytes] = []
        self.size = 0
        self.starts: list[int] = []
        self.lengths: list[int] = []

    def read(self, opcode: int, start: int, stop: int, top_level: bool) -> None:
        data = self.data if top_level else self.parts[-1]
        base = 0 if top_level else self.size - len(data)
        c = _Cursor(data, start + 9, stop)
        if opcode == _SCHEMA:
            sid, name, encoding = c.u16(), c.string(), c.string()
            schema = (name, encoding, c.raw(c.u32()).decode("utf-8"))
            if sid == 0 or self.schemas.setdefault(sid, schema) != schema:
                raise _corrupt(self.path, f"schema id {sid} is invalid or defined twice")
        elif opcode == _CHANNEL:
            cid, sid, topic, encoding = c.u16(), c.u16(), c.string(), c.string()
            c.string_map()
            if sid != 0 and sid not in self.schemas:
                raise _corrupt(self.path, f"channel {topic} refers to a missing schema {sid}")
            if self.channels.setdefault(cid, (sid, topic, encoding)) != (sid, topic, encoding):
                raise _corrupt(self.path, f"channel id {cid} is defined twice")
        elif opcode == _MESSAGE:
            if stop - start < _MESSAGE_PREFIX:
                raise _corrupt(self.path, f"a message record at byte {start} is too short")
            if top_level:
                self.parts.append(data[start:stop])
                self.starts.append(self.size)
                self.size += stop - start
            else:
                self.starts.append(base + start)
            self.lengths.append(stop - start)
        elif opcode == _CHUNK and top_level:
            self._chunk(c)
        elif opcode == _METADATA and top_level:
            name = c.string()
            self.metadata[name] = c.string_map()
        elif opcode == _ATTACHMENT and top_level:
            c.unpack("<QQ")  # log time, create time
            name, media_type = c.string(), c.string()
            blob = c.raw(c.u64())
            crc = c.u32()
            if (crc != 0 or self.strict) and crc != zlib.crc32(data[start + 9 : c.pos - 4]):
                raise _corrupt(self.path, f"the CRC of attachment {name!r} does not match")
            self.attachments[name] = Attachment(name, media_type, blob)
        elif opcode in (_HEADER, _FOOTER, _DATA_END, _CHUNK):
            raise _corrupt(self.path, f"unexpected record (opcode 0x{opcode:02x}) at byte {start}")

    def _chunk(self, c: _Cursor) -> None:
        _, _, size, crc = c.unpack("<QQQI")
        compression = c.string()
        compressed = c.raw(c.u64())
        if size > _MAX_CHUNK:
            raise _corrupt(self.path, f"a chunk claims an implausible size of {size} bytes")
        records = _decompress(compressed, compression, size)
        if len(records) != size:
            raise _corrupt(self.path, "a chunk does not decompress to its declared size")
        if (crc != 0 or self.strict) and zlib.crc32(records) != crc:
            raise _corrupt(self.path, "a chunk CRC does not match")
        self.parts.append(records)
        self.size += len(records)
        for opcode, start, stop in _walk(records, 0, len(records)):
            self.read(opcode, start, stop, top_level=False)

    def contents(self, profile: str, library: str) -> McapContents:
        blob = np.frombuffer(b"".join(self.parts), dtype=np.uint8)
        starts = np.array(self.starts, dtype=np.int64)
        lengths = np.array(self.lengths, dtype=np.int64)
        header = blob[starts[:, None] + np.arange(_MESSAGE_PREFIX)].reshape(-1)
        header = header.view(_MESSAGE_HEADER)
        if np.any(header["log_time"] >= 2**63):
            raise _corrupt(self.path, "a message has a log time beyond 2^63 ns")
        channel_ids = header["channel"].astype(np.int64)
        unknown = set(np.unique(channel_ids).tolist()) - set(self.channels)
        if unknown:
            raise _corrupt(self.path, f"messages on undefined channel ids {sorted(unknown)}")
        log_time = header["log_time"].astype(np.int64)
        infos: list[TopicInfo] = []
        channels: list[_ChannelData] = []
        for cid, (sid, topic, encoding) in sorted(self.channels.items()):
            mine = np.flatnonzero(channel_ids == cid)
            mine = mine[np.argsort(log_time[mine], kind="stable")]
            name, schema_encoding, text = self.schemas.get(sid, ("", "", ""))
            t = log_time[mine]
            channels.append(
                _ChannelData(
                    topic, name, schema_encoding, text, encoding, starts[mine], lengths[mine], t
                )
            )
            first, last = (int(t[0]), int(t[-1])) if t.size else (None, None)
            infos.append(TopicInfo(topic, name, encoding, int(t.size), first, last))
        return McapContents(
            self.path,
            profile,
            library,
            tuple(infos),
            self.metadata,
            self.attachments,
            blob,
            tuple(channels),
        )
