"""`--scheduler tcp://HOST:PORT` is checked before it is trusted: an address that does not
parse, or a port that speaks HTTP, says nothing, hangs up or sends garbage, is one
`Error:` line (exit 1) within the handshake's timeout, with no allocation sized by the
stranger's bytes (issue 20: `Unable to allocate 3.07 EiB`).

Every listener here is the test's own, on 127.0.0.1 only. The child's handshake timeout
is shortened by a prelude (10 s in rtcli) so that the silent cases take seconds.
"""

from __future__ import annotations

import random
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

import pytest

from tests.hostile.checks import refused_in_child

pytest.importorskip("distributed")

SMALL = "grid:\n  path: [skew-sine.yaml]\n  adaptive: [false, true]\n"
TIMEOUT = 2.0
SHORT_TIMEOUT = f"import rtcli.api.dask_cluster as d\nd.HANDSHAKE_TIMEOUT = {TIMEOUT}\n"
EXABYTES = int(3.07 * 2**60)
"""The length prefix behind issue 20's `Unable to allocate 3.07 EiB`."""


@contextmanager
def listener(answer: Callable[[socket.socket], None]) -> Iterator[str]:
    """A TCP listener on 127.0.0.1 (a free port) that hands each connection to `answer`;
    its tcp:// address."""
    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(0.2)
    stop = threading.Event()
    held: list[socket.socket] = []

    def serve() -> None:
        while not stop.is_set():
            try:
                connection, _ = server.accept()
            except TimeoutError:
                continue
            held.append(connection)
            with suppress(OSError):
                answer(connection)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join()
        for connection in held:
            connection.close()
        server.close()


def _http(connection: socket.socket) -> None:
    """An HTTP server: it answers a request, and says nothing before one."""
    connection.settimeout(TIMEOUT * 3)
    try:
        if connection.recv(1024):
            connection.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
    except OSError:
        pass


def _banner(connection: socket.socket) -> None:
    connection.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")


def _silent(connection: socket.socket) -> None:
    pass


def _hang_up(connection: socket.socket) -> None:
    connection.close()


def _garbage(connection: socket.socket) -> None:
    connection.sendall(random.Random(20).randbytes(4096))


def _exabytes(connection: socket.socket) -> None:
    connection.sendall(struct.pack("<Q", EXABYTES) + random.Random(3).randbytes(512))


def _plausible_garbage(connection: socket.socket) -> None:
    """A length Dask would accept, then frames that are not a handshake."""
    frames = struct.pack("<QQ", 1, 40) + random.Random(7).randbytes(40)
    connection.sendall(struct.pack("<Q", len(frames)) + frames)


@pytest.mark.parametrize(
    ("answer", "problem"),
    [
        (_http, f"it did not greet as a Dask scheduler does within {TIMEOUT:g} s"),
        (_silent, f"it did not greet as a Dask scheduler does within {TIMEOUT:g} s"),
        (_banner, "its first message claims"),
        (_hang_up, "it closed the connection without a Dask handshake"),
        (_garbage, "its first message claims"),
        (_exabytes, f"its first message claims {EXABYTES:,} bytes"),
        (_plausible_garbage, "its first message is not a Dask handshake"),
    ],
    ids=["http", "silent", "banner", "hang-up", "garbage", "3.07-EiB", "plausible-garbage"],
)
def test_a_port_that_is_no_dask_scheduler_is_one_error_line(
    tmp_path: Path, answer: Callable[[socket.socket], None], problem: str
) -> None:
    spec = tmp_path / "sweep.yaml"
    spec.write_text(SMALL)
    with listener(answer) as address:
        started = time.monotonic()
        refused_in_child(
            ["sweep", spec, "-o", "s.mcap", "--scheduler", address], tmp_path, 1,
            f"Error: --scheduler {address}: not a Dask scheduler: {problem}",
            prelude=SHORT_TIMEOUT,
        )  # fmt: skip
        assert time.monotonic() - started < TIMEOUT + 25  # start-up, then the timeout at most


@pytest.mark.parametrize(
    ("address", "problem"),
    [
        ("tcp://host:abc", "port 'abc' is not a number"),
        ("tcp://[::1", "Invalid IPv6 URL"),
        ("tcp//127.0.0.1:8786", "expected local or tcp://HOST:PORT"),
        ("tcp://127.0.0.1", "no port 1-65535 after the host"),
    ],
)
def test_an_address_that_does_not_parse_is_one_error_line(
    tmp_path: Path, address: str, problem: str
) -> None:
    spec = tmp_path / "sweep.yaml"
    spec.write_text(SMALL)
    refused_in_child(
        ["sweep", spec, "-o", "s.mcap", "--scheduler", address], tmp_path, 1,
        f"Error: --scheduler {address!r}: {problem}",
    )  # fmt: skip


def test_a_closed_port_is_one_error_line_with_a_hint(tmp_path: Path) -> None:
    spec = tmp_path / "sweep.yaml"
    spec.write_text(SMALL)
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
    text = refused_in_child(
        ["sweep", spec, "-o", "s.mcap", "--scheduler", f"tcp://127.0.0.1:{port}"], tmp_path, 1,
        f"Error: --scheduler tcp://127.0.0.1:{port}: cannot connect: Connection refused",
    )  # fmt: skip
    assert (
        text.splitlines()[-1] == "Hint: start one with `dask scheduler`, or check the host and port"
    )
