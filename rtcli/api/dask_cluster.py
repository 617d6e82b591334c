"""A sweep's runs on a Dask cluster: an existing one at tcp://HOST:PORT, or a LocalCluster
started for the sweep. Dask is optional (``pip install 'rtcli[cluster]'``) and imported
only here.

An address is checked before it is trusted: it must read as tcp://HOST:PORT, and what
answers there must greet as a Dask scheduler does (on connection a Dask comm sends its
handshake, a small msgpack map holding "pickle-protocol") within `HANDSHAKE_TIMEOUT`; the
greeting is read by this module with a bounded read of at most `MAX_HANDSHAKE_BYTES`, so
that a port that speaks HTTP, says nothing or sends garbage is a one-line error, never a
hang or an allocation sized by a stranger's bytes. Only then does Dask's client connect.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import struct
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

from rtcli.api.sweep_runs import ATTEMPTS, SweepContext, chunks, run_chunk
from rtcli.core.errors import InvalidInputError
from rtcli.core.study.sweep import SweepRun, failed_row

HANDSHAKE_TIMEOUT = 10.0
"""s for a scheduler to accept the connection and greet (a Dask scheduler: milliseconds)."""
MAX_HANDSHAKE_BYTES = 4096
"""Bytes of a scheduler's greeting read at most (Dask's: about 60)."""
MAX_DASK_CHUNK = 128
"""Runs per Dask task at most: each task's round trip through the scheduler costs about
10 ms of a worker's time, 3 % of 128 runs' work (benchmarks/bench_sweep.py, 2 workers:
0.82 of the local executor's speed, 0.75-0.78 with tasks of 32)."""
WORKER_TTL = "60s"
"""A LocalCluster's worker silent this long (stopped, hung) is removed and its task run
elsewhere (Dask's default: 5 minutes)."""
_SIZE = struct.Struct("=Q")
"""Dask's frame lengths: native uint64."""


def scheduler_address(text: str) -> tuple[str, int]:
    """(host, port) of a ``tcp://HOST:PORT`` address; InvalidInputError naming what is
    wrong otherwise."""
    expected = "expected local or tcp://HOST:PORT (a Dask scheduler)"
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError as error:
        after = text.rpartition(":")[2]
        problem = f"port {after!r} is not a number" if "cast" in str(error) else str(error)
        raise InvalidInputError(f"--scheduler {text!r}: {problem}; {expected}") from None
    if parts.scheme != "tcp" or not parts.hostname:
        raise InvalidInputError(f"--scheduler {text!r}: {expected}")
    if port is None or port == 0 or parts.path not in ("", "/") or parts.query or parts.fragment:
        raise InvalidInputError(f"--scheduler {text!r}: no port 1-65535 after the host; {expected}")
    return parts.hostname, port


def _read(sock: socket.socket, size: int, deadline: float) -> bytes:
    """Exactly `size` bytes before `deadline` (TimeoutError), or EOFError."""
    data = bytearray()
    while len(data) < size:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        piece = sock.recv(size - len(data))
        if not piece:
            raise EOFError
        data += piece
    return bytes(data)


def _greeting_problem(body: bytes) -> str | None:
    """Why `body` (a first message's frames) is not a Dask comm's handshake, or None."""
    import msgpack  # type: ignore[import-untyped]

    if len(body) < _SIZE.size:
        return "its first message is too short"
    (count,) = _SIZE.unpack_from(body)
    if not 1 <= count <= 16 or len(body) < _SIZE.size * (1 + count):
        return f"its first message claims {count} frames"
    lengths = struct.unpack_from(f"={count}Q", body, _SIZE.size)
    start = _SIZE.size * (1 + count)
    if start + sum(lengths) != len(body):
        return "its first message's frames do not add up"
    for length in lengths:
        try:
            value = msgpack.unpackb(body[start : start + length], raw=False)
        except Exception:  # any decoding failure: not a handshake
            value = None
        if isinstance(value, dict) and "pickle-protocol" in value:
            return None
        start += length
    return "its first message is not a Dask handshake"


def probe(address: str) -> None:
    """Refuse `address` unless a Dask scheduler greets there within HANDSHAKE_TIMEOUT."""
    host, port = scheduler_address(address)
    deadline = time.monotonic() + HANDSHAKE_TIMEOUT
    within = f"within {HANDSHAKE_TIMEOUT:g} s"
    try:
        with socket.create_connection((host, port), timeout=HANDSHAKE_TIMEOUT) as sock:
            (size,) = _SIZE.unpack(_read(sock, _SIZE.size, deadline))
            if not _SIZE.size <= size <= MAX_HANDSHAKE_BYTES:
                problem: str | None = f"its first message claims {size:,} bytes"
            else:
                problem = _greeting_problem(_read(sock, size, deadline))
    except TimeoutError:
        problem = f"it did not greet as a Dask scheduler does {within} (an HTTP server?)"
    except EOFError:
        problem = "it closed the connection without a Dask handshake"
    except OSError as error:
        raise InvalidInputError(
            f"--scheduler {address}: cannot connect: {error.strerror or error}",
            hint="start one with `dask scheduler`, or check the host and port",
        ) from None
    if problem is not None:
        raise InvalidInputError(f"--scheduler {address}: not a Dask scheduler: {problem}")


@contextlib.contextmanager
def _workers_quiet() -> Iterator[None]:
    """This process's stderr (fd 2) pointed at the null device while a LocalCluster starts
    its workers, so that they inherit it: a terminal's Ctrl-C, sent to the whole process
    group, reaches them too, and each would print its KeyboardInterrupt traceback (what
    goes wrong in a worker is a failed row here, not its log). This process's own stderr
    is back before anything is printed."""
    sys.stderr.flush()
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        yield
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


@contextlib.contextmanager
def _logs_quiet() -> Iterator[None]:
    """Dask's and asyncio's log lines silenced (what goes wrong is a row or an Error line:
    an interrupt cancels Dask's handlers mid-way, and each would log a traceback); back
    after a sweep that ended normally, left silenced after one that did not (Dask's
    threads go on tearing down after the exception has left)."""
    loggers = [logging.getLogger(name) for name in ("distributed", "asyncio")]
    quieted: list[logging.Logger | logging.Handler] = [*loggers, *loggers[0].handlers]
    levels = [x.level for x in quieted]
    for x in quieted:
        x.setLevel(logging.CRITICAL)
    yield
    for x, level in zip(quieted, levels, strict=True):
        x.setLevel(level)


@dataclass(frozen=True)
class DaskCluster:
    """A Dask cluster: an existing one at `address` (tcp://HOST:PORT, its workers with
    rtcli installed), or a LocalCluster of `workers` processes of one thread each, started
    for the sweep and closed after it."""

    address: str | None
    workers: int | None

    def run(self, context: SweepContext, runs: Sequence[SweepRun], on_row: Any) -> None:
        """Every run, once each, each row given to `on_row`. A chunk whose workers keep
        dying is split into single runs, tried once more each; a run that still kills its
        worker is a failed row."""
        distributed = _distributed()
        with self._client(distributed) as client:
            shared = client.scatter(context, broadcast=True, hash=False)
            workers = self.workers or max(1, len(client.scheduler_info()["workers"]))
            submitted = {client.submit(run_chunk, shared, chunk, pure=False): (chunk, 1)
                         for chunk in chunks(runs, workers, MAX_DASK_CHUNK)}  # fmt: skip
            queue = distributed.as_completed(list(submitted))
            try:
                for future in queue:
                    chunk, attempt = submitted.pop(future)
                    try:
                        rows = future.result()
                    except distributed.KilledWorker as error:
                        if attempt < ATTEMPTS:
                            for run in chunk:
                                retry = client.submit(run_chunk, shared, [run], pure=False)
                                submitted[retry] = ([run], attempt + 1)
                                queue.add(retry)
                        else:
                            for run in chunk:
                                on_row(run.index, failed_row(run, f"its workers died: {error}"))
                        continue
                    for index, row in rows:
                        on_row(index, row)
            finally:
                client.cancel(list(submitted))

    @contextlib.contextmanager
    def _client(self, distributed: Any) -> Iterator[Any]:
        import dask

        settings = {
            "distributed.scheduler.allowed-failures": ATTEMPTS - 1,
            "distributed.scheduler.worker-ttl": WORKER_TTL,
        }
        with dask.config.set(settings), _logs_quiet():
            if self.address is not None:
                probe(self.address)
                with self._connected(distributed, self.address) as connected:
                    yield connected
                return
            with contextlib.ExitStack() as stack:
                with _workers_quiet():
                    cluster = distributed.LocalCluster(
                        n_workers=self.workers, threads_per_worker=1, processes=True,
                        dashboard_address=None, silence_logs=logging.CRITICAL,
                    )  # fmt: skip
                    stack.enter_context(cluster)
                    started = stack.enter_context(distributed.Client(cluster))
                yield started

    @staticmethod
    @contextlib.contextmanager
    def _connected(distributed: Any, address: str) -> Iterator[Any]:
        try:
            client = distributed.Client(address, timeout=f"{HANDSHAKE_TIMEOUT:g}s")
        except (OSError, TimeoutError, ValueError) as error:
            raise InvalidInputError(
                f"--scheduler {address}: the Dask client could not connect ({error})"
            ) from None
        with client:
            yield client


def _distributed() -> Any:
    """dask.distributed, or why it is missing."""
    try:
        import distributed
    except ImportError:
        raise InvalidInputError(
            "--scheduler needs Dask, which is not installed",
            hint="pip install 'rtcli[cluster]'",
        ) from None
    return distributed
