"""Building and loading the compiled loop, `_loop.c`: once per machine, into rtcli's cache.

The C file is compiled on first use with the system's C compiler (``$CC``, read as a shell
would split it, else ``cc``; about 0.3 s, stopped with every process it started after
`COMPILE_TIMEOUT`) into rtcli's cache folder (``$RTCLI_CACHE_DIR``, else
``$XDG_CACHE_HOME/rtcli`` or ``~/.cache/rtcli``), named by the digest of the source, the
flags, the compiler and the platform, and loaded with ctypes
(`rtcli.core.control.compiled_loop` calls it).

The cache is verified, not trusted. Beside each library its build records its size and
SHA-256 (``loop-….so.sha256``); a cached library is loaded only if it is a regular file
(opened without following links and without blocking: a FIFO or a link in its place is
no library), this user's and writable by no one else, of the recorded size and digest,
and holds the loop's entry points (and the name still names the file that was checked once
it is loaded). Anything else is removed and built anew. A cache folder that cannot be used
(it cannot be made, is not writable, belongs to another user, or others may write it)
has the loop built for each process alone, and `take_note` says why once a day per cache.
Where no library can be built, `library` says why and the Python loop runs.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import platform
import shlex
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SOURCE = Path(__file__).with_name("_loop.c")
FLAGS = ("-std=c99", "-O3", "-fPIC", "-shared", "-fno-fast-math", "-ffp-contract=off")
"""No fused multiply-adds, no reassociation: the Python loop's operations, in its order."""
COMPILE_TIMEOUT = 30.0
"""s a compile may take (about 0.3 s here) before it and its children are killed."""
NOTE_PERIOD = 86_400.0
"""s between two notes about the same unusable cache (a day)."""
ENTRY_POINTS = ("rtcli_loop", "rtcli_layout")
_RECORD_BYTES = 256
"""Bytes of a digest record read at most."""
_notes: list[str] = []
"""Why this process could not use the cache (for `take_note`)."""


class _BuildError(Exception):
    """No library could be built or loaded; the message says why."""


class _NoCompiler(Exception):
    """`$CC` names no compiler that can run; the message says why."""


class _Unusable(Exception):
    """The cache cannot be used; the message says why."""


def cache_folder() -> Path:
    """Where rtcli keeps what it compiles: ``$RTCLI_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/rtcli``, else ``~/.cache/rtcli``."""
    if os.environ.get("RTCLI_CACHE_DIR"):
        return Path(os.environ["RTCLI_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rtcli"


def install_hint() -> str:
    """The command that installs a C compiler here."""
    if sys.platform == "darwin":
        return "xcode-select --install"
    if sys.platform == "win32":
        return "install MinGW-w64's gcc and set CC=gcc"
    try:
        with open("/etc/os-release", encoding="utf-8", errors="replace") as release:
            text = release.read(65536)
    except OSError:
        text = ""
    ids = " ".join(line.split("=", 1)[1].strip("\"'") for line in text.splitlines()
                   if line.startswith(("ID=", "ID_LIKE=")))  # fmt: skip
    for families, command in (
        (("debian", "ubuntu"), "sudo apt install gcc"),
        (("fedora", "rhel", "centos"), "sudo dnf install gcc"),
        (("alpine",), "sudo apk add gcc musl-dev"),
        (("arch",), "sudo pacman -S gcc"),
        (("suse",), "sudo zypper install gcc"),
    ):
        if any(family in ids.split() for family in families):
            return command
    return "install gcc or clang with the system's package manager"


def _compiler() -> list[str]:
    """The compiler's command: ``$CC`` split as a shell would, else ``cc``."""
    text = os.environ.get("CC")
    if not text:
        return ["cc"]
    try:
        parts = shlex.split(text)
    except ValueError as error:
        raise _NoCompiler(
            f"CC={text!r} cannot be read as a command ({str(error).lower()}); set CC to a "
            "compiler, e.g. CC=gcc"
        ) from None
    if not parts:
        raise _NoCompiler(f"CC={text!r} names no compiler; unset CC or set it to one, e.g. CC=gcc")
    return parts


def _check_runs(compiler: list[str]) -> None:
    """Raise _NoCompiler unless the compiler's program can be run."""
    name = compiler[0]
    install = f"install one: {install_hint()}, or set CC"
    if os.sep in name or (os.altsep is not None and os.altsep in name):
        if not os.path.exists(name):
            raise _NoCompiler(f"no C compiler: {name} not found ({install})")
        if not os.path.isfile(name) or not os.access(name, os.X_OK):
            raise _NoCompiler(f"no C compiler: {name} is not an executable file ({install})")
    elif shutil.which(name) is None:
        raise _NoCompiler(f"no C compiler: {name!r} is not on PATH ({install})")


def library_name(compiler: list[str] | None = None) -> str:
    """The compiled loop's file name: the digest of its source, flags, compiler and
    platform (another rtcli, compiler or machine builds its own)."""
    digest = hashlib.sha256(SOURCE.read_bytes())
    for part in (*FLAGS, *(compiler or _compiler()), platform.machine(), sys.platform):
        digest.update(part.encode() + b"\0")
    return f"loop-{digest.hexdigest()[:16]}.so"


def library() -> tuple[ctypes.CDLL | None, str]:
    """The compiled loop's library (built on first use), or None and why not."""
    try:
        compiler = _compiler()
        _check_runs(compiler)
        name = library_name(compiler)
        folder = cache_folder()
        try:
            _check_cache(folder)
            return _cached(folder / name, compiler), ""
        except _Unusable as unusable:
            _notes.append(str(unusable))
        with tempfile.TemporaryDirectory(prefix="rtcli-") as private:
            return _fresh(Path(private) / name, compiler), ""
    except _NoCompiler as error:
        return None, str(error)
    except (OSError, _BuildError) as error:
        return None, f"the compiled loop could not be built or loaded: {error}"


# --- the cache ----------------------------------------------------------------------------------


def _check_cache(folder: Path) -> None:
    """Raise _Unusable unless `folder` exists (made if need be) as this user's folder, which
    this user may write and no one else may."""
    what = f"rtcli's cache {folder}"
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        info = folder.stat()
    except OSError as error:
        raise _Unusable(f"{what} cannot be made ({error.strerror or error})") from None
    fix = "set RTCLI_CACHE_DIR to a folder of yours"
    if not stat.S_ISDIR(info.st_mode):
        raise _Unusable(f"{what} is not a folder; {fix}")
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        raise _Unusable(f"{what} belongs to another user; {fix}")
    if info.st_mode & 0o022:
        raise _Unusable(
            f"{what} may be written by other users (mode {stat.filemode(info.st_mode)}); "
            f"chmod go-w {folder}, or {fix}"
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise _Unusable(f"{what} is not writable; {fix}")


def _record_of(library: Path) -> Path:
    return library.with_name(library.name + ".sha256")


def _open_regular(path: Path) -> int | None:
    """A read-only descriptor of `path` if it is a regular file of this user's that no one
    else may write (opened without following a link and without blocking on a FIFO)."""
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags | getattr(os, "O_CLOEXEC", 0))
    except OSError:
        return None
    info = os.fstat(fd)
    mine = not hasattr(os, "getuid") or info.st_uid == os.getuid()
    if not stat.S_ISREG(info.st_mode) or not mine or info.st_mode & 0o022:
        os.close(fd)
        return None
    return fd


def _digest(fd: int) -> tuple[int, str]:
    """(size, SHA-256) of the file open as `fd`, read from its start."""
    digest, size = hashlib.sha256(), 0
    os.lseek(fd, 0, os.SEEK_SET)
    while piece := os.read(fd, 1 << 16):
        digest.update(piece)
        size += len(piece)
    return size, digest.hexdigest()


def _recorded(library: Path) -> tuple[int, str] | None:
    """(size, SHA-256) that the build of `library` recorded, or None."""
    fd = _open_regular(_record_of(library))
    if fd is None:
        return None
    try:
        size, _, digest = os.read(fd, _RECORD_BYTES).decode("ascii", "replace").partition(" ")
    finally:
        os.close(fd)
    digest = digest.strip()
    if not size.isdigit() or len(digest) != 64:
        return None
    return int(size), digest


def _cached(library: Path, compiler: list[str]) -> ctypes.CDLL:
    """The verified library of the cache, or one built anew in its place."""
    if os.path.lexists(library):
        loaded = _verified(library)
        if loaded is not None:
            return loaded
        for path in (library, _record_of(library)):
            try:
                path.unlink(missing_ok=True)
            except OSError as error:
                raise _Unusable(f"{path} is in the way ({error.strerror}); remove it") from None
    return _fresh(library, compiler)


def _verified(library: Path) -> ctypes.CDLL | None:
    """`library` loaded if it is what its build recorded and holds the loop, else None."""
    fd = _open_regular(library)
    if fd is None:
        return None
    try:
        recorded = _recorded(library)
        if recorded is None or os.fstat(fd).st_size != recorded[0] or _digest(fd) != recorded:
            return None
        return _load(fd, library)
    finally:
        os.close(fd)


def _load(fd: int, path: Path) -> ctypes.CDLL | None:
    """The library at `path`, open as `fd` and checked, if `path` still names that very file
    before and after it is loaded (the folder is this user's alone: what could swap it is a
    concurrent build of the same bytes) and it holds the loop's entry points."""
    checked = os.fstat(fd)

    def same() -> bool:
        try:
            now = os.lstat(path)
        except OSError:
            return False
        return (now.st_dev, now.st_ino) == (checked.st_dev, checked.st_ino)

    if not same():
        return None
    try:
        loaded = ctypes.CDLL(str(path))
    except OSError:
        return None
    if not same() or not all(hasattr(loaded, name) for name in ENTRY_POINTS):
        return None
    return loaded


def _fresh(library: Path, compiler: list[str]) -> ctypes.CDLL:
    """Compile `SOURCE`, load it, and put it in place as `library` with its record (each by
    a rename: concurrent builds of a sweep's workers each load their own file, and the last
    rename wins)."""
    folder = library.parent
    fd, name = tempfile.mkstemp(dir=folder, prefix=f".{library.name}.", suffix=".tmp")
    built = Path(name)
    try:
        os.close(fd)
        _compile(built, compiler)
        opened = _open_regular(built)
        if opened is None:
            raise _BuildError(f"{built} is not a regular file after the build")
        try:
            size, digest = _digest(opened)
            loaded = _load(opened, built)
        finally:
            os.close(opened)
        if loaded is None:
            raise _BuildError(f"{built} does not load as the compiled loop")
        record = built.with_name(built.name + ".sha256")
        record.write_text(f"{size} {digest}\n", encoding="ascii")
        os.replace(built, library)
        os.replace(record, _record_of(library))
        return loaded
    finally:
        built.unlink(missing_ok=True)
        built.with_name(built.name + ".sha256").unlink(missing_ok=True)


def _compile(output: Path, compiler: list[str]) -> None:
    """Run the compiler on `SOURCE` into `output`, in a process group of its own that is
    killed whole after COMPILE_TIMEOUT (or an interrupt); its messages go to a file, so
    that a child that keeps a pipe open cannot stall the wait."""
    command = [*compiler, *FLAGS, "-o", str(output), str(SOURCE), "-lm"]
    with tempfile.TemporaryFile() as messages:
        try:
            process = subprocess.Popen(
                command, stdin=subprocess.DEVNULL, stdout=messages, stderr=messages,
                start_new_session=True,
            )  # fmt: skip
        except OSError as error:
            raise _BuildError(f"{command[0]}: {error.strerror or error}") from None
        try:
            code = process.wait(timeout=COMPILE_TIMEOUT)
        except subprocess.TimeoutExpired:
            _kill(process)
            raise _BuildError(
                f"{shlex.join(command[:1])} did not finish within {COMPILE_TIMEOUT:g} s (stopped)"
            ) from None
        except BaseException:
            _kill(process)
            raise
        if code != 0:
            messages.seek(0)
            text = messages.read(4096).decode(errors="replace").strip()
            raise _BuildError(f"{' '.join(command)} failed: {text[:300]}")


def _kill(process: subprocess.Popen[bytes]) -> None:
    """Kill the compiler and every process of its group."""
    try:
        if hasattr(os, "killpg"):
            os.killpg(process.pid, signal.SIGKILL)
        else:
            process.kill()
    except OSError:
        pass
    process.wait()


# --- the note about an unusable cache ----------------------------------------------------------


def take_note() -> str | None:
    """Why this process could not use rtcli's cache (the loop was built for it alone, 0.3 s
    a process), once a day per cache and reason: None when nothing is due. Marks it said."""
    if not _notes:
        return None
    note = _notes.pop()
    _notes.clear()
    marker = _marker(note)
    if marker is not None:
        try:
            if time.time() - marker.stat().st_mtime < NOTE_PERIOD:
                return None
        except OSError:
            pass
        with contextlib.suppress(OSError):
            marker.touch()
    return f"{note} (the compiled loop is built for each process alone; said once a day)"


def _marker(note: str) -> Path | None:
    """The file that says when `note` was last said (in a folder of this user's alone), or
    None where there is no such folder."""
    uid = os.getuid() if hasattr(os, "getuid") else 0
    folder = Path(tempfile.gettempdir()) / f"rtcli-notes-{uid}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        info = folder.lstat()
    except OSError:
        return None
    if not stat.S_ISDIR(info.st_mode) or info.st_mode & 0o077 or (
        hasattr(os, "getuid") and info.st_uid != uid
    ):  # fmt: skip
        return None
    return folder / hashlib.sha256(note.encode()).hexdigest()[:16]
