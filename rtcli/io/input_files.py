"""Opening an input file: only a regular file is read, and never beyond a size fixed before
the first byte is read.

`open_regular` refuses a folder, a FIFO, a socket or a device by name before it is opened
(opening some devices has effects of its own) and again from the opened descriptor's
`fstat` (the name may have been replaced in between); a FIFO is opened non-blocking, so
that nothing waits for a writer. The size it returns is the descriptor's at that moment:
readers read no more than that even if the file grows, and check it against their limit
before they read. Every failure is an `InvalidInputError` (or the subclass a reader asks
for) naming the file, never an `OSError`.
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Callable
from pathlib import Path

from rtcli.core.errors import InvalidInputError

_OPEN_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
)


def _kind(mode: int) -> str | None:
    """What a non-regular file is ("a character device", ...), None for a regular file."""
    if stat.S_ISREG(mode):
        return None
    return next((name for test, name in _KINDS if test(mode)), "not a file")


def _refusal(path: Path, kind: str, what: str, error: type[InvalidInputError]) -> InvalidInputError:
    return error(
        f"{path}: not a regular file ({kind}); rtcli reads {what}s only from regular files",
        hint="save what a pipe or device gives to a file first, and give that file",
    )


Missing = Callable[[], InvalidInputError]
"""The error for a file that does not exist (made only then: its hint may look around)."""


def open_regular(
    path: Path,
    what: str,
    missing: Missing,
    error: type[InvalidInputError] = InvalidInputError,
) -> tuple[int, int]:
    """(descriptor, size in bytes) of the regular file at `path`, opened for reading.

    `what` names the input in messages ("profile", "MCAP file"); `missing()` is raised for
    a file that does not exist, `error` for every other failure. The caller closes the
    descriptor.
    """
    try:
        kind = _kind(os.stat(path).st_mode)
    except FileNotFoundError:
        raise missing() from None
    except OSError as failure:
        raise error(f"{path}: cannot read: {failure.strerror or failure}") from None
    except ValueError:  # a NUL byte in the name
        raise error(f"{str(path)!r}: not a file name (it holds a NUL byte)") from None
    if kind is not None:
        raise _refusal(path, kind, what, error)
    try:
        fd = os.open(path, _OPEN_FLAGS)
    except FileNotFoundError:
        raise missing() from None
    except OSError as failure:
        if failure.errno == errno.ENXIO:  # a socket put in place after the check above
            raise _refusal(path, "a socket", what, error) from None
        raise error(f"{path}: cannot read: {failure.strerror or failure}") from None
    try:
        status = os.fstat(fd)
        kind = _kind(status.st_mode)
        if kind is not None:
            raise _refusal(path, kind, what, error)
    except BaseException:
        os.close(fd)
        raise
    return fd, status.st_size


def read_regular(
    path: Path,
    what: str,
    missing: Missing,
    limit: int,
    too_large: Callable[[int], InvalidInputError],
) -> bytes:
    """The bytes of the regular file at `path` (at most its size when it was opened), or
    `too_large(size)` raised before any is read when it holds more than `limit` bytes."""
    error = InvalidInputError
    fd, size = open_regular(path, what, missing, error)
    try:
        if size > limit:
            raise too_large(size)
        return read_exactly(fd, 0, size, path, error)
    finally:
        os.close(fd)


def read_exactly(
    fd: int, position: int, size: int, path: Path, error: type[InvalidInputError]
) -> bytes:
    """`size` bytes at `position` of the open file `fd` (a file that shrank meanwhile is an
    `error`; what it grew by is not read)."""
    parts: list[bytes] = []
    got = 0
    try:
        while got < size:
            part = os.pread(fd, size - got, position + got)
            if not part:
                raise error(
                    f"{path}: the file shrank while it was read ({got:,} of {size:,} bytes)"
                )
            parts.append(part)
            got += len(part)
    except OSError as failure:
        raise error(f"{path}: cannot read: {failure.strerror or failure}") from None
    return parts[0] if len(parts) == 1 else b"".join(parts)
