"""Where the reader's bytes come from: an open regular file read piece by piece, or bytes
already in memory, behind one interface (`Source`), so that a file is never held whole.

`open_source` opens an MCAP input as `rtcli.io.input_files.open_regular` does (a FIFO, a
device, a socket or a folder refused by name, nothing waits on a pipe) and refuses a file
larger than `MAX_MCAP_BYTES` before it reads a byte; reads stay within the size the file
had when it was opened, whatever it grows by meanwhile.
"""

from __future__ import annotations

import os
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Protocol

from rtcli.core.limits import MAX_MCAP_BYTES
from rtcli.io.input_files import open_regular, read_exactly
from rtcli.io.mcap.records import McapFileError

_CRC_BLOCK = 1 << 20
"""Bytes read at once while a CRC is computed over a file's range."""
_WINDOW = 1 << 13
"""Bytes read at once while walking a file's records (a record header is 9 bytes)."""


class Source(Protocol):
    """`size` bytes, read by range."""

    size: int

    def read(self, position: int, size: int) -> bytes | memoryview:
        """The `size` bytes at `position` (within the source)."""
        ...

    def crc(self, start: int, stop: int) -> int:
        """The CRC-32 of the bytes [start, stop)."""
        ...


def _check_range(source: Source, position: int, size: int) -> None:
    if position < 0 or size < 0 or position + size > source.size:
        raise ValueError(f"a read of {size} bytes at byte {position} runs past the end")


class BytesSource:
    """Bytes in memory (`parse_mcap`): reads are views, never copies."""

    def __init__(self, data: bytes | bytearray | memoryview) -> None:
        self.view = memoryview(data).cast("B")
        self.size = self.view.nbytes

    def read(self, position: int, size: int) -> memoryview:
        _check_range(self, position, size)
        return self.view[position : position + size]

    def crc(self, start: int, stop: int) -> int:
        return zlib.crc32(self.read(start, stop - start))


class FileSource:
    """An open regular file of `size` bytes at open time, read with `pread`."""

    def __init__(self, fd: int, size: int, path: Path) -> None:
        self.fd, self.size, self.path = fd, size, path

    def read(self, position: int, size: int) -> bytes:
        _check_range(self, position, size)
        return read_exactly(self.fd, position, size, self.path, McapFileError)

    def crc(self, start: int, stop: int) -> int:
        _check_range(self, start, stop - start)
        buffer = bytearray(min(_CRC_BLOCK, max(stop - start, 0)))
        view = memoryview(buffer)
        crc = 0
        position = start
        try:
            while position < stop:
                part = view[: min(len(buffer), stop - position)]
                got = os.preadv(self.fd, [part], position)
                if got <= 0:
                    raise McapFileError(f"{self.path}: the file shrank while it was read")
                crc = zlib.crc32(part[:got], crc)
                position += got
        except OSError as failure:
            raise McapFileError(
                f"{self.path}: cannot read: {failure.strerror or failure}"
            ) from None
        return crc


class Window:
    """Small reads at increasing positions of a source, served from one buffered window."""

    def __init__(self, source: Source, end: int) -> None:
        self.source, self.end = source, end
        self.start = 0
        self.data: bytes | memoryview = b""

    def read(self, position: int, size: int) -> bytes | memoryview:
        """`size` bytes at `position` (at most up to `end`: fewer if the range passes it)."""
        size = max(0, min(size, self.end - position))
        offset = position - self.start
        if offset < 0 or offset + size > len(self.data):
            self.start, offset = position, 0
            self.data = self.source.read(position, min(max(size, _WINDOW), self.end - position))
        return self.data[offset : offset + size]


@contextmanager
def open_source(path: Path) -> Iterator[FileSource]:
    """The MCAP input at `path`, open while the block runs (see the module docstring)."""

    def missing() -> McapFileError:
        return McapFileError(f"{path}: no such file")

    fd, size = open_regular(path, "MCAP file", missing, McapFileError)
    try:
        if size > MAX_MCAP_BYTES:
            raise McapFileError(
                f"{path}: {size:,} bytes, more than MAX_MCAP_BYTES = {MAX_MCAP_BYTES:,} "
                f"({MAX_MCAP_BYTES >> 30} GiB), the largest MCAP file rtcli reads",
                hint="the limit is fixed in rtcli/core/limits.py",
            )
        yield FileSource(fd, size, path)
    finally:
        os.close(fd)
