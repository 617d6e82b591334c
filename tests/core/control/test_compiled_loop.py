"""The compiled loop is built once, where rtcli's cache says, and a machine without a C
compiler runs the Python loop instead (its numbers: tests/core/control/test_twin_loops.py)."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from rtcli.core.control import compiled_loop, loop_build
from rtcli.core.control.replay import ReplaySettings, replay
from rtcli.core.study.statistics import rms
from tests.physics import (
    default_profile,
    schedule_for,
    shipped_path,
)


def test_the_compiled_loop_is_built_here() -> None:
    """CI's machine has a C compiler: the compiled loop must run there, not fall back."""
    assert compiled_loop.available(), compiled_loop.unavailable_reason()


@pytest.fixture
def rebuilt() -> Iterator[None]:
    """The library looked for again after the test changes the environment, and again
    after it."""
    compiled_loop._library.cache_clear()
    yield
    compiled_loop._library.cache_clear()


def test_the_loop_is_built_once_into_the_cache_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, rebuilt: None
) -> None:
    monkeypatch.setenv("RTCLI_CACHE_DIR", str(tmp_path / "cache"))
    assert compiled_loop.available()
    library, record = sorted((tmp_path / "cache").iterdir())  # the library, its digest
    assert library.name.startswith("loop-") and library.suffix == ".so"
    assert record.name == library.name + ".sha256"
    built = library.stat().st_mtime_ns
    compiled_loop._library.cache_clear()
    assert compiled_loop.available()
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == [library.name, record.name]
    assert library.stat().st_mtime_ns == built  # loaded, not compiled again


def test_a_damaged_library_in_the_cache_is_built_anew(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, rebuilt: None
) -> None:
    monkeypatch.setenv("RTCLI_CACHE_DIR", str(tmp_path))
    damaged = tmp_path / loop_build.library_name()
    damaged.write_bytes(b"\x7fELF truncated")
    damaged.chmod(0o600)
    assert compiled_loop.available(), compiled_loop.unavailable_reason()
    assert damaged.stat().st_size > 1000  # a library again


def test_without_a_cache_folder_the_loop_is_built_for_the_process_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, rebuilt: None
) -> None:
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    monkeypatch.setenv("RTCLI_CACHE_DIR", str(blocked / "cache"))  # cannot be made
    assert compiled_loop.available(), compiled_loop.unavailable_reason()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_a_cache_others_may_write_to_is_not_loaded_from(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, rebuilt: None
) -> None:
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    monkeypatch.setenv("RTCLI_CACHE_DIR", str(shared))
    planted = shared / loop_build.library_name()
    planted.write_bytes(b"not a library")
    assert compiled_loop.available(), compiled_loop.unavailable_reason()
    assert [p.name for p in shared.iterdir()] == [planted.name]  # built privately instead


def test_without_a_compiler_the_python_loop_runs_with_the_same_numbers(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, rebuilt: None
) -> None:
    monkeypatch.setenv("RTCLI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "no-such-compiler")
    assert not compiled_loop.available()
    assert compiled_loop.unavailable_reason() == (
        "no C compiler: 'no-such-compiler' is not on PATH "
        f"(install one: {loop_build.install_hint()}, or set CC)"
    )
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    slow = replay(profile, schedule, ReplaySettings(load=50.0, adaptive=True))
    monkeypatch.delenv("CC")
    compiled_loop._library.cache_clear()
    fast = replay(profile, schedule, ReplaySettings(load=50.0, adaptive=True))
    assert fast.samples == slow.samples
    assert np.all(np.abs(fast.e - slow.e).max(axis=0) <= 1e-9 * rms(slow.e))


def test_a_compiler_that_fails_is_reported(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, rebuilt: None
) -> None:
    monkeypatch.setenv("RTCLI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "false")
    assert not compiled_loop.available()
    assert compiled_loop.unavailable_reason().startswith(
        "the compiled loop could not be built or loaded: false -std=c99"
    )
    assert list(tmp_path.iterdir()) == []  # no half-written library left


def test_the_c_source_compiles_without_warnings(tmp_path: Path) -> None:
    flags = ["-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Werror", "-fsyntax-only"]
    done = subprocess.run(
        ["cc", *loop_build.FLAGS[:2], *flags, str(loop_build.SOURCE)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
