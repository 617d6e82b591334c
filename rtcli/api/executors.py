"""Where a sweep's runs execute: in this process, in local worker processes, or on a Dask
cluster. Each gives every run's row to `on_row` as it comes (in any order); the sweep
puts them in run order, so the table does not depend on the executor.

Runs go out in chunks of neighbours (one path and control model, so that a worker
computes their feedforward once), each worker preferring the chunks of the model it
holds. A local worker that dies (killed, out of memory) has the run it was on retried
once by a fresh worker, and reported as a failed row if that one dies too; the chunk's
other runs go back to the queue. An interrupt of the parent (Ctrl-C, SIGTERM) stops every
worker before it propagates: no process is left behind.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from typing import TYPE_CHECKING, Any, Protocol

from rtcli.api.sweep_runs import SweepContext, run_one
from rtcli.core.errors import InvalidInputError
from rtcli.core.study.sweep import Row, SweepRun, failed_row

if TYPE_CHECKING:
    from collections.abc import Iterator

OnRow = Callable[[int, Row], None]
CHUNKS_PER_WORKER = 6
"""Chunks per worker a sweep is cut into at least (the last ones balance the load)."""
MAX_CHUNK = 32
"""Runs per chunk at most (a chunk is what a worker's death puts back in the queue)."""
MAX_DASK_CHUNK = 128
"""Runs per Dask task at most: each task's round trip through the scheduler costs about
10 ms of a worker's time, 3 % of 128 runs' work (benchmarks/bench_sweep.py, 2 workers:
0.82 of the local executor's speed, 0.75-0.78 with tasks of 32)."""
ATTEMPTS = 2
"""Times a run is tried on a worker that dies under it before it is reported failed."""


class Executor(Protocol):
    """Runs a sweep's runs, giving each row to `on_row(index, row)`."""

    def run(self, context: SweepContext, runs: Sequence[SweepRun], on_row: OnRow) -> None:
        """Every run, once each (retries included)."""
        ...


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def executor_for(workers: int | None, scheduler: str | None) -> Executor:
    """The executor of `sweep`'s options: `workers` local processes (default: every core;
    1: this process), or a Dask cluster (`scheduler` "local" or "tcp://HOST:PORT")."""
    if workers is not None and workers < 1:
        raise InvalidInputError(f"--workers {workers}: expected an integer >= 1")
    if scheduler is None:
        count = workers or available_cores()
        return InProcess() if count == 1 else LocalProcesses(count)
    if scheduler == "local":
        return DaskCluster(None, workers or available_cores())
    if scheduler.startswith("tcp://") and len(scheduler) > len("tcp://"):
        if workers is not None:
            raise InvalidInputError(
                "--workers applies to the local executors; a cluster at "
                f"{scheduler} has the workers it has",
            )
        return DaskCluster(scheduler, None)
    raise InvalidInputError(
        f"--scheduler {scheduler!r}: expected local or tcp://HOST:PORT (a Dask scheduler)"
    )


def chunks(
    runs: Sequence[SweepRun], workers: int, largest: int = MAX_CHUNK
) -> list[list[SweepRun]]:
    """The runs cut into chunks of neighbours that share a control model, in order, of at
    most `largest` runs."""
    size = max(1, min(largest, math.ceil(len(runs) / (workers * CHUNKS_PER_WORKER))))
    groups: dict[tuple[str, float, float], list[SweepRun]] = {}
    for run in runs:
        groups.setdefault(run.control_model, []).append(run)
    return [group[i : i + size] for group in groups.values() for i in range(0, len(group), size)]


def _one_blas_thread() -> Any:
    """A context in which numpy's BLAS runs one thread (the same rounding everywhere; a
    run uses no scipy, whose own OpenBLAS this would not reach)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def run_chunk(context: SweepContext, chunk: Sequence[SweepRun]) -> list[tuple[int, Row]]:
    """The rows of a chunk of runs (what a Dask task computes)."""
    with _one_blas_thread():
        return [(run.index, run_one(context, run)) for run in chunk]


@dataclass(frozen=True)
class InProcess:
    """Every run in this process, one after the other."""

    def run(self, context: SweepContext, runs: Sequence[SweepRun], on_row: OnRow) -> None:
        """See `Executor`."""
        with _one_blas_thread():
            for run in runs:
                on_row(run.index, run_one(context, run))


# --- local worker processes -------------------------------------------------------------------


def _serve(conn: Connection, context: SweepContext) -> None:
    """A worker: chunks in, one (index, row) per run out; until told to stop (None) or
    the parent goes away."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
    with _one_blas_thread():
        while True:
            try:
                chunk = conn.recv()
            except (EOFError, OSError):
                return
            if chunk is None:
                return
            for run in chunk:
                conn.send((run.index, run_one(context, run)))


@dataclass(eq=False)
class _Worker:
    process: BaseProcess
    conn: Connection
    inflight: list[SweepRun] = field(default_factory=list)
    model: tuple[str, float, float] | None = None


@dataclass(frozen=True)
class LocalProcesses:
    """`workers` processes on this machine (forked from this one where the system can:
    they start with its imports and caches)."""

    workers: int

    def run(self, context: SweepContext, runs: Sequence[SweepRun], on_row: OnRow) -> None:
        """See `Executor`."""
        pool = _Pool(context, min(self.workers, max(1, len(runs))))
        try:
            pool.run(chunks(runs, self.workers), on_row)
        finally:
            pool.stop()


class _Pool:
    def __init__(self, context: SweepContext, count: int) -> None:
        methods = multiprocessing.get_all_start_methods()
        self._mp: Any = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
        self._context = context
        self._workers: list[_Worker] = []
        for _ in range(count):
            self._workers.append(self._start())

    def _start(self) -> _Worker:
        parent, child = self._mp.Pipe()
        process = self._mp.Process(target=_serve, args=(child, self._context), daemon=True)
        process.start()
        child.close()
        return _Worker(process, parent)

    def run(self, work: list[list[SweepRun]], on_row: OnRow) -> None:
        pending = deque(work)
        attempts: Counter[int] = Counter()
        while pending or any(w.inflight for w in self._workers):
            for w in self._workers:
                if not w.inflight and pending:
                    self._send(w, self._pick(pending, w), pending, attempts, on_row)
            busy = [w for w in self._workers if w.inflight]
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy])
            for w in busy:
                alive = self._receive(w, on_row) if w.conn in ready else True
                if not alive or (w.process.sentinel in ready and not w.process.is_alive()):
                    self._died(w, pending, attempts, on_row)

    def _pick(self, pending: deque[list[SweepRun]], worker: _Worker) -> list[SweepRun]:
        """The next chunk for `worker`: of the model it holds, else of one no other worker
        holds, else the first."""
        held = {w.model for w in self._workers if w is not worker}
        for prefer in (lambda m: m == worker.model, lambda m: m not in held):
            for chunk in pending:
                if prefer(chunk[0].control_model):
                    pending.remove(chunk)
                    return chunk
        return pending.popleft()

    def _send(self, w: _Worker, chunk: list[SweepRun], pending: deque[list[SweepRun]],
              attempts: Counter[int], on_row: OnRow) -> None:  # fmt: skip
        w.inflight, w.model = list(chunk), chunk[0].control_model
        try:
            w.conn.send(chunk)
        except OSError:  # it died between chunks
            self._died(w, pending, attempts, on_row)

    def _receive(self, w: _Worker, on_row: OnRow) -> bool:
        """Take what the worker sent; False if it has gone."""
        try:
            while w.conn.poll():
                index, row = w.conn.recv()
                w.inflight = [r for r in w.inflight if r.index != index]
                on_row(index, row)
        except (EOFError, OSError):
            return False
        return True

    def _died(self, w: _Worker, pending: deque[list[SweepRun]], attempts: Counter[int],
              on_row: OnRow) -> None:  # fmt: skip
        """Retry the run it was on (or report it), queue the rest, start a fresh worker."""
        w.process.join(timeout=5)
        code = w.process.exitcode
        inflight, w.inflight = w.inflight, []
        if inflight:
            suspect, rest = inflight[0], inflight[1:]
            attempts[suspect.index] += 1
            if rest:
                pending.appendleft(rest)
            if attempts[suspect.index] >= ATTEMPTS:
                why = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                on_row(suspect.index, failed_row(
                    suspect, f"the worker running it died ({why}), {ATTEMPTS} times"))  # fmt: skip
            else:
                pending.appendleft([suspect])
        w.conn.close()
        index = self._workers.index(w)
        self._workers[index] = self._start()

    def stop(self) -> None:
        """Stop every worker: asked to when idle, terminated when not (an interrupt)."""
        for w in self._workers:
            try:
                if w.inflight:
                    w.process.terminate()
                else:
                    w.conn.send(None)
            except OSError:
                pass
        for w in self._workers:
            w.process.join(timeout=5)
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
            w.conn.close()


# --- Dask --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DaskCluster:
    """A Dask cluster: an existing one at `address` (tcp://HOST:PORT, its workers with
    rtcli installed), or a LocalCluster of `workers` processes of one thread each, started
    for the sweep and closed after it. Dask is optional: ``pip install 'rtcli[cluster]'``."""

    address: str | None
    workers: int | None

    def run(self, context: SweepContext, runs: Sequence[SweepRun], on_row: OnRow) -> None:
        """See `Executor`. A chunk whose workers keep dying is split into single runs,
        tried once more each; a run that still kills its worker is a failed row."""
        distributed = _distributed()
        with self._client(distributed) as client:
            shared = client.scatter(context, broadcast=True, hash=False)
            workers = self.workers or max(1, len(client.scheduler_info()["workers"]))
            work = chunks(runs, workers, MAX_DASK_CHUNK)
            submitted = {client.submit(run_chunk, shared, chunk, pure=False): (chunk, 1)
                         for chunk in work}  # fmt: skip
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

    def _client(self, distributed: Any) -> Any:
        import contextlib
        import logging

        import dask

        @contextlib.contextmanager
        def client() -> Iterator[Any]:
            settings = {"distributed.scheduler.allowed-failures": ATTEMPTS - 1}
            with dask.config.set(settings):
                if self.address is not None:
                    try:
                        connected = distributed.Client(self.address, timeout="10s")
                    except OSError as error:
                        raise InvalidInputError(
                            f"--scheduler {self.address}: no Dask scheduler answers ({error})"
                        ) from None
                    with connected:
                        yield connected
                    return
                cluster = distributed.LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True,
                    dashboard_address=None, silence_logs=logging.ERROR,
                )  # fmt: skip
                with cluster, distributed.Client(cluster) as started:
                    yield started

        return client()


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
