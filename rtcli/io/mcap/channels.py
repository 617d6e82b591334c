"""Each channel's messages, gathered chunk by chunk into arrays of its own.

The reader hands every decompressed chunk's message records, grouped by channel, to that
channel's `ChannelBuilder` and then reuses the chunk's buffer: nothing of a chunk outlives
it but what the builders copied out. A channel whose messages all have one fixed layout
(rtcli's flat types, JointState with fixed names, WrenchStamped: `rtcli.io.cdr.FixedLayout`)
keeps only its numbers, one array per field, as the layout gives them; a JointTrajectory
(the whole path in one message) is kept decoded; any other channel keeps its payloads'
bytes in one buffer with their offsets, to be decoded one by one when a view asks. Arrays
of 1 MiB or more are pages of their own (`_empty`). Header stamps are not kept: those that
differ from ``sec = t // 1e9, nanosec = t % 1e9`` of their log time t are noted with their
index (in a file of rtcli's there are none), so that a payload can be rebuilt exactly (but
for padding) and a view can say which message was stamped wrongly. `finish` puts every
channel in log-time order and, in a file of rtcli's, checks its sequence numbers.
"""

from __future__ import annotations

import functools
import math
import mmap
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtcli.io import ros2_types
from rtcli.io.cdr import CdrError, Columns, FixedLayout, decode, encode
from rtcli.io.mcap.records import (
    _GATHER_BLOCK,
    _MESSAGE_PREFIX,
    NS_PER_S,
    CorruptFileError,
)
from rtcli.io.ros2_types import FLAT_TYPES, MSG_DEFS, known_schema

JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH = "geometry_msgs/msg/WrenchStamped"
TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
_STAMP = ("sec", "nanosec")
_RAW_BLOCK = 1 << 22
"""Payload bytes gathered at once from a chunk of varying message sizes (bounds the index
array of the gather to 32 MiB)."""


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


def _gather_varying(
    buf: NDArray[np.uint8], starts: NDArray[np.int64], sizes: NDArray[np.int64]
) -> NDArray[np.uint8]:
    """buf[starts[i] : starts[i] + sizes[i]] for each i, one after another."""
    out = np.empty(int(sizes.sum()), dtype=np.uint8)
    ends = np.cumsum(sizes)
    lo, pos = 0, 0
    while lo < starts.shape[0]:
        hi = max(lo + 1, int(np.searchsorted(ends, pos + _RAW_BLOCK, side="right")))
        block = sizes[lo:hi]
        total = int(block.sum())
        if hi - lo == 1:
            out[pos : pos + total] = buf[starts[lo] : starts[lo] + total]
        else:
            shift = np.repeat(starts[lo:hi] - (ends[lo:hi] - block - pos), block)
            out[pos : pos + total] = buf[shift + np.arange(pos, pos + total)]
        lo, pos = hi, pos + total
    return out


def field_at(blob: NDArray[np.uint8], offsets: NDArray[np.int64], dtype: str) -> NDArray[Any]:
    """The little-endian numbers of `dtype` at byte `offsets` of `blob` (unaligned)."""
    size = np.dtype(dtype).itemsize
    view = np.ndarray((blob.shape[0] - size + 1,), dtype=dtype, buffer=blob, strides=(1,))
    return view[offsets]


def _frozen(array: NDArray[Any]) -> NDArray[Any]:
    array.flags.writeable = False
    return array


def _frozen_message(value: Any) -> Any:
    """A decoded message with every array in it made read-only (in place)."""
    if isinstance(value, np.ndarray):
        _frozen(value)
    elif isinstance(value, Columns):
        _frozen_message(dict(value.fields))
    elif isinstance(value, dict):
        for item in value.values():
            _frozen_message(item)
    elif isinstance(value, list):
        for item in value:
            _frozen_message(item)
    return value


schema_known = functools.lru_cache(maxsize=1024)(known_schema)
"""`rtcli.io.ros2_types.known_schema`, remembered (a file may hold thousands of channels of
a few schemas)."""


def _known(d: Definition) -> bool:
    """Whether messages of `d` are CDR of a schema rtcli defines."""
    return d.message_encoding == "cdr" and schema_known(
        d.type_name, d.schema_encoding, d.schema_text
    )


@dataclass(frozen=True, slots=True)
class Definition:
    """What a channel record says: topic, message encoding, and its schema's name, encoding
    and text ('' for each without a schema)."""

    topic: str
    message_encoding: str
    type_name: str
    schema_encoding: str
    schema_text: str


@dataclass(frozen=True, slots=True)
class Stamps:
    """The header stamps that differ from their log times' ``(t // 1e9, t % 1e9)``: message
    `index` (M,) in log-time order, its `sec` (M,) and `nanosec` (M,)."""

    index: NDArray[np.int64]
    sec: NDArray[np.int64]
    nanosec: NDArray[np.int64]

    def stamped_ns(self) -> NDArray[np.int64]:
        """The stamps of those messages in ns, (M,)."""
        return self.sec * NS_PER_S + self.nanosec


_NONE = _frozen(np.zeros(0, dtype=np.int64))
_NO_STAMPS = Stamps(_NONE, _NONE, _NONE)


@dataclass(frozen=True, eq=False, slots=True)
class ChannelData:
    """One channel's messages in log-time order: `log_time` (N,) ns; with a `layout`, every
    message has it and `columns` holds its numeric fields ({field: (N, ...)}, bools as
    bool) with `names` and `frame_id` of its constant strings; without one, `raw` holds the
    payloads, message i at raw[offset[i] : offset[i] + size[i]], or (a JointTrajectory, the
    whole path in one message) `decoded` holds the message decoded. With a layout, `first` is
    message 0's payload as the file holds it (b"" otherwise). `stamps`: the header stamps
    that are not the log times'. Every array is read-only."""

    definition: Definition
    log_time: NDArray[np.int64]
    first: bytes
    stamps: Stamps
    layout: FixedLayout | None = None
    columns: Mapping[str, NDArray[Any]] = field(default_factory=dict)
    names: tuple[str, ...] = ()
    frame_id: str = ""
    raw: NDArray[np.uint8] | None = None
    offset: NDArray[np.int64] | None = None
    size: NDArray[np.int64] | None = None
    decoded: tuple[dict[str, Any], ...] | None = None

    @property
    def count(self) -> int:
        """Messages on the channel."""
        return int(self.log_time.shape[0])

    def message_size(self, i: int) -> int:
        """Payload bytes of message `i`."""
        if self.layout is not None:
            range(self.count)[i]  # an IndexError, as for an array
            return self.layout.size
        assert self.size is not None
        return int(self.size[i])

    def payload(self, i: int) -> bytes:
        """The payload of message `i` (log-time order); of a fixed layout rebuilt from its
        numbers, the same bytes but for padding, which rtcli writes as zeros."""
        if self.decoded is not None:
            type_name = self.definition.type_name
            return encode(MSG_DEFS, type_name, self.decoded[range(self.count)[i]])
        if self.layout is None:
            assert self.raw is not None and self.offset is not None and self.size is not None
            lo = int(self.offset[i])
            return self.raw[lo : lo + int(self.size[i])].tobytes()
        i = range(self.count)[i]
        if i == 0:
            return self.first
        t = int(self.log_time[i])
        sec, nanosec = t // NS_PER_S, t % NS_PER_S
        at = int(np.searchsorted(self.stamps.index, i))
        if at < self.stamps.index.shape[0] and self.stamps.index[at] == i:
            sec, nanosec = int(self.stamps.sec[at]), int(self.stamps.nanosec[at])

        def fill(records: NDArray[Any]) -> None:
            records["sec"], records["nanosec"] = sec, nanosec
            for name, column in self.columns.items():
                records[name] = column[i]

        return self.layout.encode(1, fill).tobytes()


Fixed = tuple["FixedLayout", dict[str, Any], "_Rows"]
"""A fixed layout, the names and frame_id it holds, and the rows it is read through."""


def _layout_of(definition: Definition, payload: bytes, known: dict[Any, Fixed]) -> Fixed | None:
    """The fixed layout of messages like `payload` on a channel of `definition`, with its
    names and frame_id and rows to read it through; None where the type has none (or the
    payload does not decode). `known`: the layouts of the file so far, shared by channels
    (they are read one chunk at a time, one channel after another)."""
    d = definition
    ftype = FLAT_TYPES.get(d.type_name)
    if (ftype is None and d.type_name not in (JOINT_STATE, WRENCH)) or not _known(d):
        return None
    last = known.get((d.type_name, len(payload)))  # most channels share one layout
    if last is not None and last[2].matches(payload):
        return last
    try:
        message = decode(MSG_DEFS, d.type_name, payload)
    except CdrError:
        return None
    frame_id = message["header"]["frame_id"]
    info: dict[str, Any] = {"frame_id": frame_id}
    key: tuple[Any, ...] = (d.type_name, frame_id)
    if d.type_name == JOINT_STATE:
        info["names"] = tuple(message["name"])
        key += (info["names"], *(len(message[k]) for k in ("position", "velocity", "effort")))
    if key not in known:
        if ftype is not None:
            layout = ros2_types.flat_layout(ftype, frame_id)
        elif d.type_name == WRENCH:
            layout = ros2_types.wrench_layout(frame_id)
        else:
            layout = ros2_types.joint_state_layout(info["names"], key[3:6], frame_id)
        known[key] = (layout, info, _Rows(layout))
    known[(d.type_name, len(payload))] = known[key]
    return known[key]


def _rebuild(
    layout: FixedLayout,
    values: Mapping[str, NDArray[Any]],
    log_time: NDArray[np.int64],
    stamps: Stamps,
    first: int,
) -> NDArray[np.uint8]:
    """The payloads, one after another, of messages `first`, `first` + 1, ... of a channel
    (file order) from their numeric fields `values`, log times (K,) and noted `stamps`."""
    k = log_time.shape[0]
    mine = (stamps.index >= first) & (stamps.index < first + k)
    rows = stamps.index[mine] - first

    def fill(records: NDArray[Any]) -> None:
        sec, nanosec = log_time // NS_PER_S, log_time % NS_PER_S
        sec[rows], nanosec[rows] = stamps.sec[mine], stamps.nanosec[mine]
        records["sec"], records["nanosec"] = sec, nanosec
        for name, column in values.items():
            records[name] = column

    return layout.encode(k, fill).reshape(-1)


class _Rows:
    """Payloads of one fixed layout copied out of a chunk into rows of their own, each
    starting 4 bytes past a multiple of 8, so that the layout's numbers (CDR aligns them
    from the byte after the 4-byte header) are aligned in memory; the constant bytes
    (header, lengths, strings) checked against the layout's template, all rows at once.
    One buffer, reused from chunk to chunk."""

    def __init__(self, layout: FixedLayout) -> None:
        self.layout, self.size = layout, layout.size
        self.row = -(-(layout.size + 4) // 8) * 8
        self.mask = np.where(layout.const_mask, 0xFF, 0).astype(np.uint8)
        self.template = layout.template.astype(np.uint8) & self.mask
        self.buffer = np.empty(0, dtype=np.uint8)

    def matches(self, payload: bytes) -> bool:
        """Whether one payload has this layout (its size and constant bytes)."""
        data = np.frombuffer(payload, dtype=np.uint8)
        return data.shape[0] == self.size and bool(((data & self.mask) == self.template).all())

    def records(self, blob: NDArray[np.uint8], payload: NDArray[np.int64]) -> NDArray[Any] | None:
        """The (K,) structured records of the payloads at `payload` (K,) of `blob`, or None
        if one's constant bytes differ. A view of the reused buffer: copy what is kept."""
        k, size = payload.shape[0], self.size
        if self.buffer.shape[0] < k * self.row:
            self.buffer = np.empty(k * self.row, dtype=np.uint8)
        rows = np.ndarray((k, size), np.uint8, self.buffer, 4, (self.row, 1))
        step = np.diff(payload) if k > 1 else None
        if step is None or (np.all(step == step[0]) and step[0] >= size):  # as rtcli writes
            stride = size if step is None else int(step[0])
            rows[...] = np.ndarray((k, size), np.uint8, blob, int(payload[0]), (stride, 1))
        else:
            rows[...] = _gather(blob, payload, size)
        if not ((rows & self.mask) == self.template).all():
            return None
        return np.ndarray((k,), self.layout.dtype, self.buffer, 4, (self.row,))


_MAPPED = 1 << 20
"""Arrays of at least this many bytes (1 MiB) are given pages of their own (an anonymous
mmap): committed only as they are written, and returned to the system as soon as they are
freed, whatever the allocator's heap looks like."""


def _empty(shape: tuple[int, ...], dtype: Any) -> NDArray[Any]:
    """An uninitialised array (see `_MAPPED`)."""
    kind = np.dtype(dtype)
    size = math.prod(shape) * kind.itemsize
    if size < _MAPPED:
        return np.empty(shape, dtype=kind)
    return np.frombuffer(mmap.mmap(-1, size), dtype=kind).reshape(shape)


class _Column:
    """Rows appended chunk by chunk into one array: allocated uninitialised (its pages are
    committed only as rows are written) at the first rows, `capacity` rows or as many as
    they are, doubled when full."""

    __slots__ = ("capacity", "data", "dtype", "shape", "size")

    def __init__(self, dtype: Any, shape: tuple[int, ...] = (), capacity: int = 0) -> None:
        self.dtype, self.shape, self.capacity = np.dtype(dtype), shape, capacity
        self.data: NDArray[Any] | None = None
        self.size = 0

    def append(self, rows: NDArray[Any]) -> None:
        k = rows.shape[0]
        if k == 0:
            return
        have = 0 if self.data is None else self.data.shape[0]
        if self.size + k > have:
            grown = max(2 * have, self.size + k, self.capacity)
            data = _empty((grown, *self.shape), self.dtype)
            if self.data is not None:
                data[: self.size] = self.data[: self.size]
            self.data = data
        assert self.data is not None
        self.data[self.size : self.size + k] = rows
        self.size += k

    def array(self) -> NDArray[Any]:
        """The rows appended: a view where the array is pages of its own (what was never
        written takes no memory), else an array of their size."""
        if self.data is None:
            return np.zeros((0, *self.shape), dtype=self.dtype)
        if self.size == self.data.shape[0]:
            return self.data
        rows = self.data[: self.size]
        return rows if self.data.nbytes >= _MAPPED else rows.copy()


class ChannelBuilder:
    """The messages of one channel as the chunks give them (file order), kept as numbers
    while they all share the first one's fixed layout, as bytes otherwise; `expected`
    messages (a hint: the file's statistics) are made room for at once; their sequence
    numbers are kept only if `numbered` (a file of rtcli's, where they are checked)."""

    __slots__ = (
        "channel_id", "columns", "count", "decided", "decoded", "definition", "expected",
        "first", "info", "layout", "layouts", "raw", "rows", "sequences", "sizes", "stamps",
        "times",
    )  # fmt: skip

    def __init__(
        self,
        channel_id: int,
        definition: Definition | None,
        expected: int = 0,
        layouts: dict[Any, Fixed] | None = None,
        numbered: bool = False,
    ) -> None:
        self.channel_id, self.definition, self.expected = channel_id, definition, expected
        self.layouts = {} if layouts is None else layouts
        self.decided = False
        self.layout: FixedLayout | None = None
        self.info: dict[str, Any] = {}
        self.times = _Column(np.int64, capacity=expected)
        self.sequences = _Column(np.uint32, capacity=expected) if numbered else None
        self.columns: dict[str, _Column] = {}
        self.rows: _Rows | None = None
        self.raw = _Column(np.uint8)
        self.sizes = _Column(np.int64)
        self.stamps: list[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]] = []
        self.count = 0
        self.first: tuple[int, bytes] | None = None
        self.decoded: dict[str, Any] | None = None

    def add(
        self,
        blob: NDArray[np.uint8],
        starts: NDArray[np.int64],
        lengths: NDArray[np.int64],
        log_time: NDArray[np.int64],
        sequence: NDArray[np.uint32],
    ) -> None:
        """Messages of this channel in one chunk (`blob`, padded): record `starts` and
        `lengths` (opcode and length included), log times, sequence numbers."""
        k = starts.shape[0]
        if k == 0:
            return
        payload = starts + _MESSAGE_PREFIX
        sizes = lengths - _MESSAGE_PREFIX
        if not self.decided:
            self._decide(blob[int(payload[0]) : int(payload[0] + sizes[0])].tobytes())
        if self.layout is not None and self._add_fixed(blob, payload, sizes, log_time):
            i = int(np.argmin(log_time))
            if self.first is None or log_time[i] < self.first[0]:
                lo = int(payload[i])
                self.first = (int(log_time[i]), blob[lo : lo + int(sizes[i])].tobytes())
        elif not self._add_decoded(blob, payload, sizes):
            self._to_raw()
            if np.all(sizes == sizes[0]) and sizes[0] > 0:
                self.raw.append(_gather(blob, payload, int(sizes[0])).reshape(-1))
            else:
                self.raw.append(_gather_varying(blob, payload, sizes))
            self.sizes.append(sizes)
        self.times.append(log_time)
        if self.sequences is not None:
            self.sequences.append(sequence)
        self.count += k

    def _decide(self, payload: bytes) -> None:
        self.decided = True
        found = None
        if self.definition is not None:
            found = _layout_of(self.definition, payload, self.layouts)
        if found is not None:
            self.layout, self.info, self.rows = found
            fields: Mapping[str, Any] = self.layout.dtype.fields or {}
            self.columns = {
                name: _Column(kind.base, kind.shape, self.expected)
                for name, (kind, *_) in fields.items()
                if name not in _STAMP
            }

    def _add_fixed(
        self,
        blob: NDArray[np.uint8],
        payload: NDArray[np.int64],
        sizes: NDArray[np.int64],
        log_time: NDArray[np.int64],
    ) -> bool:
        """Keep the numbers of messages that all have the layout; false if one has not.
        Messages evenly spaced in the chunk (as rtcli writes them) are read through a
        strided view of it, others gathered first."""
        layout = self.layout
        assert layout is not None
        if np.any(sizes != layout.size):
            return False
        assert self.rows is not None
        records = self.rows.records(blob, payload)
        if records is None:
            return False
        sec, nanosec = records["sec"].astype(np.int64), records["nanosec"].astype(np.int64)
        wrong = np.flatnonzero((sec != log_time // NS_PER_S) | (nanosec != log_time % NS_PER_S))
        if wrong.size:
            self.stamps.append((self.count + wrong, sec[wrong], nanosec[wrong]))
        for name, column in self.columns.items():
            column.append(records[name])
        return True

    def _add_decoded(
        self, blob: NDArray[np.uint8], payload: NDArray[np.int64], sizes: NDArray[np.int64]
    ) -> bool:
        """Keep a channel's first message decoded if it is a JointTrajectory (the whole path
        in one message of arrays: kept once, not as bytes and then arrays too) and the only
        one so far; false otherwise."""
        if self.count or payload.shape[0] != 1 or self.definition is None:
            return False
        if self.definition.type_name != TRAJECTORY or not _known(self.definition):
            return False
        lo = int(payload[0])
        try:
            self.decoded = decode(MSG_DEFS, TRAJECTORY, blob[lo : lo + int(sizes[0])].tobytes())
        except CdrError:  # kept as bytes: the views say what is wrong
            return False
        self.sizes.append(sizes)
        return True

    def _to_raw(self) -> None:
        """From now on keep payloads: those kept as numbers or decoded so far are rebuilt
        as bytes."""
        if self.decoded is not None:
            data = encode(MSG_DEFS, TRAJECTORY, self.decoded)
            self.decoded, self.sizes = None, _Column(np.int64)
            self.raw.append(np.frombuffer(data, dtype=np.uint8))
            self.sizes.append(np.array([len(data)], dtype=np.int64))
        if self.layout is None:
            return
        layout, columns, self.layout, self.rows = self.layout, self.columns, None, None
        self.columns, self.first = {}, None
        if self.count:
            values = {name: column.array() for name, column in columns.items()}
            times = self.times.array()
            self.raw.append(_rebuild(layout, values, times, self._stamps(None), 0))
            self.sizes.append(np.full(self.count, layout.size, dtype=np.int64))
        self.stamps = []

    def _stamps(self, order: NDArray[np.int64] | None) -> Stamps:
        """The noted stamps, indexed in log-time order (`order`: file positions in log-time
        order, None if they are the same)."""
        if not self.stamps:
            return _NO_STAMPS
        index, sec, nanosec = (np.concatenate(parts) for parts in zip(*self.stamps, strict=True))
        if order is not None:
            rank = np.empty(self.count, dtype=np.int64)
            rank[order] = np.arange(self.count)
            index = rank[index]
        by = np.argsort(index, kind="stable")
        return Stamps(*(_frozen(a[by]) for a in (index, sec, nanosec)))

    def finish(
        self,
        path: Path,
        strict: bool,
        shared: Callable[[NDArray[np.int64]], NDArray[np.int64]] = lambda t: t,
    ) -> ChannelData:
        """The channel in log-time order (`path` names the file in errors; `strict`: a file
        of rtcli's, whose messages are numbered 0, 1, 2, ... in log-time order; `shared(t)`:
        an equal array of log times already kept, or `t` itself)."""
        assert self.definition is not None
        t = self.times.array()
        order = None
        if np.any(t[1:] < t[:-1]):
            order = np.argsort(t, kind="stable")
            t = t[order]
        if strict:
            sequence = np.zeros(0) if self.sequences is None else self.sequences.array()
            if order is not None:
                sequence = sequence[order]
            wrong = np.flatnonzero(sequence != np.arange(sequence.shape[0]))
            if wrong.size:
                k = int(wrong[0])
                raise CorruptFileError(
                    f"{path}: damaged MCAP file: message {k} on {self.definition.topic} (in "
                    f"log-time order) has sequence number {int(sequence[k])}; rtcli numbers "
                    "them 0, 1, 2, ... as it logs them"
                )
        self.sequences = None
        stamps = self._stamps(order)
        t = shared(_frozen(t))
        if self.layout is not None:
            columns = {}
            for name, column in self.columns.items():
                values = column.array()
                columns[name] = _frozen(values if order is None else values[order])
            self.rows = None
            if self.definition.type_name in FLAT_TYPES:
                for name, kind in FLAT_TYPES[self.definition.type_name].fields:
                    if kind == "bool":
                        columns[name] = _frozen(columns[name] != 0)
            return ChannelData(
                self.definition,
                t,
                b"" if self.first is None else self.first[1],
                stamps,
                layout=self.layout,
                columns=columns,
                names=tuple(self.info.get("names", ())),
                frame_id=str(self.info.get("frame_id", "")),
            )
        sizes = self.sizes.array()
        if self.decoded is not None:
            decoded = (_frozen_message(self.decoded),)
            return ChannelData(self.definition, t, b"", stamps, size=sizes, decoded=decoded)
        offsets = np.cumsum(sizes) - sizes
        if order is not None:
            offsets, sizes = offsets[order], sizes[order]
        return ChannelData(
            self.definition,
            t,
            b"",
            stamps,
            raw=_frozen(self.raw.array()),
            offset=_frozen(offsets),
            size=_frozen(sizes),
        )
