"""The MCAP container's records: opcodes, constants, the errors of a bad file, the
encoding of strings and maps, a bounds-checked cursor over a record's bytes, message
indexes, and chunks' compression both ways."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtcli import __version__
from rtcli.core.errors import InvalidInputError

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


class _Cursor:
    """Bounds-checked little-endian reads within data[pos:end]."""

    def __init__(self, data: bytes | bytearray | memoryview, pos: int, end: int) -> None:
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


def _index_offsets(data: bytes | memoryview) -> list[NDArray[np.int64]]:
    """The message offsets (relative to their chunk) of the MessageIndex records that
    `data` holds one after another."""
    channel_and_size = struct.Struct("<HI")
    header = _RECORD_HEADER.unpack_from
    out = []
    pos, end = 0, len(data)
    while pos < end:
        _, length = header(data, pos)
        stop = pos + 9 + length
        if stop - pos < 9 + channel_and_size.size:
            raise ValueError("a message index is too short")
        _, size = channel_and_size.unpack_from(data, pos + 9)
        if size % _INDEX_ENTRY.itemsize or pos + 15 + size != stop:
            raise ValueError("a message index does not fill its record")
        entries = np.frombuffer(data, _INDEX_ENTRY, size // _INDEX_ENTRY.itemsize, pos + 15)
        out.append(entries["offset"].astype(np.int64))
        pos = stop
    return out


def _decompress_into(out: memoryview, data: bytes | memoryview, compression: str) -> None:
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
