"""Reading MCAP: `read_mcap` and `parse_mcap` validate a file and return its `McapContents`.

Every file rtcli writes has header profile ``ros2``; every channel is CDR with a ``ros2msg``
schema (see `rtcli.io.ros2_types`). Log time = publish time = simulated time in ns; sequence
numbers run 0..N-1 per channel. Messages of all channels are merged in log-time order into
zstd chunks with message indexes, followed by metadata, attachments and a summary (schemas,
channels, statistics, chunk/attachment/metadata indexes, summary offsets), with every CRC
(data section, chunks, attachments, summary) filled in. No wall clock: same inputs, same bytes.

The container is parsed here, so that one pass validates every CRC and every record bound
and no exception of a library reaches the user: every read failure is an `McapFileError`
naming the file. Only a regular file is read (`source`), never held whole: the records'
headers are walked first (through a small window), the data section's and the summary's
CRCs computed a MiB at a time, then each record is read when it is parsed.

Reading is bounded: the file's size is checked against `MAX_MCAP_BYTES` before it is read,
the chunks' declared sizes against the limits of `rtcli.core.limits` before anything is
decompressed, and decompression never produces more than a chunk declares. The chunks are
decompressed one at a time into one reused buffer; each chunk's messages (found at once
from its message indexes when they tile it, by a walk otherwise) go to their channels'
builders (`channels`), which keep the numbers of fixed-layout messages (flat types,
JointState with fixed names, WrenchStamped) as arrays and the payloads of others as bytes,
never an object per message.
"""

from __future__ import annotations

import itertools
import struct
import zlib
from array import array
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtcli.core.limits import (
    MAX_CHUNK_BYTES,
    MAX_COMPRESSION_RATIO,
    MAX_MCAP_DEFINITIONS,
    MIN_CONTENT_ALLOWANCE,
    content_allowance,
)
from rtcli.io.mcap.channels import ChannelBuilder, ChannelData, Definition, Fixed, field_at
from rtcli.io.mcap.contents import Attachment, Container, McapContents, TopicInfo
from rtcli.io.mcap.records import (
    _ATTACHMENT,
    _CHANNEL,
    _CHUNK,
    _DATA_END,
    _FOOTER,
    _FOOTER_SIZE,
    _HEADER,
    _MESSAGE,
    _MESSAGE_INDEX,
    _MESSAGE_PREFIX,
    _METADATA,
    _PADDING,
    _RECORD_HEADER,
    _SCHEMA,
    _STATISTICS,
    MAGIC,
    PROFILE,
    CorruptFileError,
    McapFileError,
    UnsupportedContentError,
    _Cursor,
    _decompress_into,
    _index_offsets,
)
from rtcli.io.mcap.source import BytesSource, Source, Window, open_source

_CHUNK_HEAD = 4096
"""Bytes read of a chunk record to parse its fields (its compression's name included)."""
_BATCH = 1 << 22
"""Bytes of message records outside chunks gathered at once."""
_KEPT_BUFFER = 1 << 23
"""Chunks up to this size (8 MiB) are decompressed into one buffer, reused; a larger one
(a chunk of one long message, say) into a buffer of its own, freed after it."""


def read_mcap(path: Path, *, known_types_only: bool = True) -> McapContents:
    """Read and validate a whole MCAP file.

    Only a regular file of at most `MAX_MCAP_BYTES` is read (a FIFO, a device or a folder
    is refused by name before a byte is read). Checks both magics, that the records tile
    the file and each chunk, every CRC present (data section, chunks, attachments, summary;
    in a file rtcli wrote all must be present), that the chunks decompress to their
    declared sizes within the limits of `rtcli.core.limits` (checked before anything is
    decompressed), and, unless `known_types_only` is False, that the profile is ``ros2``
    and every channel is CDR with a schema rtcli defines. Every failure raises an
    `McapFileError` naming the file. Memory: one chunk at a time beyond what the channels
    keep (the numbers of fixed-layout messages, the payloads of others; see `channels`).
    """
    path = Path(path)
    with open_source(path) as source:
        return _parse(source, path, known_types_only)


def parse_mcap(data: bytes, path: Path, *, known_types_only: bool = True) -> McapContents:
    """`read_mcap` on bytes already read; `path` names the source in messages."""
    return _parse(BytesSource(data), Path(path), known_types_only)


def _parse(source: Source, path: Path, known_types_only: bool) -> McapContents:
    try:
        contents = _Reader(path, source).contents()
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
        contents._channel(c.definition.topic)


def _corrupt(path: Path, what: str) -> CorruptFileError:
    return CorruptFileError(f"{path}: damaged MCAP file: {what}")


@dataclass(frozen=True)
class _Chunk:
    """A chunk record: where it and its compressed bytes are in the file, how they
    decompress, and the byte range of the message index records that follow it."""

    at: int
    compressed: tuple[int, int]
    size: int
    crc: int
    compression: str
    indexes: tuple[int, int]


class _Reader:
    """One pass over the file's records, a chunk at a time: each chunk is decompressed into
    one reused buffer and its messages handed to their channels' builders."""

    def __init__(self, path: Path, source: Source) -> None:
        self.path, self.source = path, source
        self.schemas: dict[int, tuple[str, str, str]] = {}
        self.channels: dict[int, Definition] = {}
        self.builders: dict[int, ChannelBuilder] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: dict[str, Attachment] = {}
        self.definitions = 0
        self.messages = 0
        self.strict = False
        self.buffer: NDArray[np.uint8] | None = None
        self.expected: dict[int, int] = {}
        self.layouts: dict[Any, Fixed] = {}

    def contents(self) -> McapContents:
        source, path = self.source, self.path
        n = source.size
        if n == 0:
            raise CorruptFileError(f"{path}: empty file, not an MCAP file")
        if bytes(source.read(0, min(n, len(MAGIC)))) != MAGIC[: min(n, len(MAGIC))]:
            raise CorruptFileError(f"{path}: not an MCAP file (no MCAP magic at its start)")
        footer_pos = n - len(MAGIC) - _FOOTER_SIZE
        if footer_pos < len(MAGIC) or bytes(source.read(n - len(MAGIC), len(MAGIC))) != MAGIC:
            raise CorruptFileError(
                f"{path}: truncated or unfinished MCAP file (no MCAP magic at its end)"
            )
        opcode, length, summary_start, _, summary_crc = struct.unpack(
            "<BQQQI", source.read(footer_pos, _FOOTER_SIZE)
        )
        if opcode != _FOOTER or length != 20:
            raise _corrupt(path, "no footer record before the end magic")
        opcodes, starts, stops = _walk(source, len(MAGIC), footer_pos)
        ends = [i for i, op in enumerate(opcodes) if op == _DATA_END]
        if not ends:
            raise _corrupt(path, "no DataEnd record")
        data_end = ends[0]
        if stops[data_end] - starts[data_end] < 13 or opcodes[0] != _HEADER:
            raise _corrupt(path, "bad Header or DataEnd record")
        header = source.read(starts[0], stops[0] - starts[0])
        cursor = _Cursor(header, 9, len(header))
        profile, library = cursor.string(), cursor.string()
        self.strict = library.startswith("rtcli/")

        (data_crc,) = struct.unpack("<I", source.read(starts[data_end] + 9, 4))
        if data_crc != 0 and source.crc(0, starts[data_end]) != data_crc:
            raise _corrupt(path, "the data section CRC does not match")
        data_end_stop = stops[data_end]
        if summary_start not in (0, data_end_stop) or (
            summary_start == 0 and data_end != len(opcodes) - 1
        ):
            raise _corrupt(path, "the footer points to no summary section")
        crc = source.crc(data_end_stop, footer_pos + _FOOTER_SIZE - 4)
        if summary_crc not in (0, crc):
            raise _corrupt(path, "the summary CRC does not match")
        if self.strict and (data_crc == 0 or summary_crc == 0):
            raise _corrupt(path, "a CRC is missing in a file written by rtcli")

        chunks: list[_Chunk] = []
        top_messages: list[tuple[int, int]] = []
        i = 1
        while i < data_end:
            opcode, start, stop = opcodes[i], starts[i], stops[i]
            i += 1
            if opcode == _MESSAGE:
                if stop - start < _MESSAGE_PREFIX:
                    raise _corrupt(path, f"a message record at byte {start} is too short")
                top_messages.append((start, stop))
            elif opcode == _CHUNK:
                first = i
                while i < data_end and opcodes[i] == _MESSAGE_INDEX:
                    i += 1
                indexes = (starts[first], stops[i - 1]) if i > first else (stop, stop)
                chunks.append(self._chunk_header(start, stop, indexes))
            elif opcode != _MESSAGE_INDEX:
                self._top_level(opcode, source.read(start, stop - start), start)
            elif chunks:  # a message index apart from its chunk: checked, not used
                _index_offsets(source.read(start, stop - start))
        self._check_allowance(chunks)
        statistics = [
            (starts[k], stops[k]) for k in range(data_end + 1, len(opcodes))
            if opcodes[k] == _STATISTICS
        ]  # fmt: skip
        room = sum(c.size for c in chunks) + sum(b - a for a, b in top_messages)
        self.expected = self._expected(statistics, room // _MESSAGE_PREFIX)
        self._top_messages(top_messages)
        for chunk in chunks:
            self._read_chunk(chunk)
        self.buffer = None
        for start, _ in statistics:
            (message_count,) = struct.unpack("<Q", source.read(start + 9, 8))
            if message_count != self.messages:
                raise _corrupt(
                    path,
                    f"the summary counts {message_count} messages, "
                    f"the data section holds {self.messages}",
                )
        container = Container(
            chunks=len(chunks),
            compressions=tuple(sorted({c.compression or "none" for c in chunks})),
            chunk_bytes=sum(c.size for c in chunks),
            unchunked_messages=len(top_messages),
            summary=summary_start != 0,
        )
        return self._collect(profile, library, container)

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
            name, schema_encoding, text = self.schemas.get(sid, ("", "", ""))
            definition = Definition(topic, encoding, name, schema_encoding, text)
            if self.channels.setdefault(cid, definition) != definition:
                raise _corrupt(self.path, f"channel id {cid} is defined twice")

    def _top_level(self, opcode: int, record: bytes | memoryview, start: int) -> None:
        """A record outside chunks other than a message, chunk or message index (`record`:
        its bytes, opcode and length included; `start`: where it is in the file)."""
        c = _Cursor(record, 9, len(record))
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
            if (crc != 0 or self.strict) and crc != zlib.crc32(memoryview(record)[9 : c.pos - 4]):
                raise _corrupt(self.path, f"the CRC of attachment {name[:40]!r} does not match")
            name = self._unique(name, self.attachments, "attachments")
            self.attachments[name] = Attachment(name, media_type, bytes(record[lo:hi]))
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

    def _chunk_header(self, start: int, stop: int, indexes: tuple[int, int]) -> _Chunk:
        """A chunk's fields, read from its first bytes (not its compressed data)."""
        head = self.source.read(start, min(stop - start, _CHUNK_HEAD))
        c = _Cursor(head, 9, len(head))
        _, _, size, crc = c.unpack("<QQQI")
        length = c.u32()
        if c.pos + length + 8 > len(head) and len(head) < stop - start:  # a long name
            head = self.source.read(start, min(stop - start, c.pos + length + 8))
            c = _Cursor(head, c.pos, len(head))
        compression = c.raw(length).decode("utf-8")
        compressed = c.u64()
        if compressed > stop - start - c.pos:
            raise ValueError(f"a field at byte {start + c.pos} runs past the end of its record")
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
        at = start + c.pos
        return _Chunk(start, (at, at + compressed), size, crc, compression, indexes)

    # -- messages ------------------------------------------------------------------------------

    def _expected(self, statistics: list[tuple[int, int]], room: int) -> dict[int, int]:
        """Messages per channel id that the statistics record gives, as a hint of the
        arrays' sizes ({} without one, or where it asks for more than the `room` for
        messages that the content has; the counts themselves are checked at the end)."""
        if len(statistics) != 1:
            return {}
        start, stop = statistics[0]
        try:
            record = self.source.read(start, stop - start)
            c = _Cursor(record, 9 + 8 + 2 + 4 * 4 + 16, len(record))
            size = c.u32()
            values = c.unpack("<" + "HQ" * (size // 10)) if size % 10 == 0 else ()
            counts = dict(zip(values[0::2], values[1::2], strict=True))
        except (ValueError, struct.error):
            return {}
        if sum(counts.values()) > room:
            return {}
        return counts

    def _check_allowance(self, chunks: list[_Chunk]) -> None:
        """The chunks' declared sizes against the limits, before any is decompressed."""
        declared = sum(c.size for c in chunks)
        allowance = content_allowance(self.source.size)
        if declared > allowance:
            raise _corrupt(
                self.path,
                f"its chunks claim {declared:,} bytes uncompressed from a file of "
                f"{self.source.size:,}, more than rtcli reads (MAX_COMPRESSION_RATIO = "
                f"{MAX_COMPRESSION_RATIO}× the file, or {MIN_CONTENT_ALLOWANCE >> 20} MiB); "
                "a decompression bomb or a damaged size field",
            )

    def _top_messages(self, records: list[tuple[int, int]]) -> None:
        """The message records outside chunks, gathered a few MiB at a time."""
        k = 0
        while k < len(records):
            total, stop = 0, k
            while stop < len(records) and (stop == k or total < _BATCH):
                total += records[stop][1] - records[stop][0]
                stop += 1
            batch = np.empty(total + _PADDING, dtype=np.uint8)
            lengths = np.array([b - a for a, b in records[k:stop]], dtype=np.int64)
            starts = np.cumsum(lengths) - lengths
            for (lo, hi), at in zip(records[k:stop], starts.tolist(), strict=True):
                batch[at : at + hi - lo] = np.frombuffer(self.source.read(lo, hi - lo), np.uint8)
            self._dispatch(batch, starts, lengths)
            k = stop

    def _read_chunk(self, chunk: _Chunk) -> None:
        """Decompress one chunk into the buffer, check it, hand its messages on."""
        blob = self.buffer
        if blob is None or blob.shape[0] < chunk.size + _PADDING:
            blob = np.empty(chunk.size + _PADDING, dtype=np.uint8)
            if chunk.size <= _KEPT_BUFFER:
                self.buffer = blob
        region = blob.data[: chunk.size]
        lo, hi = chunk.compressed
        _decompress_into(region, self.source.read(lo, hi - lo), chunk.compression)
        if (chunk.crc != 0 or self.strict) and zlib.crc32(region) != chunk.crc:
            raise _corrupt(self.path, f"the CRC of the chunk at byte {chunk.at} does not match")
        lo, hi = chunk.indexes
        found = self._indexed_chunk(blob, chunk.size, self.source.read(lo, hi - lo))
        starts, lengths = found if found is not None else self._walk_chunk(blob, chunk.size)
        self._dispatch(blob, starts, lengths)

    def _indexed_chunk(
        self, blob: NDArray[np.uint8], size: int, indexes: bytes | memoryview
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]] | None:
        """The chunk's message records (starts, lengths) found from its message indexes
        (`indexes`: the records after it), all at once, if the indexed offsets are message
        records that tile the chunk exactly (then they are all its records); None (walk the
        chunk) otherwise, e.g. for a chunk with schemas."""
        offsets = _index_offsets(indexes)
        if not offsets:
            return None
        at = np.sort(np.concatenate(offsets))
        if at.size == 0 or at[0] != 0 or at[-1] >= size:
            return None
        length = field_at(blob, at + 1, "<u8")
        ends = at + 9 + length.astype(np.int64)
        if (
            np.any(blob[at] != _MESSAGE)
            or np.any(length < _MESSAGE_PREFIX - 9)
            or np.any(length > size)
            or np.any(ends[:-1] != at[1:])
            or ends[-1] != size
        ):
            return None
        return at, ends - at

    def _walk_chunk(
        self, blob: NDArray[np.uint8], end: int
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The records of one chunk: messages noted by offset, schemas and channels read."""
        header = _RECORD_HEADER.unpack_from
        starts, lengths = array("q"), array("q")
        pos = 0
        while pos < end:
            if pos + 9 > end:
                raise ValueError(f"a record header at byte {pos} of a chunk runs past its end")
            opcode, length = header(blob.data, pos)
            stop = pos + 9 + length
            if stop > end:
                raise ValueError(f"a record at byte {pos} of a chunk runs past its end")
            if opcode == _MESSAGE:
                if length < _MESSAGE_PREFIX - 9:
                    raise ValueError(f"a message record at byte {pos} of a chunk is too short")
                starts.append(pos)
                lengths.append(stop - pos)
            elif opcode in (_SCHEMA, _CHANNEL):
                self._definition(opcode, _Cursor(blob.data, pos + 9, stop))
            else:
                raise ValueError(f"a chunk holds a record of opcode 0x{opcode:02x}")
            pos = stop
        return np.frombuffer(starts, dtype=np.int64), np.frombuffer(lengths, dtype=np.int64)

    def _dispatch(
        self, blob: NDArray[np.uint8], starts: NDArray[np.int64], lengths: NDArray[np.int64]
    ) -> None:
        """Message records at `starts` of `blob` (padded), grouped by channel, to the
        channels' builders."""
        if starts.shape[0] == 0:
            return
        self.messages += starts.shape[0]
        log_time = field_at(blob, starts + 15, "<u8")
        if np.any(log_time >= 2**63):
            raise _corrupt(self.path, "a message has a log time beyond 2^63 ns")
        log_time = log_time.view(np.int64)
        ids = field_at(blob, starts + 9, "<u2")
        sequence = field_at(blob, starts + 11, "<u4")
        groups: list[tuple[int, slice | NDArray[np.int64]]] = [(int(ids[0]), slice(None))]
        if not np.all(ids == ids[0]):
            order = np.argsort(ids, kind="stable")
            cut = np.flatnonzero(np.diff(ids[order])) + 1
            groups = [(int(ids[part[0]]), part) for part in np.split(order, cut)]
        for cid, mine in groups:
            builder = self.builders.get(cid)
            if builder is None:
                expected = self.expected.get(cid, 0)
                definition = self.channels.get(cid)
                builder = ChannelBuilder(cid, definition, expected, self.layouts, self.strict)
                self.builders[cid] = builder
            builder.add(blob, starts[mine], lengths[mine], log_time[mine], sequence[mine])

    def _collect(self, profile: str, library: str, container: Container) -> McapContents:
        """Every channel's messages in log-time order; channels of equal log times share
        one array of them."""
        unknown = sorted(set(self.builders) - set(self.channels))
        if unknown:
            raise _corrupt(self.path, f"messages on undefined channel ids {unknown[:10]}")
        infos: list[TopicInfo] = []
        channels: list[ChannelData] = []
        times: dict[tuple[int, int], list[NDArray[np.int64]]] = {}

        def shared(t: NDArray[np.int64]) -> NDArray[np.int64]:
            alike = times.setdefault((t.shape[0], zlib.crc32(np.ascontiguousarray(t).data)), [])
            same = next((s for s in alike if np.array_equal(s, t)), None)
            if same is None:
                alike.append(t)
            return t if same is None else same

        for cid, definition in sorted(self.channels.items()):
            builder = self.builders.pop(cid, None) or ChannelBuilder(cid, definition)
            builder.definition = definition
            data = builder.finish(self.path, self.strict, shared)
            t = data.log_time
            channels.append(data)
            d = definition
            first, last = (int(t[0]), int(t[-1])) if t.size else (None, None)
            infos.append(
                TopicInfo(
                    d.topic, d.type_name, d.message_encoding, int(t.size), first, last,
                    d.schema_encoding,
                )
            )  # fmt: skip
        return McapContents(
            self.path,
            profile,
            library,
            tuple(infos),
            self.metadata,
            self.attachments,
            container,
            self.strict,
            tuple(channels),
        )


def _walk(source: Source, pos: int, end: int) -> tuple[array[int], array[int], array[int]]:
    """The top-level records of [pos, end) as arrays of opcodes, starts and ends; they must
    tile the range exactly. Their headers are read through a small window, so that walking
    past a chunk does not read it."""
    window = Window(source, end)
    header = _RECORD_HEADER.unpack
    opcodes, starts, stops = array("B"), array("q"), array("q")
    while pos < end:
        if pos + 9 > end:
            raise ValueError(f"a record header at byte {pos} runs past the end")
        opcode, length = header(window.read(pos, 9))
        stop = pos + 9 + length
        if stop > end:
            raise ValueError(f"record (opcode 0x{opcode:02x}) at byte {pos} runs past the end")
        opcodes.append(opcode)
        starts.append(pos)
        stops.append(stop)
        pos = stop
    return opcodes, starts, stops
