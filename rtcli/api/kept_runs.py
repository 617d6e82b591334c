"""A sweep's run files (``--keep-runs DIR``): all of them or none, never over a file the user
did not mean to replace, and nothing left behind however the sweep ends.

- **Names.** Run k's file is ``run-0007.mcap`` (``run-0007-3.mcap`` for the third of several
  generations); `KeptNames` tells whether a name is one of them without listing them all
  (a sweep may keep millions).
- **Checks before any work** (`check_folder`, `check_collisions`): the folder exists; none
  of the names is taken (with --force: only by a regular file); no other output of the
  command (``-o``, ``--table``) is one of them.
- **Staging.** Workers write into a hidden folder inside DIR (``.rtcli-sweep-XXXXXXXX``);
  when every run is done its files (only the names above, of runs that did not fail: never
  a dead worker's ``.tmp``) are moved in, and the folder removed. If the sweep is killed
  (``kill -9`` included) a janitor removes the staging folder: a small process that waits
  for the end of a pipe whose write end only the sweep and its forked workers hold (so it
  wakes once every writer of the folder is gone), in a session of its own (a terminal's
  Ctrl-C does not reach it). A staging folder whose owner is gone is also removed by the
  next sweep into DIR (its lock is free).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

from rtcli.core.errors import InvalidInputError
from rtcli.core.study.sweep import SweepRun
from rtcli.io.atomic import OutputExistsError, check_target

STAGING_PREFIX = ".rtcli-sweep-"
LOCK_NAME = ".lock"
STALE_UNLOCKED = 3600.0
"""s: a staging folder without a lock (an older rtcli's) is removed once this old."""
_NAME = re.compile(r"run-(\d+)(?:-(\d+))?\.mcap")
JANITOR = """
import os, shutil, signal, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
while sys.stdin.buffer.read(65536):
    pass
for _ in range(100):
    shutil.rmtree(sys.argv[1], ignore_errors=True)
    if not os.path.lexists(sys.argv[1]):
        break
    time.sleep(0.05)
"""
"""The janitor's program: at the end of its stdin, remove the folder it was given."""


@dataclass(frozen=True)
class KeptNames:
    """The file names of a sweep's kept runs: ``run-{index:0{width}d}.mcap``, or
    ``…-{generation}.mcap`` for a run of several generations."""

    generations: tuple[int, ...]
    """Generations of each run, by index."""

    @classmethod
    def of(cls, runs: Sequence[SweepRun]) -> KeptNames:
        """The names of `runs` (numbered 0 … N−1)."""
        return cls(tuple(r.generations for r in runs))

    @property
    def width(self) -> int:
        """Digits of the run numbers (at least 4)."""
        return max(4, len(str(len(self.generations) - 1)))

    def stem(self, index: int) -> str:
        """'run-0007'."""
        return f"run-{index:0{self.width}d}"

    def name(self, index: int, generation: int) -> str:
        """The file of run `index`'s replay `generation` (from 1)."""
        stem = self.stem(index)
        return f"{stem}.mcap" if self.generations[index] == 1 else f"{stem}-{generation}.mcap"

    def index_of(self, name: str) -> int | None:
        """The run whose file `name` is, or None if it is none of them."""
        match = _NAME.fullmatch(name)
        if match is None:
            return None
        index = int(match.group(1))
        if index >= len(self.generations) or match.group(1) != self.stem(index)[4:]:
            return None
        generation = match.group(2)
        if generation is None:
            return index if self.generations[index] == 1 else None
        ok = self.generations[index] > 1 and str(int(generation)) == generation
        return index if ok and 1 <= int(generation) <= self.generations[index] else None


def _same_folder(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def check_collisions(folder: Path, names: KeptNames, outputs: Mapping[str, Path]) -> None:
    """Refuse an output of the command (by its option, e.g. ``-o``) that is one of the
    kept runs' files."""
    for option, path in outputs.items():
        if names.index_of(path.name) is not None and _same_folder(path.parent, folder):
            raise InvalidInputError(
                f"{option} {path}: is also a run file that --keep-runs {folder} writes",
                hint="choose another name, or another folder for the runs",
            )


def check_folder(folder: Path, names: KeptNames, force: bool) -> None:
    """Refuse a keep folder that is missing, or that holds a kept run's name (without
    `force`; with it, where that name is not a regular file). Stale staging folders of
    killed sweeps are removed on the way."""
    if not folder.is_dir():
        raise InvalidInputError(
            f"--keep-runs {folder}: no such folder", hint=f"create it first: mkdir -p {folder}"
        )
    try:
        entries = sorted(os.listdir(folder))
    except OSError as error:
        raise InvalidInputError(f"--keep-runs {folder}: cannot read: {error.strerror}") from None
    for entry in entries:
        if entry.startswith(STAGING_PREFIX):
            _remove_if_stale(folder / entry)
        elif names.index_of(entry) is not None:
            if not force:
                raise OutputExistsError(
                    f"{folder / entry}: exists; use --force to overwrite",
                    hint="or choose another --keep-runs folder",
                )
            check_target(folder / entry, force)


def _remove_if_stale(staging: Path) -> None:
    """Remove a staging folder whose sweep is gone (its lock free; or, without a lock, one
    older than STALE_UNLOCKED)."""
    try:
        info = staging.lstat()
        if not os.path.isdir(staging) or staging.is_symlink():
            return
        lock = staging / LOCK_NAME
        if lock.exists():
            if not _lock_is_free(lock):
                return
        elif time.time() - info.st_mtime < STALE_UNLOCKED:
            return
    except OSError:
        return
    shutil.rmtree(staging, ignore_errors=True)


def _lock_is_free(lock: Path) -> bool:
    try:
        import fcntl
    except ImportError:  # not POSIX: left for the janitor
        return False
    fd = os.open(lock, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    finally:
        os.close(fd)
    return True


@dataclass
class Staging:
    """The staging folder of one sweep's kept runs (a context manager: created on entry,
    removed on exit, however the sweep ends)."""

    folder: Path
    names: KeptNames
    force: bool
    path: Path = field(init=False)
    _lock: int | None = field(default=None, init=False)
    _janitor: subprocess.Popen[bytes] | None = field(default=None, init=False)
    _linked: list[Path] = field(default_factory=list, init=False)

    def __enter__(self) -> Staging:
        self.path = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=self.folder))
        try:
            self._lock = os.open(self.path / LOCK_NAME, os.O_CREAT | os.O_WRONLY, 0o600)
            try:
                import fcntl

                fcntl.flock(self._lock, fcntl.LOCK_EX)
            except ImportError:
                pass
            self._janitor = subprocess.Popen(
                [sys.executable, "-I", "-S", "-c", JANITOR, os.path.abspath(self.path)],
                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True,
            )  # fmt: skip
        except BaseException:
            self._cleanup()
            raise
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: TracebackType | None) -> None:  # fmt: skip
        self._cleanup()

    def _cleanup(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None
        if self._janitor is not None:
            assert self._janitor.stdin is not None
            self._janitor.stdin.close()
            try:
                self._janitor.wait(timeout=5)
            except subprocess.TimeoutExpired:  # a forked worker still holds the pipe
                self._janitor.kill()
                self._janitor.wait()
            self._janitor = None

    def files(self, keep: Callable[[int], bool]) -> Iterator[str]:
        """The kept runs' files in the staging folder, sorted, of the runs `keep` says."""
        for name in sorted(os.listdir(self.path)):
            index = self.names.index_of(name)
            if index is not None and keep(index):
                yield name

    def commit(self, keep: Callable[[int], bool]) -> None:
        """Move the files of the runs `keep` says into the folder: without --force by hard
        links that fail if a name was taken meanwhile (then the ones moved are taken
        back); with --force over regular files only."""
        try:
            for name in self.files(keep):
                target = self.folder / name
                if self.force:
                    check_target(target, True)
                    os.replace(self.path / name, target)
                else:
                    os.link(self.path / name, target)
                    self._linked.append(target)
        except FileExistsError as error:
            self.rollback()
            raise OutputExistsError(
                f"{error.filename2 or error.filename}: was created by another program while "
                "the sweep ran; no run file was kept (use --force to overwrite it)"
            ) from None
        except OSError as error:
            self.rollback()
            raise InvalidInputError(
                f"--keep-runs {self.folder}: cannot write: {error.strerror or error}"
            ) from None
        except BaseException:
            self.rollback()
            raise

    def rollback(self) -> None:
        """Take back the files `commit` linked into the folder (not those it replaced)."""
        for target in self._linked:
            target.unlink(missing_ok=True)
        self._linked.clear()
