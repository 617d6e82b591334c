"""Inputs that are not regular files (issue 20, rule 1): a device that never ends, a FIFO
that nobody writes, a socket, a folder, and regular files larger than rtcli reads. Each
is refused by name before a byte is read: exit 1, one `Error:` line, no hang, no
traceback, peak memory ≤ `PEAK_MB` (measured from /proc), nothing written."""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

import rtcli
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_MCAP_BYTES, MAX_YAML_BYTES
from tests.hostile.checks import PROFILE, cli, refused, refused_in_child

ZERO = Path("/dev/zero")
HANG = 60.0
"""Seconds after which a command that has not ended counts as hung."""

pytestmark = pytest.mark.skipif(
    not ZERO.exists() or not Path("/proc/self/status").exists(), reason="needs /dev and /proc"
)


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """An empty working folder (nothing may be left in it)."""
    out = tmp_path / "work"
    out.mkdir()
    return out


@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    """A named pipe that no one writes to (reading it would wait for ever)."""
    path = tmp_path / "pipe.mcap"
    os.mkfifo(path)
    return path


@pytest.fixture
def unix_socket(tmp_path: Path) -> Iterator[Path]:
    """A listening Unix socket bound to a path."""
    path = tmp_path / "sock.mcap"
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as listener:
        listener.bind(str(path))
        listener.listen(1)
        yield path


def test_inspect_dev_zero_exits_1_within_a_second(folder: Path) -> None:
    start = time.perf_counter()
    refused(["inspect", ZERO], folder, 1, "/dev/zero: not a regular file (a character device)")
    assert time.perf_counter() - start < 1.0


@pytest.mark.parametrize(
    "args",
    [
        ["inspect", ZERO],
        ["report", ZERO],
        ["replay", ZERO, "-o", "out.mcap"],
        ["feedforward", ZERO, "-o", "out.mcap"],
        ["compare", "runs", ZERO, ZERO],
        ["plot", ZERO, "-o", "out.png"],
        ["replay", ZERO, "-o", "out.mcap", "--profile", ZERO],
        ["trajectory", "skew-sine", ZERO, "-o", "out.mcap"],
        ["teach", ZERO, "-o", "out.mcap"],
        ["profile", "check", ZERO],
        ["sweep", ZERO, "-o", "out.mcap"],
    ],
    ids=lambda args: "-".join(str(a) for a in args[:2]).replace("/dev/zero", "dev-zero"),
)
def test_a_device_is_refused_by_name_unread(folder: Path, args: list[str | Path]) -> None:
    refused_in_child(
        args, folder, 1, "/dev/zero: not a regular file (a character device)", timeout=HANG
    )


def test_a_sweep_whose_path_is_a_device(tmp_path: Path, folder: Path) -> None:
    spec = tmp_path / "sweep.yaml"
    spec.write_text("grid:\n  path: [/dev/zero]\n  load: [0, 50]\n")
    refused_in_child(
        ["sweep", spec, "-o", "out.mcap", "--workers", "2"],
        folder,
        1,
        "/dev/zero: not a regular file (a character device)",
        timeout=HANG,
    )


@pytest.mark.parametrize(
    "args",
    [["inspect"], ["report"], ["replay", "-o", "out.mcap"], ["profile", "check"], ["sweep"]],
    ids=lambda args: args[0],
)
def test_a_fifo_is_refused_without_waiting_for_a_writer(
    fifo: Path, folder: Path, args: list[str | Path]
) -> None:
    command = [args[0], fifo, *args[1:]] if args[0] != "profile" else [*args, fifo]
    if args[0] == "sweep":
        command = ["sweep", fifo, "-o", "out.mcap"]
    refused_in_child(command, folder, 1, f"{fifo}: not a regular file (a FIFO)", timeout=HANG)


def test_a_socket_is_refused(unix_socket: Path, folder: Path) -> None:
    refused_in_child(
        ["inspect", unix_socket], folder, 1, "not a regular file (a socket)", timeout=HANG
    )


def test_a_folder_is_refused(tmp_path: Path, folder: Path) -> None:
    refused(["inspect", tmp_path], folder, 1,
            f"{tmp_path}: not a rosbag2 bag (a folder without metadata.yaml)")  # fmt: skip
    refused(["report", tmp_path], folder, 1, f"{tmp_path}: not a regular file (a folder)")
    refused(["profile", "check", tmp_path], folder, 1, "not a regular file (a folder)")


def test_the_python_api_refuses_a_device_with_an_rtcli_error() -> None:
    for call in (rtcli.replay, rtcli.read, rtcli.report, rtcli.inspect):
        with pytest.raises(InvalidInputError, match="not a regular file") as info:
            call(ZERO)
        assert "/dev/zero" in info.value.message


def test_a_name_with_a_nul_byte_is_an_rtcli_error() -> None:
    for call in (rtcli.inspect, rtcli.load_profile):
        with pytest.raises(InvalidInputError, match="NUL"):
            call("run\0.mcap")


def test_an_mcap_file_beyond_the_size_limit_is_refused_unread(tmp_path: Path, folder: Path) -> None:
    """A sparse file of 16 GiB and one byte: refused from its size alone."""
    path = tmp_path / "huge.mcap"
    with path.open("wb") as handle:
        handle.truncate(MAX_MCAP_BYTES + 1)
    refused_in_child(["inspect", path], folder, 1, "more than MAX_MCAP_BYTES", timeout=HANG)


def test_a_sparse_yaml_file_beyond_its_limit_is_refused_unread(
    tmp_path: Path, folder: Path
) -> None:
    path = tmp_path / "huge.yaml"
    with path.open("wb") as handle:
        handle.truncate(1 << 40)
    assert path.stat().st_size > MAX_YAML_BYTES
    refused_in_child(["profile", "check", path], folder, 1, "larger than MAX_YAML_BYTES")


def test_symlinks_to_regular_files_are_read(tmp_path: Path) -> None:
    """A link is followed to what it names: only what that is decides."""
    link = tmp_path / "profile-link.yaml"
    link.symlink_to(PROFILE)
    assert cli(["profile", "check", link]).code == 0
    device = tmp_path / "zero-link.mcap"
    device.symlink_to(ZERO)
    refused(["inspect", device], tmp_path, 1, "not a regular file (a character device)")
