"""Building and loading the compiled loop, `_loop.c`: once per machine, into rtcli's cache.

The C file is compiled on first use with the system's C compiler (``$CC``, else ``cc``;
about 0.3 s) into rtcli's cache folder (``$RTCLI_CACHE_DIR``, else
``$XDG_CACHE_HOME/rtcli`` or ``~/.cache/rtcli``), named by the digest of the source, the
flags, the compiler and the platform (a folder or file that another user may write is not
used: then it is built for the process alone), and loaded with ctypes
(`rtcli.core.control.compiled_loop` calls it).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

SOURCE = Path(__file__).with_name("_loop.c")
FLAGS = ("-std=c99", "-O3", "-fPIC", "-shared", "-fno-fast-math", "-ffp-contract=off")
"""No fused multiply-adds, no reassociation: the Python loop's operations, in its order."""


def cache_folder() -> Path:
    """Where rtcli keeps what it compiles: ``$RTCLI_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/rtcli``, else ``~/.cache/rtcli``."""
    if os.environ.get("RTCLI_CACHE_DIR"):
        return Path(os.environ["RTCLI_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rtcli"


def _compiler() -> list[str]:
    return shlex.split(os.environ.get("CC") or "cc")


class _BuildError(Exception):
    """The compiler refused `SOURCE`."""


def _build(library: Path) -> None:
    """Compile `SOURCE` into `library`, atomically (concurrent builds of a sweep's workers
    each write their own file and the last rename wins: the same bytes)."""
    library.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=library.parent, prefix=f".{library.name}.", suffix=".tmp")
    os.close(fd)
    try:
        command = [*_compiler(), *FLAGS, "-o", name, str(SOURCE), "-lm"]
        done = subprocess.run(command, check=False, capture_output=True, text=True, timeout=120)
        if done.returncode != 0:
            raise _BuildError(f"{' '.join(command)} failed: {done.stderr.strip()[:300]}")
        os.replace(name, library)
    finally:
        Path(name).unlink(missing_ok=True)


def library() -> tuple[ctypes.CDLL | None, str]:
    """The compiled loop's library (built on first use), or None and why not."""
    compiler = _compiler()
    if shutil.which(compiler[0]) is None:
        return None, f"no C compiler: {compiler[0]!r} is not on PATH (set CC to one)"
    name = library_name()
    try:
        try:
            loaded = _load(cache_folder() / name)
        except OSError:  # no cache this user alone may write to: a build for this process
            with tempfile.TemporaryDirectory(prefix="rtcli-") as private:
                loaded = _load(Path(private) / name)
    except (OSError, subprocess.SubprocessError, _BuildError) as error:
        return None, f"the compiled loop could not be built or loaded: {error}"
    return loaded, ""


def library_name() -> str:
    """The compiled loop's file name: the digest of its source, flags, compiler and
    platform (another rtcli, compiler or machine builds its own)."""
    digest = hashlib.sha256(SOURCE.read_bytes())
    for part in (*FLAGS, *_compiler(), platform.machine(), sys.platform):
        digest.update(part.encode() + b"\0")
    return f"loop-{digest.hexdigest()[:16]}.so"


def _load(library: Path) -> ctypes.CDLL:
    """`library`, built first if it is not there yet. Machine code from a file that
    another user could have written is not run: such a file (or folder) is an OSError
    here, and the loop is built for this process alone instead."""
    if library.parent.exists():
        _check_private(library.parent)
    if not library.exists():
        _build(library)
    _check_private(library.parent)
    _check_private(library)
    try:
        return ctypes.CDLL(str(library))
    except OSError:  # damaged (a full disk, a killed build of an older rtcli): built anew
        library.unlink()
        _build(library)
        return ctypes.CDLL(str(library))


def _check_private(path: Path) -> None:
    """Raise PermissionError unless `path` is this user's and no one else may write it."""
    info = path.stat()
    user = os.getuid() if hasattr(os, "getuid") else info.st_uid
    if info.st_uid != user or info.st_mode & 0o022:
        raise PermissionError(f"{path} may be written by another user")
