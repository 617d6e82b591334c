"""Writing MCAP: `McapOutput`, which streams a file to disk chunk by chunk.

Every file rtcli writes has header profile ``ros2``; every channel is CDR with a ``ros2msg``
schema (see `rtcli.io.ros2_types`). Log time = publish time = simulated time in ns; sequence
numbers run 0..N-1 per channel. Messages of all channels are merged in log-time order into
zstd chunks with message indexes, followed by metadata, attachments and a summary (schemas,
channels, statistics, chunk/attachment/metadata indexes, summary offsets), with every CRC
(data section, chunks, attachments, summary) filled in. No wall clock: same inputs, same bytes.

Fixed-layout messages (flat types, JointState with fixed names, WrenchStamped) are encoded a
chunk at a time from the callers' own arrays, and so are the points of a JointTrajectory."""

from __future__ import annotations

import itertools
import struct
import zlib
from collections.abc import Callable, Generator, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rtcli.io import ros2_types
from rtcli.io.atomic import check_target, write_atomically
from rtcli.io.cdr import Columns, FixedLayout, encode
from rtcli.io.mcap.records import (
    _ATTACHMENT,
    _ATTACHMENT_INDEX,
    _CHANNEL,
    _CHUNK,
    _CHUNK_INDEX,
    _DATA_END,
    _FOOTER,
    _GATHER_BLOCK,
    _HEADER,
    _INDEX_ENTRY,
    _MAX_T_NS,
    _MESSAGE,
    _MESSAGE_HEADER,
    _MESSAGE_INDEX,
    _MESSAGE_PREFIX,
    _METADATA,
    _METADATA_INDEX,
    _SCHEMA,
    _STATISTICS,
    _SUMMARY_OFFSET,
    _WINDOW,
    LIBRARY,
    MAGIC,
    NS_PER_S,
    PROFILE,
    _compress,
    _id_map,
    _record,
    _Sink,
    _string,
    _string_map,
)
from rtcli.io.ros2_types import FLAT_TYPES, MSG_DEFS, FlatType, schema_text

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
    channel_metadata: tuple[tuple[str, str], ...] = ()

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
        self,
        topic: str,
        type_name: str,
        t_ns: ArrayLike,
        messages: Sequence[Mapping[str, Any]],
        channel_metadata: Mapping[str, str] | None = None,
    ) -> None:
        """Messages of any known type, one layout each: `t_ns` (N,) int ns, `messages` (N)
        without their header (stamped with their log time here; a message's own "header"
        is kept); `channel_metadata` the channel's (rosbag2: offered_qos_profiles, ...)."""
        t = _times(t_ns, topic)
        if t.shape[0] != len(messages):
            raise ValueError(f"{topic}: {t.shape[0]} times for {len(messages)} messages")
        payloads = tuple(
            encode(MSG_DEFS, type_name, {"header": _header_of(k), **m})
            for k, m in zip(t.tolist(), messages, strict=True)
        )
        pairs = tuple((channel_metadata or {}).items())
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in pairs):
            raise ValueError(f"{topic}: channel metadata keys and values must be strings")
        self._add(_PendingChannel(topic, type_name, t, variable=payloads, channel_metadata=pairs))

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
                + _string_map(dict(c.channel_metadata)),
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
