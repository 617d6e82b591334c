"""The compiled loop's cache is verified, not trusted (issue 20): what lies in the cache in
place of the library (truncated, without the loop's entry points, a link to libc, a FIFO,
a folder) is rebuilt or worked around, never loaded, never hung on; a `$CC` that does not
parse, does not exist or never returns is a warning that says why, and the Python loop
runs; a cache that cannot be used says so once a day, not on every process.

Each case runs rtcli in a child process with its own cache (``RTCLI_CACHE_DIR``) and its
own temporary folder (``TMPDIR``: where the once-a-day notes are kept).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.hostile.checks import PEAK_MB, SKEW_SINE
from tests.hostile.corpus import Outcome, processes_naming, run_rtcli

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")

SLOW = "; replays run the Python loop, about 100× slower than the compiled one"
SMALL = "grid:\n  path: [skew-sine.yaml]\n  adaptive: [false, true]\n"


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache with the library built by rtcli (its record beside it)."""
    cache = tmp_path_factory.mktemp("built") / "cache"
    outcome = run_rtcli(["replay", SKEW_SINE, "-o", "run.mcap", "-q"], cache.parent,
                        env={"RTCLI_CACHE_DIR": str(cache)})  # fmt: skip
    assert outcome.code == 0 and outcome.stderr == "", outcome.stderr
    return cache


def _library(cache: Path) -> Path:
    (library,) = cache.glob("loop-*.so")
    return library


def _replay(folder: Path, cache: Path, **env: str) -> Outcome:
    outcome = run_rtcli(
        ["replay", SKEW_SINE, "-o", "run.mcap", "-q", "--force"], folder, timeout=60,
        env={"RTCLI_CACHE_DIR": str(cache), "TMPDIR": str(folder), **env},
    )  # fmt: skip
    assert outcome.code == 0, outcome.stderr
    assert "Traceback" not in outcome.stderr and outcome.peak_mb <= PEAK_MB
    assert outcome.stdout.startswith("run.mcap: 1001 samples")
    return outcome


def _cache_like(built: Path, tmp_path: Path) -> tuple[Path, Path]:
    """A copy of the built cache, and its library's path."""
    cache = tmp_path / "cache"
    shutil.copytree(built, cache)
    return cache, _library(cache)


def _is_the_loop(library: Path, built: Path) -> bool:
    return library.read_bytes() == _library(built).read_bytes() and not library.is_symlink()


def test_a_truncated_library_is_rebuilt(built: Path, tmp_path: Path) -> None:
    """Issue 20: a truncated loop-*.so crashed every later command with SIGBUS."""
    cache, library = _cache_like(built, tmp_path)
    data = library.read_bytes()
    library.write_bytes(data[: len(data) // 2])
    assert _replay(tmp_path, cache).stderr == ""
    assert _is_the_loop(library, built)


def test_a_library_without_the_loop_is_rebuilt(built: Path, tmp_path: Path) -> None:
    """A library that passes its record (written to match) but lacks rtcli_loop."""
    cache, library = _cache_like(built, tmp_path)
    source = tmp_path / "other.c"
    source.write_text("int rtcli_other(void) { return 1; }\n")
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
    data = library.read_bytes()
    record = library.with_name(library.name + ".sha256")
    record.write_text(f"{len(data)} {hashlib.sha256(data).hexdigest()}\n")
    assert _replay(tmp_path, cache).stderr == ""
    assert _is_the_loop(library, built)


def test_a_link_to_libc_is_replaced_not_followed(built: Path, tmp_path: Path) -> None:
    maps = Path("/proc/self/maps").read_text().split()
    found = [
        word for word in maps if word.startswith("/") and Path(word).name.startswith("libc.so")
    ]
    if not found:
        pytest.skip("no libc mapped in this process")
    libc = Path(found[0]).resolve()
    before = libc.stat()
    cache, library = _cache_like(built, tmp_path)
    library.unlink()
    library.symlink_to(libc)
    assert _replay(tmp_path, cache).stderr == ""
    assert _is_the_loop(library, built)
    after = libc.stat()
    assert (after.st_size, after.st_mtime_ns) == (before.st_size, before.st_mtime_ns)


def test_a_fifo_in_its_place_does_not_hang(built: Path, tmp_path: Path) -> None:
    """Issue 20: the cached library replaced by a FIFO hung every command."""
    cache, library = _cache_like(built, tmp_path)
    library.unlink()
    os.mkfifo(library)
    started = time.monotonic()
    assert _replay(tmp_path, cache).stderr == ""
    assert time.monotonic() - started < 30
    assert _is_the_loop(library, built)


@pytest.mark.parametrize(
    ("cc", "reason"),
    [
        ("   ", "CC='   ' names no compiler; unset CC or set it to one, e.g. CC=gcc"),
        (
            '"cc',
            "CC='\"cc' cannot be read as a command (no closing quotation); set CC to a "
            "compiler, e.g. CC=gcc",
        ),
        ("/nonexistent", "no C compiler: /nonexistent not found (install one: "),
        ("no-such-cc", "no C compiler: 'no-such-cc' is not on PATH (install one: "),
    ],
    ids=["blank", "unquoted", "absent-path", "absent-name"],
)
def test_a_cc_that_cannot_run_is_one_warning_and_the_python_loop(
    tmp_path: Path, cc: str, reason: str
) -> None:
    from rtcli.core.control.loop_build import install_hint

    outcome = _replay(tmp_path, tmp_path / "cache", CC=cc)
    (warning,) = outcome.stderr.splitlines()
    assert warning.startswith(f"Warning: {reason}"), warning
    assert warning.endswith(SLOW)
    if "install one" in reason:
        assert f"(install one: {install_hint()}, or set CC)" in warning


def test_a_cc_that_never_returns_is_stopped_with_its_children(tmp_path: Path) -> None:
    marker = tmp_path / "never-returns"
    script = tmp_path / "cc"
    sleeper = f'"{sys.executable}" -c "import time; time.sleep(3600)" "{marker}"'
    script.write_text(f"#!/bin/sh\n{sleeper} &\nwait\n")
    script.chmod(0o755)
    prelude = "import rtcli.core.control.loop_build as b\nb.COMPILE_TIMEOUT = 2.0\n"
    started = time.monotonic()
    outcome = run_rtcli(
        ["replay", SKEW_SINE, "-o", "run.mcap", "-q"], tmp_path, prelude, timeout=60,
        env={"RTCLI_CACHE_DIR": str(tmp_path / "cache"), "CC": str(script)},
    )  # fmt: skip
    assert outcome.code == 0, outcome.stderr
    assert time.monotonic() - started < 30
    (warning,) = outcome.stderr.splitlines()
    assert warning == (
        "Warning: the compiled loop could not be built or loaded: "
        f"{script} did not finish within 2 s (stopped){SLOW}"
    )
    assert processes_naming(str(marker)) == []  # the compiler's own child killed too
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == []  # nothing half-built


def _sweep(folder: Path, cache: Path) -> Outcome:
    spec = folder / "sweep.yaml"
    spec.write_text(SMALL)
    outcome = run_rtcli(
        ["sweep", spec, "-o", "s.mcap", "-q", "--force", "--workers", "1"], folder,
        env={"RTCLI_CACHE_DIR": str(cache), "TMPDIR": str(folder)},
    )  # fmt: skip
    assert outcome.code == 0, outcome.stderr
    assert "Traceback" not in outcome.stderr and outcome.peak_mb <= PEAK_MB
    return outcome


def _unusable(kind: str, folder: Path) -> tuple[Path, str]:
    cache = folder / "cache"
    cache.mkdir()
    if kind == "world-writable":
        cache.chmod(0o777)
        return cache, f"rtcli's cache {cache} may be written by other users (mode drwxrwxrwx)"
    if os.getuid() != 0:
        pytest.skip("making a folder another user's needs root")
    os.chown(cache, 12345, 12345)
    return cache, f"rtcli's cache {cache} belongs to another user"


@pytest.mark.parametrize("kind", ["world-writable", "foreign"])
def test_an_unusable_cache_says_so_once_a_day(tmp_path: Path, kind: str) -> None:
    cache, said = _unusable(kind, tmp_path)
    first = _sweep(tmp_path, cache)
    (warning,) = first.stderr.splitlines()
    assert warning.startswith(f"Warning: {said}"), warning
    assert warning.endswith("(the compiled loop is built for each process alone; said once a day)")
    assert _sweep(tmp_path, cache).stderr == ""  # said once
    assert not any(p.name.startswith("loop-") for p in cache.iterdir())  # nothing planted


def test_a_folder_in_the_librarys_place_is_worked_around(built: Path, tmp_path: Path) -> None:
    cache, library = _cache_like(built, tmp_path)
    library.unlink()
    library.mkdir()
    (library / "inside").touch()
    outcome = _sweep(tmp_path, cache)
    (warning,) = outcome.stderr.splitlines()
    assert warning.startswith(f"Warning: {library} is in the way ("), warning
    assert library.is_dir() and (library / "inside").exists()  # not removed: not rtcli's
