"""Writing an output so that nothing is lost: all of it or none of it, never over a file
the user did not mean to replace."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from rtcli.core.errors import InvalidInputError


class OutputExistsError(InvalidInputError):
    """The output exists and --force was not given."""


def check_target(output: Path, force: bool) -> None:
    """Refuse a missing folder, a folder as the target, or an existing file without force."""
    if not output.parent.is_dir():
        raise InvalidInputError(f"{output}: folder {output.parent} does not exist")
    if output.is_dir():
        raise InvalidInputError(f"{output}: is a folder, not a file")
    if output.exists() and not force:
        raise OutputExistsError(
            f"{output}: exists; use --force to overwrite", hint="or choose another -o"
        )


def write_atomically(output: Path, data: bytes, force: bool) -> None:
    """`data` to a temporary file beside `output`, synced, then renamed over it; on any
    error (Ctrl-C included) the temporary file is removed and `output` is untouched."""
    check_target(output, force)
    tmp: Path | None = None
    try:
        fd, name = tempfile.mkstemp(dir=output.parent, prefix=f".{output.name}.", suffix=".tmp")
        tmp = Path(name)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        mask = os.umask(0)
        os.umask(mask)
        tmp.chmod(0o666 & ~mask)
        os.replace(tmp, output)
    except BaseException as error:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        if isinstance(error, OSError):
            raise InvalidInputError(f"{output}: cannot write: {error.strerror}") from None
        raise
