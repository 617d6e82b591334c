"""Writing an output so that nothing is lost: all of it or none of it, never over a file
the user did not mean to replace.

- `check_target` refuses, before any work: a missing folder, a folder as the output, a
  symbolic link as the output (dangling or not: rtcli writes regular files and never
  replaces a link nor writes through one), anything else that is not a regular file (a
  device such as /dev/null, a FIFO, a socket: --force replaces regular files only), a name
  longer than the folder allows, and an existing output without --force.
- `check_distinct` refuses two outputs of one command that are the same file (``-o
  out.csv --table out.csv``), before any work.
- `write_atomically` writes the bytes to a temporary file beside the output
  (``.NAME.XXXXXXXX.tmp``, or ``.rtcli.XXXXXXXX.tmp`` when NAME is too long for that),
  syncs it, and commits it in one step: without --force by a hard link to the final name,
  which fails if anything took the name meanwhile, so that of two writers of the same
  output only one can succeed (on a filesystem without hard links the name is first
  claimed with O_EXCL); with --force by a rename over it. On any error or interrupt before
  the commit, the temporary file is removed and the output is untouched.
- Once the commit has begun the output is complete or about to be: `commit_begun()` tells
  the command line's signal handling that an interrupt no longer changes the outcome.
"""

from __future__ import annotations

import errno
import os
import shlex
import stat
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path

from rtcli.core.errors import InvalidInputError, Option

_TEMPORARY_EXTRA = len("..XXXXXXXX.tmp")
"""Bytes that the temporary name adds to the output's name."""

_NO_HARD_LINKS = frozenset({errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.ENOSYS})
"""`link` errors of a filesystem without hard links (FAT, some network mounts)."""

_commits: list[Path] = []
"""Outputs whose commit this process has begun, in order."""


class OutputExistsError(InvalidInputError):
    """The output exists and --force was not given."""


def commit_begun() -> bool:
    """Whether this process has begun to commit an output (it is then complete on disk, or
    will be in a moment, whatever happens to the process)."""
    return bool(_commits)


def forget_commits() -> None:
    """The outputs committed so far are complete: let an interrupt stop the process again
    (for a command that goes on to compute another output, e.g. `replay --generations`)."""
    _commits.clear()


def _name_limit(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def check_target(output: Path, force: bool) -> None:
    """Refuse an output that cannot or must not be written (see the module's docstring)."""
    name = os.fsencode(output.name)
    try:
        folder_ok = output.parent.is_dir()
        limit = _name_limit(output.parent) if folder_ok else 255
        if len(name) > limit:
            raise InvalidInputError(
                f"{output.name[:40]}…: a file name of {len(name)} bytes; the folder allows {limit}",
                hint="choose a shorter -o",
            )
        if not folder_ok:
            raise _missing_folder(output)
        if output.is_symlink():
            raise InvalidInputError(
                f"{output}: is a symbolic link; rtcli writes regular files and does not "
                "replace or follow links",
                hint=f"give the file it points to ({os.path.realpath(output)}) or remove the link",
            )
        if output.is_dir():
            raise InvalidInputError(f"{output}: is a folder, not a file")
        exists = output.exists()
        if exists:
            _check_regular(output)
    except OSError as error:
        raise InvalidInputError(f"{output}: cannot write: {error.strerror or error}") from None
    if exists and not force:
        raise OutputExistsError(
            (f"{output}: exists; use ", Option("force", True), " to overwrite"),
            hint=("or choose another ", Option("output")),
        )


def _missing_folder(output: Path) -> InvalidInputError:
    """The error of an output whose folder is missing, or is a file."""
    parent = output.parent
    if parent.exists() or parent.is_symlink():
        return InvalidInputError(f"{output}: {parent} is not a folder")
    return InvalidInputError(
        f"{output}: folder {parent} does not exist",
        hint=f"create it first: mkdir -p {shlex.quote(str(parent))}",
    )


_KINDS = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISLNK, "a symbolic link"),
)


def _check_regular(output: Path) -> None:
    """Refuse an existing `output` that is not a regular file (never replaced, --force or
    not)."""
    mode = os.lstat(output).st_mode
    if stat.S_ISREG(mode):
        return
    kind = next((name for test, name in _KINDS if test(mode)), "not a regular file")
    raise InvalidInputError(
        f"{output}: is {kind}, not a regular file; rtcli writes regular files and replaces "
        "no other kind (--force included)",
        hint="choose another -o",
    )


def _identity(path: Path) -> tuple[str, tuple[int, int] | None]:
    """What names one file: its folder's real path and its name, and (when it exists) its
    device and inode."""
    try:
        info = os.stat(path)
        inode: tuple[int, int] | None = (info.st_dev, info.st_ino)
    except OSError:
        inode = None
    return os.path.join(os.path.realpath(path.parent), path.name), inode


def check_distinct(outputs: Mapping[str, Path]) -> None:
    """Refuse two outputs of one command (by option: {"-o": path, "--table": path}) that
    name the same file, before any work (else the second would replace the first)."""
    seen: dict[object, str] = {}
    for option, path in outputs.items():
        name, inode = _identity(path)
        for key in (name, inode):
            if key is not None and key in seen:
                raise InvalidInputError(
                    f"{option} {path}: is also {seen[key]}; each output needs a file of its own",
                    hint=f"choose another {option}",
                )
        seen[name] = f"{option} {path}"
        if inode is not None:
            seen[inode] = seen[name]


def _temporary(output: Path) -> tuple[int, Path]:
    """A new temporary file beside `output`: its descriptor and path."""
    long_name = len(os.fsencode(output.name)) + _TEMPORARY_EXTRA > _name_limit(output.parent)
    prefix = ".rtcli." if long_name else f".{output.name}."
    fd, name = tempfile.mkstemp(dir=output.parent, prefix=prefix, suffix=".tmp")
    return fd, Path(name)


def _commit(tmp: Path, output: Path, force: bool) -> None:
    """Put the complete temporary file in place as `output` (see the module's docstring)."""
    _commits.append(output)
    try:
        if force:
            if os.path.lexists(output):
                _check_regular(output)  # it may have changed since check_target
            os.replace(tmp, output)
            return
        try:
            os.link(tmp, output)
        except OSError as error:
            if error.errno not in _NO_HARD_LINKS:
                raise
            os.close(os.open(output, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
            os.replace(tmp, output)
        else:
            tmp.unlink()
    except BaseException:
        _commits.pop()
        raise


def write_atomically(output: Path, data: bytes | Iterable[bytes], force: bool) -> None:
    """`data` (bytes, or consecutive pieces of them) to a temporary file beside `output`,
    synced, then committed as `output`; on
    any error (an interrupt included) before the commit the temporary file is removed and
    `output` is untouched. Raises OutputExistsError if, without `force`, the output
    appeared while the command ran."""
    check_target(output, force)
    tmp: Path | None = None
    try:
        fd, tmp = _temporary(output)
        with os.fdopen(fd, "wb") as handle:
            handle.writelines([data] if isinstance(data, bytes) else data)
            handle.flush()
            os.fsync(handle.fileno())
        mask = os.umask(0)
        os.umask(mask)
        tmp.chmod(0o666 & ~mask)
        _commit(tmp, output, force)
    except FileExistsError:
        raise OutputExistsError(
            (f"{output}: was created by another program while rtcli worked; nothing was "
             "written (use ", Option("force", True), " to overwrite it)"),
        ) from None  # fmt: skip
    except OSError as error:
        raise InvalidInputError(f"{output}: cannot write: {error.strerror or error}") from None
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
