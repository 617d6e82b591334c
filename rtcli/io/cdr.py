"""ROS 2 CDR (XCDR1, little-endian) encoding: a generic codec and vectorised fixed layouts.

A CDR payload starts with the 4-byte encapsulation header ``00 01 00 00`` (CDR_LE); every
primitive is aligned to its own size (at most 8) counted from the byte after that header.
Strings are a uint32 length (including the NUL), the UTF-8 bytes and a NUL; sequences are a
uint32 count followed by the elements (aligned only when there is at least one element).

Two ways in and out:

- `encode` / `decode`: one message at a time, driven by `MsgDef` field lists; strict about
  lengths, so that a damaged payload raises `CdrError` instead of giving wrong numbers.
- `FixedLayout` (built with `LayoutBuilder`): a message whose strings and sequence lengths
  are the same in every sample has one byte layout, so N samples are an (N, size) uint8
  array viewed through a structured numpy dtype: encoded and decoded all at once.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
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
    ``std_msgs/msg/Header``; `sequence` marks an unbounded sequence (``T[]``).
    """

    name: str
    type: str
    sequence: bool = False


@dataclass(frozen=True)
class MsgDef:
    """A message definition: full name (``pkg/msg/Type``) and ordered fields."""

    name: str
    fields: tuple[Field, ...]


TypeRegistry = Mapping[str, MsgDef]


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
        if not field.sequence:
            _encode_value(w, types, field.type, item)
            continue
        items: Sequence[Any] = item
        w.primitive("<u4", len(items))
        if field.type in PRIMITIVES and len(items) > 0:
            array = np.asarray(items).astype(PRIMITIVES[field.type], casting="unsafe")
            w.align(array.dtype.itemsize)
            w.buf.extend(array.tobytes())
        else:
            for element in items:
                _encode_value(w, types, field.type, element)


def encode(types: TypeRegistry, type_name: str, value: Mapping[str, Any]) -> bytes:
    """Encode one message (nested mappings; sequences as lists or 1-D arrays) to CDR bytes."""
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
        if not field.sequence:
            out[field.name] = _decode_value(r, types, field.type)
            continue
        count = r.count()
        if count > len(r.data):
            raise CdrError(f"sequence '{field.name}' claims {count} elements")
        if field.type in PRIMITIVES:
            array = r.array(PRIMITIVES[field.type], count)
            out[field.name] = array != 0 if field.type == "bool" else array
        else:
            out[field.name] = [_decode_value(r, types, field.type) for _ in range(count)]
    return out


def decode(types: TypeRegistry, type_name: str, data: bytes) -> dict[str, Any]:
    """Decode one CDR payload to nested dicts (primitive sequences as numpy arrays).

    Raises `CdrError` if the payload is too short, malformed, or longer than the message
    plus at most 3 bytes of trailing alignment padding.
    """
    r = _Reader(data)
    out = _decode_struct(r, types, types[type_name])
    if len(data) - r.pos > 3:
        raise CdrError(f"{len(data) - r.pos} unexpected bytes after the message")
    return out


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
