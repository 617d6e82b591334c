"""ROS 2 CDR (XCDR1, little-endian) encoding: a generic codec and vectorised fixed layouts.

A CDR payload starts with the 4-byte encapsulation header ``00 01 00 00`` (CDR_LE); every
primitive is aligned to its own size (at most 8) counted from the byte after that header.
Strings are a uint32 length (including the NUL), the UTF-8 bytes and a NUL; sequences are a
uint32 count followed by the elements (aligned only when there is at least one element);
fixed-size arrays (``T[N]``) are their N elements, without a count.

Two ways in and out:

- `encode` / `decode`: one message at a time, driven by `MsgDef` field lists; strict about
  lengths, so that a damaged payload raises `CdrError` instead of giving wrong numbers. A
  sequence of messages whose elements all have the same shape (the same sequence lengths,
  no strings: the points of a JointTrajectory) is decoded into `Columns`, one array per
  field for all elements at once, and `Columns` are encoded the same way: an element's
  layout depends only on where it starts modulo 8, so the elements repeat with a period of
  at most 8 and each field of each phase is one strided numpy view.
- `FixedLayout` (built with `LayoutBuilder`): a message whose strings and sequence lengths
  are the same in every sample has one byte layout, so N samples are an (N, size) uint8
  array viewed through a structured numpy dtype: encoded and decoded all at once.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import as_strided
from numpy.typing import NDArray

ENCAPSULATION = b"\x00\x01\x00\x00"
"""CDR_LE encapsulation header (representation id 0x0001, options 0)."""

PRIMITIVES: dict[str, str] = {
    "bool": "u1",
    "byte": "u1",
    "char": "u1",
    "uint8": "u1",
    "int8": "i1",
    "uint16": "<u2",
    "int16": "<i2",
    "uint32": "<u4",
    "int32": "<i4",
    "uint64": "<u8",
    "int64": "<i8",
    "float32": "<f4",
    "float64": "<f8",
}
"""ROS 2 primitive type -> little-endian numpy dtype string (strings are handled apart)."""


class CdrError(ValueError):
    """A payload does not decode as the message type it is declared to be."""


@dataclass(frozen=True)
class Field:
    """One field of a message definition.

    `type` is a primitive name, ``string``, or a full message name such as
    ``std_msgs/msg/Header``; `sequence` marks a sequence (``T[]``, ``T[<=N]``), `array` the
    length of a fixed-size array (``T[N]``).
    """

    name: str
    type: str
    sequence: bool = False
    array: int | None = None


@dataclass(frozen=True)
class MsgDef:
    """A message definition: full name (``pkg/msg/Type``) and ordered fields."""

    name: str
    fields: tuple[Field, ...]


TypeRegistry = Mapping[str, MsgDef]


@dataclass(frozen=True, eq=False)
class Columns:
    """A sequence of `length` messages of one shape, field by field: `fields` maps each
    field name to an array (length, ...) of its values (sequences and arrays (length, n))
    or, for a nested message, to its own Columns."""

    length: int
    fields: Mapping[str, Any]

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, name: str) -> Any:
        return self.fields[name]


class _Irregular(Exception):
    """Elements of a sequence that do not all share one layout (decoded one by one)."""


# --- generic codec -------------------------------------------------------------------------


class _Writer:
    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def align(self, size: int) -> None:
        self.buf.extend(b"\x00" * (-(len(self.buf) - 4) % size))

    def primitive(self, dtype: str, value: Any) -> None:
        item = np.asarray(value).astype(dtype, casting="unsafe")
        size = item.dtype.itemsize
        self.align(size)
        self.buf.extend(item.tobytes())

    def string(self, value: str) -> None:
        data = value.encode("utf-8")
        self.primitive("<u4", len(data) + 1)
        self.buf.extend(data + b"\x00")


def _encode_value(w: _Writer, types: TypeRegistry, ftype: str, value: Any) -> None:
    if ftype == "string":
        w.string(str(value))
    elif ftype in PRIMITIVES:
        w.primitive(PRIMITIVES[ftype], value)
    else:
        _encode_struct(w, types, types[ftype], value)


def _encode_struct(
    w: _Writer, types: TypeRegistry, msgdef: MsgDef, value: Mapping[str, Any]
) -> None:
    for field in msgdef.fields:
        item = value[field.name]
        if not field.sequence and field.array is None:
            _encode_value(w, types, field.type, item)
            continue
        items: Sequence[Any] = item
        if field.array is not None and len(items) != field.array:
            raise CdrError(f"array '{field.name}' needs {field.array} items, got {len(items)}")
        if field.sequence:
            w.primitive("<u4", len(items))
        if field.type in PRIMITIVES and len(items) > 0:
            array = np.asarray(items).astype(PRIMITIVES[field.type], casting="unsafe")
            w.align(array.dtype.itemsize)
            w.buf.extend(array.tobytes())
        elif isinstance(items, Columns):
            _encode_columns(w, types, types[field.type], items)
        else:
            for element in items:
                _encode_value(w, types, field.type, element)


def encode(types: TypeRegistry, type_name: str, value: Mapping[str, Any]) -> bytes:
    """Encode one message (nested mappings; sequences as lists or 1-D arrays, sequences of
    messages also as `Columns`) to CDR bytes."""
    w = _Writer()
    _encode_struct(w, types, types[type_name], value)
    return bytes(w.buf)


class _Reader:
    def __init__(self, data: bytes) -> None:
        if len(data) < 4:
            raise CdrError(f"payload of {len(data)} bytes is shorter than the CDR header")
        if data[:2] != ENCAPSULATION[:2]:
            raise CdrError(f"unsupported CDR encapsulation {data[:2].hex()} (expected 0001)")
        self.data = data
        self.pos = 4

    def align(self, size: int) -> None:
        self.pos += -(self.pos - 4) % size

    def take(self, size: int) -> int:
        start = self.pos
        if start + size > len(self.data):
            raise CdrError(f"payload ends at byte {len(self.data)}, field needs {start + size}")
        self.pos = start + size
        return start

    def array(self, dtype: str, count: int) -> NDArray[Any]:
        dt = np.dtype(dtype)
        if count > 0:
            self.align(dt.itemsize)
        start = self.take(dt.itemsize * count)
        return np.frombuffer(self.data, dtype=dt, count=count, offset=start).copy()

    def count(self) -> int:
        self.align(4)
        value: int = struct.unpack_from("<I", self.data, self.take(4))[0]
        return value

    def string(self) -> str:
        length = self.count()
        start = self.take(length)
        if length == 0:  # some writers encode "" as length 0
            return ""
        if self.data[start + length - 1] != 0:
            raise CdrError("string is not NUL-terminated")
        try:
            return self.data[start : start + length - 1].decode("utf-8")
        except UnicodeDecodeError as error:
            raise CdrError(f"string is not UTF-8: {error}") from None


def _decode_value(r: _Reader, types: TypeRegistry, ftype: str) -> Any:
    if ftype == "string":
        return r.string()
    if ftype in PRIMITIVES:
        value = r.array(PRIMITIVES[ftype], 1)[0]
        return bool(value) if ftype == "bool" else value.item()
    return _decode_struct(r, types, types[ftype])


def _decode_struct(r: _Reader, types: TypeRegistry, msgdef: MsgDef) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for field in msgdef.fields:
        if not field.sequence and field.array is None:
            out[field.name] = _decode_value(r, types, field.type)
            continue
        count = r.count() if field.sequence else field.array or 0
        if count > len(r.data) - r.pos:
            raise CdrError(f"sequence '{field.name}' claims {count} elements")
        if field.type in PRIMITIVES:
            array = r.array(PRIMITIVES[field.type], count)
            out[field.name] = array != 0 if field.type == "bool" else array
        elif field.type != "string" and count > 1:
            out[field.name] = _decode_elements(r, types, types[field.type], count)
        else:
            out[field.name] = [_decode_value(r, types, field.type) for _ in range(count)]
    return out


def _decode_elements(
    r: _Reader, types: TypeRegistry, msgdef: MsgDef, count: int
) -> Columns | list[dict[str, Any]]:
    """`count` messages in a row: `Columns` when they share one shape, else a list."""
    start = r.pos
    try:
        return _decode_columns(r, types, msgdef, count)
    except _Irregular:
        r.pos = start
    elements = []
    for _ in range(count):
        before = r.pos
        elements.append(_decode_struct(r, types, msgdef))
        if r.pos == before:
            raise CdrError(f"a sequence of {count} empty {msgdef.name} messages")
    return elements


def decode(types: TypeRegistry, type_name: str, data: bytes) -> dict[str, Any]:
    """Decode one CDR payload to nested dicts (primitive sequences as numpy arrays, sequences
    of messages of one shape as `Columns`, others as lists of dicts).

    Raises `CdrError` if the payload is too short, malformed, or longer than the message
    plus at most 3 bytes of trailing alignment padding.
    """
    r = _Reader(data)
    out = _decode_struct(r, types, types[type_name])
    if len(data) - r.pos > 3:
        raise CdrError(f"{len(data) - r.pos} unexpected bytes after the message")
    return out


# --- sequences of messages, vectorised -----------------------------------------------------


@dataclass(frozen=True)
class _Slot:
    """One run of bytes of an element: a field's values (or a sequence's count, which must
    equal `count`), at `offset` bytes from the element's start; `shape` () or (n,)."""

    path: tuple[str, ...]
    offset: int
    dtype: np.dtype[Any]
    shape: tuple[int, ...]
    is_count: bool = False
    count: int = 0

    @property
    def size(self) -> int:
        return self.dtype.itemsize * (self.shape[0] if self.shape else 1)


def _plan(
    types: TypeRegistry,
    msgdef: MsgDef,
    counts: Callable[[int], int],
    pos: int,
    slots: list[_Slot],
    path: tuple[str, ...] = (),
) -> int:
    """Lay out one element that starts at body offset `pos` (only pos % 8 matters), its
    sequences' lengths given by `counts(position of the count)`; returns where it ends.
    Slot offsets are body offsets; `_Irregular` for what has no fixed layout (strings,
    sequences of messages)."""
    for field in msgdef.fields:
        key = (*path, field.name)
        if field.type == "string":
            raise _Irregular
        if field.type not in PRIMITIVES:
            if field.sequence or field.array is not None:
                raise _Irregular
            pos = _plan(types, types[field.type], counts, pos, slots, key)
            continue
        dtype = np.dtype(PRIMITIVES[field.type])
        if field.sequence:
            pos += -pos % 4
            n = counts(pos)
            slots.append(_Slot(key, pos, np.dtype("<u4"), (), is_count=True, count=n))
            pos += 4
            shape: tuple[int, ...] = (n,)
        else:
            n = 1 if field.array is None else field.array
            shape = () if field.array is None else (n,)
        if n > 0:
            pos += -pos % dtype.itemsize
        slots.append(_Slot(key, pos, dtype, shape))
        pos += dtype.itemsize * n
    return pos


@dataclass(frozen=True)
class _Group:
    """Elements first, first + step, ... (`size` of them) starting at body offset `start`
    with `stride` bytes between them, laid out by `slots` (offsets from `origin`)."""

    first: int
    step: int
    size: int
    start: int
    stride: int
    slots: tuple[_Slot, ...]
    origin: int

    @property
    def rows(self) -> slice:
        """The group's elements among all."""
        return slice(self.first, self.first + (self.size - 1) * self.step + 1, self.step)


def _groups(
    types: TypeRegistry, msgdef: MsgDef, counts: Sequence[int], start: int, count: int
) -> tuple[list[_Group], int]:
    """The elements of a sequence of `count` elements of one shape (`counts`, the lengths of
    their sequences in order) from body offset `start`, grouped by the phase they start at
    (at most 8 elements before the phases repeat); and the body offset where they end."""
    layouts: dict[int, tuple[tuple[_Slot, ...], int, int]] = {}

    def layout(pos: int) -> tuple[tuple[_Slot, ...], int, int]:
        phase = pos % 8
        if phase not in layouts:
            lengths: Iterator[int] = iter(counts)
            slots: list[_Slot] = []
            end = _plan(types, msgdef, lambda _: next(lengths), phase, slots)
            if end == phase:
                raise CdrError(f"a sequence of empty {msgdef.name} messages")
            layouts[phase] = (tuple(slots), phase, end - phase)
        return layouts[phase]

    starts: list[int] = []
    seen: dict[int, int] = {}
    pos = start
    while len(starts) < count and pos % 8 not in seen:
        seen[pos % 8] = len(starts)
        starts.append(pos)
        pos += layout(pos)[2]
    if len(starts) == count:
        groups = [_Group(k, 1, 1, s, 0, *layout(s)[:2]) for k, s in enumerate(starts)]
        return groups, pos
    a = seen[pos % 8]
    period, stride = len(starts) - a, pos - starts[a]
    groups = [_Group(k, 1, 1, starts[k], 0, *layout(starts[k])[:2]) for k in range(a)]
    for j in range(period):
        size = len(range(a + j, count, period))
        groups.append(
            _Group(a + j, period, size, starts[a + j], stride, *layout(starts[a + j])[:2])
        )
    last = count - 1
    j, i = (last - a) % period, (last - a) // period
    end = starts[a + j] + i * stride + layout(starts[a + j])[2]
    return groups, end


def _strided(buf: NDArray[np.uint8], base: int, group: _Group, slot: _Slot) -> NDArray[np.uint8]:
    """(group.size, slot.size) bytes of one slot of every element of a group (a view)."""
    offset = base + group.start + slot.offset - group.origin
    return as_strided(
        buf[offset:], shape=(group.size, slot.size), strides=(group.stride, 1), writeable=True
    )


def _nest(flat: Mapping[tuple[str, ...], Any], length: int) -> Columns:
    fields: dict[str, Any] = {}
    nested: dict[str, dict[tuple[str, ...], Any]] = {}
    for path, column in flat.items():
        if len(path) == 1:
            fields[path[0]] = column
        else:
            fields.setdefault(path[0], None)
            nested.setdefault(path[0], {})[path[1:]] = column
    for name, inner in nested.items():
        fields[name] = _nest(inner, length)
    return Columns(length, fields)


def _decode_columns(r: _Reader, types: TypeRegistry, msgdef: MsgDef, count: int) -> Columns:
    start = r.pos - 4
    counts: list[int] = []

    def read_count(pos: int) -> int:
        at = pos + 4
        if at + 4 > len(r.data):
            raise CdrError(f"payload ends at byte {len(r.data)}, field needs {at + 4}")
        n: int = struct.unpack_from("<I", r.data, at)[0]
        counts.append(n)
        return n

    _plan(types, msgdef, read_count, start, [])
    groups, end = _groups(types, msgdef, counts, start, count)
    if end + 4 > len(r.data):
        raise CdrError(f"payload ends at byte {len(r.data)}, {count} elements need {end + 4}")
    buf = np.frombuffer(r.data, dtype=np.uint8)
    columns: dict[tuple[str, ...], NDArray[Any]] = {}
    for slot in groups[0].slots:
        if not slot.is_count:
            columns[slot.path] = np.empty((count, *slot.shape), dtype=slot.dtype)
    for group in groups:
        rows = group.rows
        for slot in group.slots:
            values = np.ascontiguousarray(_strided(buf, 4, group, slot)).view(slot.dtype)
            if slot.is_count:
                if np.any(values != slot.count):
                    raise _Irregular
            else:
                columns[slot.path][rows] = values.reshape(group.size, *slot.shape)
    r.pos = end + 4
    bools = {p for p in columns if _field_type(types, msgdef, p) == "bool"}
    return _nest({p: (c != 0 if p in bools else c) for p, c in columns.items()}, count)


def _field_type(types: TypeRegistry, msgdef: MsgDef, path: tuple[str, ...]) -> str:
    field = next(f for f in msgdef.fields if f.name == path[0])
    return field.type if len(path) == 1 else _field_type(types, types[field.type], path[1:])


def _flatten(columns: Columns, path: tuple[str, ...] = ()) -> dict[tuple[str, ...], Any]:
    out: dict[tuple[str, ...], Any] = {}
    for name, value in columns.fields.items():
        if isinstance(value, Columns):
            out |= _flatten(value, (*path, name))
        else:
            out[(*path, name)] = np.asarray(value)
    return out


def _sequence_lengths(
    types: TypeRegistry,
    msgdef: MsgDef,
    flat: Mapping[tuple[str, ...], NDArray[Any]],
    path: tuple[str, ...] = (),
) -> list[int]:
    """The lengths of an element's sequences from the columns' widths, in layout order."""
    lengths: list[int] = []
    for field in msgdef.fields:
        key = (*path, field.name)
        if field.type in PRIMITIVES:
            if field.sequence:
                column = flat.get(key)
                if column is None or column.ndim != 2:
                    raise CdrError(f"column {'.'.join(key)} must be an array (rows, length)")
                lengths.append(int(column.shape[1]))
        elif field.type != "string" and not field.sequence and field.array is None:
            lengths.extend(_sequence_lengths(types, types[field.type], flat, key))
    return lengths


def _encode_columns(w: _Writer, types: TypeRegistry, msgdef: MsgDef, columns: Columns) -> None:
    flat = _flatten(columns)
    count = columns.length
    if any(c.shape[:1] != (count,) for c in flat.values()):
        raise CdrError(f"the columns of {msgdef.name} must all have {count} rows")
    start = len(w.buf) - 4
    try:
        groups, end = _groups(types, msgdef, _sequence_lengths(types, msgdef, flat), start, count)
    except _Irregular:
        raise CdrError(f"{msgdef.name} has strings or sequences of messages: no columns") from None
    body = np.zeros(end - start, dtype=np.uint8)
    for group in groups:
        rows = group.rows
        for slot in group.slots:
            view = _strided(body, -start, group, slot)
            if slot.is_count:
                values = np.full(group.size, slot.count, dtype=slot.dtype)
            else:
                values = np.ascontiguousarray(flat[slot.path][rows], dtype=slot.dtype)
            view[...] = values.view(np.uint8).reshape(group.size, slot.size)
    w.buf.extend(body.tobytes())


# --- fixed layouts ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FixedLayout:
    """The byte layout of a message whose every string and sequence length is fixed.

    `size` bytes per payload (encapsulation header included); `dtype` is a structured dtype
    of that itemsize with the numeric fields at their offsets; `template` holds the constant
    bytes (header, lengths, strings, zero padding) and `const_mask` marks the bytes that a
    decoder must find unchanged (padding is not checked: other writers may leave garbage).
    """

    size: int
    dtype: np.dtype[Any]
    template: NDArray[np.uint8]
    const_mask: NDArray[np.bool_]

    def encode(self, n: int, fill: Callable[[NDArray[Any]], None]) -> NDArray[np.uint8]:
        """(n, size) uint8 payloads: the template, then `fill(records)` sets the numbers."""
        out = np.empty((n, self.size), dtype=np.uint8)
        out[:] = self.template
        fill(out.reshape(-1).view(self.dtype))
        return out

    def first_mismatch(self, payloads: NDArray[np.uint8]) -> int:
        """Index of the first (N, size) payload whose constant bytes differ, or -1."""
        if payloads.shape[0] == 0:
            return -1
        ok = (payloads[:, self.const_mask] == self.template[self.const_mask]).all(axis=1)
        bad = np.flatnonzero(~ok)
        return int(bad[0]) if bad.size else -1

    def view(self, payloads: NDArray[np.uint8]) -> NDArray[Any]:
        """The (N,) structured records of (N, size) payloads (no copy)."""
        return np.ascontiguousarray(payloads).reshape(-1).view(self.dtype)


class LayoutBuilder:
    """Build a `FixedLayout` field by field, in message order, with CDR alignment."""

    def __init__(self) -> None:
        self._buf = bytearray(ENCAPSULATION)
        self._mask: list[bool] = [True] * 4
        self._names: list[str] = []
        self._formats: list[Any] = []
        self._offsets: list[int] = []

    def _align(self, size: int) -> None:
        pad = -(len(self._buf) - 4) % size
        self._buf.extend(b"\x00" * pad)
        self._mask.extend([False] * pad)

    def value(self, name: str, dtype: str, count: int | None = None) -> None:
        """A numeric field (`count` elements of a sequence body, or a scalar if None)."""
        dt = np.dtype(dtype)
        n = 1 if count is None else count
        if n == 0:
            return
        self._align(dt.itemsize)
        self._names.append(name)
        self._formats.append(dt if count is None else (dt, (count,)))
        self._offsets.append(len(self._buf))
        self._buf.extend(b"\x00" * (dt.itemsize * n))
        self._mask.extend([False] * (dt.itemsize * n))

    def const_u32(self, value: int) -> None:
        """A fixed uint32 (a string length or a sequence count)."""
        self._align(4)
        self._buf.extend(struct.pack("<I", value))
        self._mask.extend([True] * 4)

    def const_string(self, value: str) -> None:
        """A fixed string."""
        data = value.encode("utf-8") + b"\x00"
        self.const_u32(len(data))
        self._buf.extend(data)
        self._mask.extend([True] * len(data))

    def sequence(self, name: str, dtype: str, count: int) -> None:
        """A primitive sequence of fixed length: its count, then its elements."""
        self.const_u32(count)
        self.value(name, dtype, count)

    def build(self) -> FixedLayout:
        size = len(self._buf)
        dtype = np.dtype(
            {
                "names": self._names,
                "formats": self._formats,
                "offsets": self._offsets,
                "itemsize": size,
            }
        )
        return FixedLayout(
            size=size,
            dtype=dtype,
            template=np.frombuffer(bytes(self._buf), dtype=np.uint8).copy(),
            const_mask=np.array(self._mask, dtype=np.bool_),
        )
