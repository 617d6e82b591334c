"""A sweep's runs on worker processes of this machine (forked from this process where the
system can: they start with its imports and caches).

Runs go out in chunks of neighbours, each worker preferring the chunks of the control
model it holds. What keeps the processes bounded and the sweep from waiting forever:

- **Workers die with their parent.** Each forked worker closes every pipe end that is not
  its own (else a worker would hold its siblings' pipes open and none would see the parent
  go), asks Linux to kill it when its parent dies (``prctl(PR_SET_PDEATHSIG)``), and
  watches its parent's id from a thread where that is not available: a ``kill -9`` of the
  sweep leaves no worker behind.
- **A worker that dies** (killed, out of memory) has the run it was on retried once by a
  fresh worker, and reported as a failed row if that one dies too; the chunk's other runs
  go back to the queue.
- **A worker that stops answering** (stopped by SIGSTOP, hung) is noticed: a worker says
  something after every replay (a run's row, or a beat between the replays of a run of
  several generations), and one silent for longer than its deadline is killed and counted
  as a death. The deadline is generous: `SLACK` × the replay's expected time (its path's
  samples × the slowest seconds per sample measured so far in this sweep), and never less
  than `DEADLINE_FLOOR`.
- An interrupt of the parent (Ctrl-C, SIGTERM) stops every worker before it propagates.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from typing import Any

from rtcli.api.sweep_runs import ATTEMPTS, SweepContext, chunks, one_blas_thread, run_one
from rtcli.core.study.sweep import Row, SweepRun, failed_row

OnRow = Callable[[int, Row], None]
DEADLINE_FLOOR = 30.0
"""s: a worker is given at least this long to say something after its last word (a row or
a beat) before it is taken as stopped."""
SLACK = 50.0
"""A worker is taken as stopped once silent for this many times its replay's expected time
(a loaded machine, another plant, a slower path)."""
PRIOR_SECONDS_PER_SAMPLE = 2e-4
"""s per path sample of one replay before any is measured: the Python loop's (about
0.25-0.4 s for the 3,401-sample four-wave path), so that the first runs have room even
where no C compiler built the compiled one."""
PARENT_WATCH_PERIOD = 0.5
"""s between a worker's looks at its parent's id (where PR_SET_PDEATHSIG is not there)."""
_PR_SET_PDEATHSIG = 1
_BEAT = None
"""What a worker sends between the replays of a run (a row is never None)."""


# --- in the worker ----------------------------------------------------------------------------

_INHERITED: list[Connection] = []
"""The pipe ends this process holds for its workers: a forked worker closes them."""


def _die_with(parent: int) -> None:
    """Make this worker die when the process `parent` does."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watch below still holds
    if os.getppid() != parent:  # it died before the line above
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_WATCH_PERIOD)
        os._exit(1)

    threading.Thread(target=watch, name="rtcli-parent-watch", daemon=True).start()


def _serve(conn: Connection, context: SweepContext, parent: int) -> None:
    """A worker: chunks in; a beat after each replay but a run's last, and one
    (index, row) per run out; until told to stop (None) or the parent goes away."""
    for inherited in _INHERITED:  # the parent's ends of every worker's pipe, its own included
        inherited.close()
    _INHERITED.clear()
    _die_with(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
    with one_blas_thread():
        while True:
            try:
                chunk = conn.recv()
            except (EOFError, OSError):
                return
            if chunk is None:
                return
            try:
                for run in chunk:
                    row = run_one(context, run, functools.partial(conn.send, (run.index, _BEAT)))
                    conn.send((run.index, row))
            except OSError:  # the parent has gone
                return


# --- in the parent ----------------------------------------------------------------------------


@contextlib.contextmanager
def _continuations() -> Iterator[list[int]]:
    """A list that gains an item each time this process is continued (SIGCONT, after a
    Ctrl-Z or a SIGSTOP of the whole sweep), where signals can be handled here."""
    continued: list[int] = []
    name = "SIGCONT"
    try:
        previous = signal.signal(getattr(signal, name), lambda s, f: continued.append(s))
    except (AttributeError, ValueError):  # no such signal, or not the main thread
        yield continued
        return
    try:
        yield continued
    finally:
        signal.signal(getattr(signal, name), previous)


@dataclass(eq=False)
class _Worker:
    process: BaseProcess
    conn: Connection
    inflight: list[SweepRun] = field(default_factory=list)
    model: tuple[str, float, float] | None = None
    heard: float = 0.0
    """time.monotonic() of its last word (or of the chunk sent to it)."""
    warm: bool = False
    """Whether it has said anything yet (its first replay includes its start-up)."""


@dataclass(frozen=True)
class LocalProcesses:
    """`workers` processes on this machine (see the module's docstring)."""

    workers: int

    def run(self, context: SweepContext, runs: Sequence[SweepRun], on_row: OnRow) -> None:
        """Every run, once each (retries included), each row given to `on_row`."""
        pool = _Pool(context, min(self.workers, max(1, len(runs))))
        try:
            pool.run(chunks(runs, self.workers), on_row)
        finally:
            pool.stop()


class _Clock:
    """How long a worker may stay silent: from the slowest replay measured so far."""

    def __init__(self, samples: Mapping[str, int]) -> None:
        self._samples = samples
        self._rate: float | None = None

    def heard(self, run: SweepRun, seconds: float) -> None:
        """A replay of `run` took at most `seconds`."""
        rate = seconds / max(1, self._samples[run.path])
        self._rate = rate if self._rate is None else max(self._rate, rate)

    def allowance(self, run: SweepRun) -> float:
        """Seconds of silence after which the worker replaying `run` is taken as stopped."""
        rate = PRIOR_SECONDS_PER_SAMPLE if self._rate is None else self._rate
        return max(DEADLINE_FLOOR, SLACK * rate * self._samples[run.path])


class _Pool:
    def __init__(self, context: SweepContext, count: int) -> None:
        methods = multiprocessing.get_all_start_methods()
        self._forks = "fork" in methods
        self._mp: Any = multiprocessing.get_context("fork" if self._forks else "spawn")
        self._context = context
        self._clock = _Clock({n: p.trajectory.t.shape[0] for n, p in context.paths.items()})
        self._workers: list[_Worker] = []
        self._attempts: Counter[int] = Counter()
        for _ in range(count):
            self._workers.append(self._start())

    def _start(self) -> _Worker:
        parent, child = self._mp.Pipe()
        if self._forks:
            _INHERITED[:] = [parent, *(w.conn for w in self._workers)]
        try:
            process = self._mp.Process(
                target=_serve, args=(child, self._context, os.getpid()), daemon=True
            )
            process.start()
        finally:
            _INHERITED.clear()
            child.close()
        return _Worker(process, parent, heard=time.monotonic())

    def run(self, work: list[list[SweepRun]], on_row: OnRow) -> None:
        pending = deque(work)
        with _continuations() as continued:
            while pending or any(w.inflight for w in self._workers):
                for w in self._workers:
                    if not w.inflight and pending:
                        self._send(w, self._pick(pending, w), pending, on_row)
                self._step(pending, on_row, continued)

    def _step(self, pending: deque[list[SweepRun]], on_row: OnRow, continued: list[int]) -> None:
        """Wait for a word from a busy worker (or a deadline), and act on what came."""
        busy = [w for w in self._workers if w.inflight]
        if not busy:
            return
        timeout = max(0.0, min(self._deadline(w) for w in busy) - time.monotonic())
        ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout)
        if continued:  # this process was stopped (Ctrl-Z), its workers with it: no silence
            continued.clear()
            for w in busy:
                w.heard = time.monotonic()
        for w in busy:
            alive = self._receive(w, on_row) if w.conn in ready else True
            if not alive or (w.process.sentinel in ready and not w.process.is_alive()):
                self._died(w, pending, on_row, None)
            elif w.inflight and time.monotonic() > self._deadline(w):
                silent = time.monotonic() - w.heard
                w.process.kill()
                self._died(w, pending, on_row, f"stopped answering (silent for {silent:.0f} s)")

    def _deadline(self, w: _Worker) -> float:
        return w.heard + self._clock.allowance(w.inflight[0])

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
              on_row: OnRow) -> None:  # fmt: skip
        w.inflight, w.model, w.heard = list(chunk), chunk[0].control_model, time.monotonic()
        try:
            w.conn.send(chunk)
        except OSError:  # it died between chunks
            self._died(w, pending, on_row, None)

    def _receive(self, w: _Worker, on_row: OnRow) -> bool:
        """Take what the worker sent; False if it has gone."""
        try:
            while w.conn.poll():
                index, row = w.conn.recv()
                now = time.monotonic()
                if w.inflight and w.warm:
                    self._clock.heard(w.inflight[0], now - w.heard)
                w.heard, w.warm = now, True
                if row is not _BEAT:
                    w.inflight = [r for r in w.inflight if r.index != index]
                    on_row(index, row)
        except (EOFError, OSError):
            return False
        return True

    def _died(self, w: _Worker, pending: deque[list[SweepRun]], on_row: OnRow,
              why: str | None) -> None:  # fmt: skip
        """Retry the run it was on (or report it), queue the rest, start a fresh worker."""
        w.process.join(timeout=5)
        if why is None:
            code = w.process.exitcode
            why = "died (" + (f"signal {-code}" if code is not None and code < 0
                              else f"exit code {code}") + ")"  # fmt: skip
        inflight, w.inflight = w.inflight, []
        if inflight:
            suspect, rest = inflight[0], inflight[1:]
            self._attempts[suspect.index] += 1
            if rest:
                pending.appendleft(rest)
            if self._attempts[suspect.index] >= ATTEMPTS:
                reason = f"the worker running it {why}, {ATTEMPTS} times"
                on_row(suspect.index, failed_row(suspect, reason))
            else:
                pending.appendleft([suspect])
        w.conn.close()
        index = self._workers.index(w)
        self._workers[index] = self._start()

    def stop(self) -> None:
        """Stop every worker: asked to when idle, killed when not (an interrupt)."""
        for w in self._workers:
            try:
                if w.inflight:
                    w.process.kill()  # SIGTERM would not reach a stopped worker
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
