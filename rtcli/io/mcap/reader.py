"""MCAP files in and out: the one module that knows the container.

Every file rtcli writes has header profile ``ros2``; every channel is CDR with a ``ros2msg``
schema (see `rtcli.io.ros2_types`). Log time = publish time = simulated time in ns; sequence
numbers run 0..N-1 per channel. Messages of all channels are merged in log-time order into
zstd chunks with message indexes, followed by metadata, attachments and a summary (schemas,
channels, statistics, chunk/attachment/metadata indexes, summary offsets), with every CRC
(data section, chunks, attachments, summary) filled in. No wall clock: same inputs, same bytes.

Fixed-layout messages (flat types, JointState with fixed names, WrenchStamped) are encoded a
chunk at a time and decoded for all samples at once with numpy, and so are the points of a
JointTrajectory; the writer streams the file to disk chunk by chunk, never holding it; the
container is written and parsed here too, so that one pass validates every CRC and every
record bound and no exception of a library reaches the user: every read failure is an
`McapFileError` naming the file.

Reading is bounded: the chunks' declared sizes are checked against the limits of
`rtcli.core.limits` before anything is decompressed, decompression never produces more than
a chunk declares, and messages are kept as offsets into one buffer (found at once from a
chunk's message indexes when they tile it, by a walk otherwise), never as an object each.
"""

from __future__ import annotations

import itertools
import struct
import zlib
from array import array
from collections.abc import Callable, Generator, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rtcli import __version__
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import (
    MAX_CHUNK_BYTES,
    MAX_COMPRESSION_RATIO,
    MAX_MCAP_DEFINITIONS,
    MIN_CONTENT_ALLOWANCE,
    content_allowance,
)
from rtcli.io import ros2_types
from rtcli.io.atomic import check_target, write_atomically
from rtcli.io.cdr import CdrError, Columns, FixedLayout, decode, encode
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
_RECORD_HEADER = struct.Struct("<BQ")
_GATHER_BLOCK = 1 << 20
"""Index entries of one gather or scatter (8 MiB of int64): bounds their transient."""
_WINDOW = 1 << 14
"""Messages of the longest channel ordered at once when writing: bounds the writer's
transient to a few MiB beyond one chunk, whatever the file's length."""
_PADDING = 8
"""Bytes after the reader's buffer, so that `_gather` may read whole words past a record."""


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


# --- writing ----------------------------------------------------------------------------------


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


def _header_of(t_ns: int) -> dict[str, Any]:
    """A std_msgs/Header stamped `t_ns`, without a frame."""
    return {"stamp": {"sec": t_ns // NS_PER_S, "nanosec": t_ns % NS_PER_S}, "frame_id": ""}


@dataclass(frozen=True, eq=False)
class _PendingChannel:
    """One channel's messages until the file is written: their log times (N,) ns and either
    a fixed layout with `fill(records, rows)`, which sets the numbers of the messages
    `rows` (a slice) in their structured `records` (encoded chunk by chunk, so that the
    whole stream never exists at once), or the encoded payloads of every message."""

    topic: str
    type_name: str
    log_time: NDArray[np.int64]
    layout: FixedLayout | None = None
    fill: Callable[[NDArray[Any], slice], None] | None = None
    variable: tuple[bytes, ...] = ()

    @property
    def count(self) -> int:
        return int(self.log_time.shape[0])

    def lengths(self, rows: slice) -> NDArray[np.int64]:
        """Message record sizes (prefix and payload) of the messages `rows`, bytes."""
        if self.layout is not None:
            count = len(range(*rows.indices(self.count)))
            return np.full(count, _MESSAGE_PREFIX + self.layout.size, dtype=np.int64)
        sizes = [len(p) for p in self.variable[rows]]
        return np.array(sizes, dtype=np.int64).reshape(-1) + _MESSAGE_PREFIX

    def encoded(self, rows: slice) -> NDArray[np.uint8]:
        """(rows, size) payloads of a fixed layout's messages `rows`."""
        assert self.layout is not None and self.fill is not None
        fill = self.fill
        count = len(range(*rows.indices(self.count)))
        return self.layout.encode(count, lambda records: fill(records, rows))


@dataclass(frozen=True)
class _Records:
    """Message records in file order: channel index (into the writer's channels),
    sequence number, log time (ns), record size and start offset in the data section's
    message stream (bytes), each (R,)."""

    channel: NDArray[np.int64]
    sequence: NDArray[np.int64]
    log_time: NDArray[np.int64]
    length: NDArray[np.int64]
    start: NDArray[np.int64]

    def split(self, edges: Sequence[int]) -> list[_Records]:
        bounds = [0, *edges, self.channel.shape[0]]
        return [
            _Records(*(getattr(self, f.name)[lo:hi] for f in fields(self)))
            for lo, hi in itertools.pairwise(bounds)
        ]

    @staticmethod
    def joined(parts: Sequence[_Records]) -> _Records:
        if len(parts) == 1:
            return parts[0]
        return _Records(
            *(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(_Records))
        )


def _file_order(channels: Sequence[_PendingChannel]) -> Iterator[_Records]:
    """Every message record in file order — by log time, then channel, then sequence —
    window by window (about `_WINDOW` records of the longest channel each, cut between
    log times, so that the order within a window is the file's)."""
    longest = max(channels, key=lambda c: c.count)
    cuts = np.unique(longest.log_time[_WINDOW::_WINDOW])
    bounds = [np.concatenate([[0], np.searchsorted(c.log_time, cuts), [c.count]]) for c in channels]
    offset = 0
    for w in range(cuts.shape[0] + 1):
        parts = []
        for index, (c, b) in enumerate(zip(channels, bounds, strict=True)):
            rows = slice(int(b[w]), int(b[w + 1]))
            sequence = np.arange(rows.start, rows.stop, dtype=np.int64)
            parts.append(
                (np.full(sequence.shape[0], index), sequence, c.log_time[rows], c.lengths(rows))
            )
        channel, sequence, log_time, length = (
            np.concatenate(column) for column in zip(*parts, strict=True)
        )
        if not channel.shape[0]:
            continue
        order = np.lexsort((sequence, channel, log_time))
        length = length[order]
        start = offset + np.concatenate([[0], np.cumsum(length)[:-1]]).astype(np.int64)
        offset += int(length.sum())
        yield _Records(channel[order], sequence[order], log_time[order], length, start)


def _chunks_of(records: Iterator[_Records], chunk_size: int) -> Iterator[_Records]:
    """The records of each chunk, in order: those whose start offsets fall in the same
    `chunk_size` block of the message stream."""
    pending: list[_Records] = []
    pending_block = -1
    for window in records:
        block = window.start // chunk_size
        edges = (np.flatnonzero(np.diff(block)) + 1).tolist()
        for part, first in zip(window.split(edges), [0, *edges], strict=True):
            if int(block[first]) != pending_block and pending:
                yield _Records.joined(pending)
                pending = []
            pending.append(part)
            pending_block = int(block[first])
    if pending:
        yield _Records.joined(pending)


def _chunk_data(channels: Sequence[_PendingChannel], chunk: _Records) -> NDArray[np.uint8]:
    """The message records of one chunk as bytes (its stream from `chunk.start[0]`)."""
    lo = int(chunk.start[0])
    data = np.empty(int(chunk.start[-1] + chunk.length[-1]) - lo, dtype=np.uint8)
    for index in np.unique(chunk.channel).tolist():
        mine = chunk.channel == index
        sequence, start = chunk.sequence[mine], chunk.start[mine] - lo
        header = np.empty(sequence.shape[0], dtype=_MESSAGE_HEADER)
        header["opcode"] = _MESSAGE
        header["length"] = chunk.length[mine] - 9
        header["channel"] = index + 1
        header["sequence"] = sequence
        header["log_time"] = chunk.log_time[mine]
        header["publish_time"] = chunk.log_time[mine]
        _scatter(data, start, header.view(np.uint8).reshape(-1, _MESSAGE_PREFIX))
        c = channels[index]
        rows = slice(int(sequence[0]), int(sequence[-1]) + 1)  # consecutive within a chunk
        if c.layout is not None:
            _scatter(data, start + _MESSAGE_PREFIX, c.encoded(rows))
        else:
            for offset, payload in zip(start.tolist(), c.variable[rows], strict=True):
                data[offset + _MESSAGE_PREFIX : offset + _MESSAGE_PREFIX + len(payload)] = (
                    np.frombuffer(payload, dtype=np.uint8)
                )
    return data


def _scatter(stream: NDArray[np.uint8], starts: NDArray[np.int64], rows: NDArray[np.uint8]) -> None:
    """stream[starts[i] : starts[i] + width] = rows[i] for the (N, width) `rows`, in blocks
    so that the fancy index never outgrows `_GATHER_BLOCK` entries."""
    width = rows.shape[1]
    step = max(1, _GATHER_BLOCK // max(width, 1))
    columns = np.arange(width, dtype=np.int64)
    for lo in range(0, rows.shape[0], step):
        stream[starts[lo : lo + step, None] + columns] = rows[lo : lo + step]


class McapOutput:
    """Write one MCAP file atomically: ``with McapOutput(path, force=False) as out: ...``.

    The arrays given to the ``write_*`` methods are kept, not copied, and encoded when the
    ``with`` block ends without an exception (do not change them before): then the file
    is written, a chunk at a time, to a temporary file in the target folder and renamed
    into place. On any exception (Ctrl-C included) nothing is written and an existing
    target is left untouched. An existing target is refused unless `force`.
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
            self._commit(self._parts())

    def _check_target(self) -> None:
        check_target(self.path, self.force)

    def to_bytes(self) -> bytes:
        """The whole file as bytes, without writing it (what the ``with`` block commits; for
        reading a result back in memory)."""
        return b"".join(self._parts())

    def _commit(self, parts: Iterable[bytes]) -> None:
        write_atomically(self.path, parts, self.force)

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
        for (name, ftype_name), column in zip(ftype.fields, columns, strict=True):
            integer = ftype_name != "bool" and not ftype_name.startswith(("float", "double"))
            if integer and not np.array_equal(column.astype(layout.dtype[name]), column):
                raise ValueError(f"{topic}: field {name} does not fit {ftype_name}")

        def fill(records: NDArray[Any], rows: slice) -> None:
            _stamp(records, t[rows])
            for (name, ftype_name), column in zip(ftype.fields, columns, strict=True):
                if ftype_name == "bool":
                    records[name] = column[rows] != 0
                else:
                    records[name] = column[rows]

        self._add(_PendingChannel(topic, ftype.name, t, layout, fill))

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

        def fill(records: NDArray[Any], rows: slice) -> None:
            _stamp(records, t[rows])
            records["position"] = q[rows]
            records["velocity"] = dq[rows]
            if tau is not None:
                records["effort"] = tau[rows]

        self._add(_PendingChannel(topic, "sensor_msgs/msg/JointState", t, layout, fill))

    def write_wrench(
        self, topic: str, t_ns: ArrayLike, frame_id: str, force: ArrayLike, torque: ArrayLike
    ) -> None:
        """N WrenchStamped messages: force (N, 3) in N, torque (N, 3) in N m."""
        t = _times(t_ns, topic)
        f = _matrix(force, (t.shape[0], 3), f"{topic} force")
        m = _matrix(torque, (t.shape[0], 3), f"{topic} torque")
        layout = ros2_types.wrench_layout(frame_id)

        def fill(records: NDArray[Any], rows: slice) -> None:
            _stamp(records, t[rows])
            records["force"] = f[rows]
            records["torque"] = m[rows]

        self._add(_PendingChannel(topic, "geometry_msgs/msg/WrenchStamped", t, layout, fill))

    def write_messages(
        self, topic: str, type_name: str, t_ns: ArrayLike, messages: Sequence[Mapping[str, Any]]
    ) -> None:
        """Messages of any known type, one layout each: `t_ns` (N,) int ns, `messages` (N)
        without their header (stamped with their log time here)."""
        t = _times(t_ns, topic)
        if t.shape[0] != len(messages):
            raise ValueError(f"{topic}: {t.shape[0]} times for {len(messages)} messages")
        payloads = tuple(
            encode(MSG_DEFS, type_name, {"header": _header_of(k), **m})
            for k, m in zip(t.tolist(), messages, strict=True)
        )
        self._add(_PendingChannel(topic, type_name, t, variable=payloads))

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
        points = Columns(
            shape[0],
            {
                "positions": q,
                "velocities": dq,
                "accelerations": ddq,
                "effort": np.zeros((shape[0], 0)),
                "time_from_start": Columns(
                    shape[0], {"sec": tfs_ns // NS_PER_S, "nanosec": tfs_ns % NS_PER_S}
                ),
            },
        )
        message = {
            "header": {
                "stamp": {"sec": int(t[0] // NS_PER_S), "nanosec": int(t[0] % NS_PER_S)},
                "frame_id": "",
            },
            "joint_names": list(joint_names),
            "points": points,
        }
        payload = encode(MSG_DEFS, "trajectory_msgs/msg/JointTrajectory", message)
        self._add(
            _PendingChannel(topic, "trajectory_msgs/msg/JointTrajectory", t, variable=(payload,))
        )

    # -- serialisation -------------------------------------------------------------------------

    def _parts(self) -> Iterator[bytes]:
        """The whole MCAP file (what `__exit__` writes) as the consecutive pieces it is
        made of, each made as it is asked for: the file is written a chunk at a time,
        never held whole."""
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
        chunk_indexes = yield from self._put_chunks(sink)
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
        yield from sink.drain()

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

    def _put_chunks(self, sink: _Sink) -> Generator[bytes, None, list[bytes]]:
        """Chunks of message records, each followed by its message indexes (yielded chunk
        by chunk, with what was put before them); returns their chunk indexes."""
        if sum(c.count for c in self._channels) == 0:
            return []
        chunk_indexes = []
        for chunk in _chunks_of(_file_order(self._channels), self._chunk_size):
            data = _chunk_data(self._channels, chunk).tobytes()
            t0, t1 = int(chunk.log_time.min()), int(chunk.log_time.max())
            compressed = _compress(data, self._compression)
            body = struct.pack("<QQQI", t0, t1, len(data), zlib.crc32(data))
            body += _string(self._compression) + struct.pack("<Q", len(compressed)) + compressed
            chunk_record = _record(_CHUNK, body)
            chunk_start = sink.put(chunk_record)
            index_start = sink.offset
            index_offsets: dict[int, int] = {}
            for index in np.unique(chunk.channel).tolist():
                mine = chunk.channel == index
                entries = np.empty(int(mine.sum()), dtype=_INDEX_ENTRY)
                entries["log_time"] = chunk.log_time[mine]
                entries["offset"] = chunk.start[mine] - chunk.start[0]
                raw = entries.tobytes()
                index_offsets[index + 1] = sink.put(
                    _record(_MESSAGE_INDEX, struct.pack("<HI", index + 1, len(raw)) + raw)
                )
            index = struct.pack("<QQQQ", t0, t1, chunk_start, len(chunk_record))
            index += _id_map(index_offsets) + struct.pack("<Q", sink.offset - index_start)
            index += _string(self._compression) + struct.pack("<QQ", len(compressed), len(data))
            chunk_indexes.append(_record(_CHUNK_INDEX, index))
            yield from sink.drain()
        return chunk_indexes


class _Sink:
    """Bytes being written: the parts not yet drained, the running offset and a running
    CRC-32."""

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

    def drain(self) -> Iterator[bytes]:
        """The parts put since the last drain, in order, forgotten as they go."""
        parts, self.parts = self.parts, []
        yield from parts


# --- reading ----------------------------------------------------------------------------------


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


class _Cursor:
    """Bounds-checked little-endian reads within data[pos:end]."""

    def __init__(self, data: bytes | bytearray, pos: int, end: int) -> None:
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
        return bytes(self.data[start : start + size])

    def span(self, size: int) -> tuple[int, int]:
        """(start, stop) of the next `size` bytes, without copying them."""
        start = self.take(size)
        return start, start + size

    def string(self) -> str:
        return self.raw(self.u32()).decode("utf-8")

    def string_map(self) -> dict[str, str]:
        size = self.u32()
        inner = _Cursor(self.data, self.take(size), self.pos)
        out: dict[str, str] = {}
        while inner.pos < inner.end:
            key = inner.string()
            if key in out:
                raise ValueError(f"the key {key[:40]!r} appears twice in a map")
            out[key] = inner.string()
        return out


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

    Checks both magics, that the records tile the file and each chunk, every CRC present
    (data section, chunks, attachments, summary; in a file rtcli wrote all must be present),
    that the chunks decompress to their declared sizes within the limits of
    `rtcli.core.limits` (checked before anything is decompressed), and, unless
    `known_types_only` is False, that the profile is ``ros2`` and every channel is CDR with a
    schema rtcli defines. Every failure raises an `McapFileError` naming the file. Memory:
    the file, its decompressed chunks, and about 40 bytes per message.
    """
    return parse_mcap(_read_bytes(path), Path(path), known_types_only=known_types_only)


def parse_mcap(data: bytes, path: Path, *, known_types_only: bool = True) -> McapContents:
    """`read_mcap` on bytes already read; `path` names the source in messages."""
    try:
        contents = _Reader(path, data).contents()
    except McapFileError:
        raise
    except MemoryError:
        raise McapFileError(f"{path}: too large to read into memory") from None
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


@dataclass(frozen=True)
class _Chunk:
    """A chunk record: where its compressed bytes are in the file, how they decompress."""

    at: int
    compressed: tuple[int, int]
    size: int
    crc: int
    compression: str


class _Reader:
    """One pass over the file: the top-level records, then every chunk, decompressed into one
    buffer; messages are kept as offsets into it (arrays, not an object per record)."""

    def __init__(self, path: Path, data: bytes) -> None:
        self.path, self.data = path, data
        self.schemas: dict[int, tuple[str, str, str]] = {}
        self.channels: dict[int, tuple[int, str, str]] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: dict[str, Attachment] = {}
        self.definitions = 0
        self.starts = array("q")  # message records in the content buffer
        self.lengths = array("q")
        self.strict = False

    def contents(self) -> McapContents:
        data, path = self.data, self.path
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
        opcode, length, summary_start, _, summary_crc = struct.unpack_from(
            "<BQQQI", data, footer_pos
        )
        if opcode != _FOOTER or length != 20:
            raise _corrupt(path, "no footer record before the end magic")
        opcodes, starts, stops = _walk(data, len(MAGIC), footer_pos)
        ends = [i for i, op in enumerate(opcodes) if op == _DATA_END]
        if not ends:
            raise _corrupt(path, "no DataEnd record")
        data_end = ends[0]
        if stops[data_end] - starts[data_end] < 13 or not opcodes or opcodes[0] != _HEADER:
            raise _corrupt(path, "bad Header or DataEnd record")
        cursor = _Cursor(data, starts[0] + 9, stops[0])
        profile, library = cursor.string(), cursor.string()
        self.strict = library.startswith("rtcli/")

        (data_crc,) = struct.unpack_from("<I", data, starts[data_end] + 9)
        view = memoryview(data)
        if data_crc != 0 and zlib.crc32(view[: starts[data_end]]) != data_crc:
            raise _corrupt(path, "the data section CRC does not match")
        data_end_stop = stops[data_end]
        if summary_start not in (0, data_end_stop) or (
            summary_start == 0 and data_end != len(opcodes) - 1
        ):
            raise _corrupt(path, "the footer points to no summary section")
        crc = zlib.crc32(view[data_end_stop : footer_pos + _FOOTER_SIZE - 4])
        if summary_crc not in (0, crc):
            raise _corrupt(path, "the summary CRC does not match")
        if self.strict and (data_crc == 0 or summary_crc == 0):
            raise _corrupt(path, "a CRC is missing in a file written by rtcli")

        chunks: list[_Chunk] = []
        indexes: list[list[NDArray[np.int64]]] = []  # per chunk: its message indexes' offsets
        top_messages: list[tuple[int, int]] = []
        for i in range(1, data_end):
            opcode, start, stop = opcodes[i], starts[i], stops[i]
            if opcode == _MESSAGE:
                top_messages.append((start, stop))
            elif opcode == _CHUNK:
                chunks.append(self._chunk_header(start, stop))
                indexes.append([])
            elif opcode == _MESSAGE_INDEX and indexes:
                indexes[-1].append(_index_offsets(data, start, stop))
            else:
                self._top_level(opcode, start, stop)
        content = self._content(chunks, indexes, top_messages)
        for opcode, start in zip(opcodes[data_end + 1 :], starts[data_end + 1 :], strict=True):
            if opcode == _STATISTICS:
                (message_count,) = struct.unpack_from("<Q", data, start + 9)
                if message_count != len(self.starts):
                    raise _corrupt(
                        path,
                        f"the summary counts {message_count} messages, "
                        f"the data section holds {len(self.starts)}",
                    )
        container = Container(
            chunks=len(chunks),
            compressions=tuple(sorted({c.compression or "none" for c in chunks})),
            chunk_bytes=sum(c.size for c in chunks),
            unchunked_messages=len(top_messages),
            summary=summary_start != 0,
        )
        return self._collect(profile, library, content, container)

    # -- records -------------------------------------------------------------------------------

    def _definition(self, opcode: int, c: _Cursor) -> None:
        """A schema or channel record (top level or in a chunk)."""
        self.definitions += 1
        if self.definitions > MAX_MCAP_DEFINITIONS:
            raise _corrupt(
                self.path,
                f"more than MAX_MCAP_DEFINITIONS = {MAX_MCAP_DEFINITIONS:,} schema and "
                "channel records",
            )
        if opcode == _SCHEMA:
            sid, name, encoding = c.u16(), c.string(), c.string()
            schema = (name, encoding, c.raw(c.u32()).decode("utf-8"))
            if sid == 0 or self.schemas.setdefault(sid, schema) != schema:
                raise _corrupt(self.path, f"schema id {sid} is invalid or defined twice")
        else:
            cid, sid, topic, encoding = c.u16(), c.u16(), c.string(), c.string()
            c.string_map()
            if sid != 0 and sid not in self.schemas:
                raise _corrupt(self.path, f"channel {topic} refers to a missing schema {sid}")
            if self.channels.setdefault(cid, (sid, topic, encoding)) != (sid, topic, encoding):
                raise _corrupt(self.path, f"channel id {cid} is defined twice")

    def _top_level(self, opcode: int, start: int, stop: int) -> None:
        c = _Cursor(self.data, start + 9, stop)
        if opcode in (_SCHEMA, _CHANNEL):
            self._definition(opcode, c)
        elif opcode == _METADATA:
            name = self._unique(c.string(), self.metadata, "metadata records")
            self.metadata[name] = c.string_map()
        elif opcode == _ATTACHMENT:
            c.unpack("<QQ")  # log time, create time
            name, media_type = c.string(), c.string()
            lo, hi = c.span(c.u64())
            crc = c.u32()
            if (crc != 0 or self.strict) and crc != zlib.crc32(
                memoryview(self.data)[start + 9 : c.pos - 4]
            ):
                raise _corrupt(self.path, f"the CRC of attachment {name[:40]!r} does not match")
            name = self._unique(name, self.attachments, "attachments")
            self.attachments[name] = Attachment(name, media_type, self.data[lo:hi])
        elif opcode in (_HEADER, _FOOTER, _DATA_END) or opcode == 0:
            raise _corrupt(self.path, f"unexpected record (opcode 0x{opcode:02x}) at byte {start}")

    def _unique(self, name: str, taken: Mapping[str, object], what: str) -> str:
        """`name`, or in another tool's file `name (2)`, `name (3)`, ... when it is taken
        (MCAP does not forbid it; in a file of rtcli's it is damage)."""
        if name not in taken:
            return name
        if self.strict:
            raise _corrupt(self.path, f"two {what} are named {name[:40]!r}")
        return next(f"{name} ({k})" for k in itertools.count(2) if f"{name} ({k})" not in taken)

    def _chunk_header(self, start: int, stop: int) -> _Chunk:
        c = _Cursor(self.data, start + 9, stop)
        _, _, size, crc = c.unpack("<QQQI")
        compression = c.string()
        compressed = c.span(c.u64())
        if compression not in ("", "zstd", "lz4"):
            raise UnsupportedContentError(
                f"{self.path}: a chunk is compressed with {compression[:20]!r}; rtcli reads "
                "zstd, lz4 and uncompressed chunks"
            )
        if size > MAX_CHUNK_BYTES:
            raise _corrupt(
                self.path,
                f"a chunk claims {size:,} bytes uncompressed, more than MAX_CHUNK_BYTES = "
                f"{MAX_CHUNK_BYTES:,}",
            )
        return _Chunk(start, compressed, size, crc, compression)

    def _content(
        self,
        chunks: list[_Chunk],
        indexes: list[list[NDArray[np.int64]]],
        top_messages: list[tuple[int, int]],
    ) -> bytearray:
        """One buffer with the message records outside chunks, then every chunk's records;
        its size is checked against the limits before it is allocated."""
        declared = sum(c.size for c in chunks)
        allowance = content_allowance(len(self.data))
        if declared > allowance:
            raise _corrupt(
                self.path,
                f"its chunks claim {declared:,} bytes uncompressed from a file of "
                f"{len(self.data):,}, more than rtcli reads (MAX_COMPRESSION_RATIO = "
                f"{MAX_COMPRESSION_RATIO}× the file, or {MIN_CONTENT_ALLOWANCE >> 20} MiB); "
                "a decompression bomb or a damaged size field",
            )
        outside = sum(stop - start for start, stop in top_messages)
        content = bytearray(outside + declared + _PADDING)
        view = memoryview(content)
        pos = 0
        for start, stop in top_messages:
            if stop - start < _MESSAGE_PREFIX:
                raise _corrupt(self.path, f"a message record at byte {start} is too short")
            view[pos : pos + stop - start] = memoryview(self.data)[start:stop]
            self.starts.append(pos)
            self.lengths.append(stop - start)
            pos += stop - start
        blob = np.frombuffer(content, dtype=np.uint8)
        for chunk, offsets in zip(chunks, indexes, strict=True):
            region = view[pos : pos + chunk.size]
            lo, hi = chunk.compressed
            _decompress_into(region, memoryview(self.data)[lo:hi], chunk.compression)
            if (chunk.crc != 0 or self.strict) and zlib.crc32(region) != chunk.crc:
                raise _corrupt(self.path, f"the CRC of the chunk at byte {chunk.at} does not match")
            if not self._indexed_chunk(blob, pos, chunk.size, offsets):
                self._walk_chunk(content, pos, pos + chunk.size)
            pos += chunk.size
        return content

    def _indexed_chunk(
        self, blob: NDArray[np.uint8], pos: int, size: int, offsets: list[NDArray[np.int64]]
    ) -> bool:
        """The chunk's records found from its message indexes, all at once: true if the
        indexed offsets are message records that tile the chunk exactly (then they are all
        its records); false (walk the chunk) otherwise, e.g. for a chunk with schemas."""
        if not offsets:
            return False
        at = np.sort(np.concatenate(offsets))
        if at.size == 0 or at[0] != 0 or at[-1] >= size:
            return False
        head = _gather(blob, pos + at, 9)
        length = head[:, 1:].copy().view("<u8").reshape(-1)
        ends = at + 9 + length.astype(np.int64)
        if (
            np.any(head[:, 0] != _MESSAGE)
            or np.any(length < _MESSAGE_PREFIX - 9)
            or np.any(length > size)
            or np.any(ends[:-1] != at[1:])
            or ends[-1] != size
        ):
            return False
        self.starts.frombytes((pos + at).tobytes())
        self.lengths.frombytes((ends - at).tobytes())
        return True

    def _walk_chunk(self, content: bytearray, pos: int, end: int) -> None:
        """The records of one chunk: messages noted by offset, schemas and channels read."""
        header = _RECORD_HEADER.unpack_from
        starts, lengths = self.starts, self.lengths
        while pos < end:
            if pos + 9 > end:
                raise ValueError(f"a record header at byte {pos} of a chunk runs past its end")
            opcode, length = header(content, pos)
            stop = pos + 9 + length
            if stop > end:
                raise ValueError(f"a record at byte {pos} of a chunk runs past its end")
            if opcode == _MESSAGE:
                if length < _MESSAGE_PREFIX - 9:
                    raise ValueError(f"a message record at byte {pos} of a chunk is too short")
                starts.append(pos)
                lengths.append(stop - pos)
            elif opcode in (_SCHEMA, _CHANNEL):
                self._definition(opcode, _Cursor(content, pos + 9, stop))
            else:
                raise ValueError(f"a chunk holds a record of opcode 0x{opcode:02x}")
            pos = stop

    # -- messages ------------------------------------------------------------------------------

    def _collect(
        self, profile: str, library: str, content: bytearray, container: Container
    ) -> McapContents:
        """Messages grouped by channel in log-time order, as offsets: about 26 bytes a
        message (48 while several channels are sorted apart), nothing per message else."""
        blob = np.frombuffer(content, dtype=np.uint8)
        starts = np.frombuffer(self.starts, dtype=np.int64)
        lengths = np.frombuffer(self.lengths, dtype=np.int64)
        log_time = _field_at(blob, starts + 15, "<u8")
        if np.any(log_time >= 2**63):
            raise _corrupt(self.path, "a message has a log time beyond 2^63 ns")
        log_time = log_time.view(np.int64)
        channel_ids = _field_at(blob, starts + 9, "<u2")
        unknown = sorted(set(np.unique(channel_ids).tolist()) - set(self.channels))
        if unknown:
            raise _corrupt(self.path, f"messages on undefined channel ids {unknown[:10]}")
        single = bool(np.all(channel_ids == channel_ids[0])) if channel_ids.size else True
        order = None if single else np.argsort(channel_ids, kind="stable")
        sorted_ids = channel_ids if order is None else channel_ids[order]
        infos: list[TopicInfo] = []
        channels: list[_ChannelData] = []
        for cid, (sid, topic, encoding) in sorted(self.channels.items()):
            lo, hi = np.searchsorted(sorted_ids, [cid, cid + 1])
            mine: slice | NDArray[np.int64] = slice(lo, hi) if order is None else order[lo:hi]
            t = log_time[mine]
            if np.any(t[1:] < t[:-1]):
                within = np.argsort(t, kind="stable")
                mine = np.arange(lo, hi)[within] if order is None else order[lo:hi][within]
                t = t[within]
            name, schema_encoding, text = self.schemas.get(sid, ("", "", ""))
            data = _ChannelData(
                topic, name, schema_encoding, text, encoding, starts[mine], lengths[mine], t
            )
            if self.strict:
                self._check_sequence(blob, data)
            channels.append(data)
            first, last = (int(t[0]), int(t[-1])) if t.size else (None, None)
            infos.append(
                TopicInfo(topic, name, encoding, int(t.size), first, last, schema_encoding)
            )
        return McapContents(
            self.path,
            profile,
            library,
            tuple(infos),
            self.metadata,
            self.attachments,
            container,
            self.strict,
            blob,
            tuple(channels),
        )

    def _check_sequence(self, blob: NDArray[np.uint8], c: _ChannelData) -> None:
        """In a file of rtcli's the messages of a channel are numbered 0, 1, 2, ... in
        log-time order (two messages with swapped log times are damage, not data)."""
        sequence = _field_at(blob, c.start + 11, "<u4")
        wrong = np.flatnonzero(sequence != np.arange(sequence.shape[0]))
        if wrong.size:
            k = int(wrong[0])
            raise _corrupt(
                self.path,
                f"message {k} on {c.topic} (in log-time order) has sequence number "
                f"{int(sequence[k])}; rtcli numbers them 0, 1, 2, ... as it logs them",
            )


def _field_at(blob: NDArray[np.uint8], offsets: NDArray[np.int64], dtype: str) -> NDArray[Any]:
    """The little-endian numbers of `dtype` at byte `offsets` of `blob` (unaligned)."""
    size = np.dtype(dtype).itemsize
    view = np.ndarray((blob.shape[0] - size + 1,), dtype=dtype, buffer=blob, strides=(1,))
    return view[offsets]


def _index_offsets(data: bytes, start: int, stop: int) -> NDArray[np.int64]:
    """The message offsets of a MessageIndex record (relative to its chunk)."""
    channel_and_size = struct.Struct("<HI")
    if stop - start < 9 + channel_and_size.size:
        raise ValueError(f"a message index at byte {start} is too short")
    _, size = channel_and_size.unpack_from(data, start + 9)
    if size % _INDEX_ENTRY.itemsize or start + 15 + size != stop:
        raise ValueError(f"the message index at byte {start} does not fill its record")
    entries = np.frombuffer(data, _INDEX_ENTRY, size // _INDEX_ENTRY.itemsize, start + 15)
    return entries["offset"].astype(np.int64)


def _walk(data: bytes, pos: int, end: int) -> tuple[array[int], array[int], array[int]]:
    """The top-level records of data[pos:end] as arrays of opcodes, starts and ends; they
    must tile the range exactly."""
    header = _RECORD_HEADER.unpack_from
    opcodes, starts, stops = array("B"), array("q"), array("q")
    while pos < end:
        if pos + 9 > end:
            raise ValueError(f"a record header at byte {pos} runs past the end")
        opcode, length = header(data, pos)
        stop = pos + 9 + length
        if stop > end:
            raise ValueError(f"record (opcode 0x{opcode:02x}) at byte {pos} runs past the end")
        opcodes.append(opcode)
        starts.append(pos)
        stops.append(stop)
        pos = stop
    return opcodes, starts, stops


def _decompress_into(out: memoryview, data: memoryview, compression: str) -> None:
    """Decompress `data` into `out`, which it must fill exactly: never more output than
    `out` holds is produced, whatever the compressed stream claims."""
    size = len(out)
    if compression == "":
        if len(data) != size:
            raise ValueError("an uncompressed chunk's size differs from its declared size")
        out[:] = data
        return
    if compression == "zstd":
        import zstandard

        if zstandard.frame_content_size(data) not in (-1, size):
            raise ValueError("a zstd frame's size differs from its chunk's")
        reader = zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=True)
        filled = 0
        while filled < size:
            got = reader.readinto(out[filled:])
            if got == 0:
                break
            filled += got
        extra = reader.read(1)
    else:
        import lz4.frame

        decompressor = lz4.frame.LZ4FrameDecompressor()
        part = decompressor.decompress(bytes(data), max_length=size)
        filled = len(part)
        out[:filled] = part
        extra = b"" if decompressor.eof else b"?"
    if filled != size or extra:
        raise ValueError("a chunk does not decompress to its declared size")
