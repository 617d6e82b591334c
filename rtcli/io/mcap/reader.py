"""Reading MCAP: `read_mcap` and `parse_mcap` validate a file and return its `McapContents`.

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
from rtcli.io.mcap.contents import (
    Attachment,
    Container,
    McapContents,
    TopicInfo,
    _ChannelData,
    _gather,
)
from rtcli.io.mcap.records import (
    _ATTACHMENT,
    _CHANNEL,
    _CHUNK,
    _DATA_END,
    _FOOTER,
    _FOOTER_SIZE,
    _HEADER,
    _INDEX_ENTRY,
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
        import lz4.frame  # type: ignore[import-untyped]

        decompressor = lz4.frame.LZ4FrameDecompressor()
        part = decompressor.decompress(bytes(data), max_length=size)
        filled = len(part)
        out[:filled] = part
        extra = b"" if decompressor.eof else b"?"
    if filled != size or extra:
        raise ValueError("a chunk does not decompress to its declared size")
