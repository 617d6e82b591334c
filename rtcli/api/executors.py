"""Where a sweep's runs execute: in this process, in local worker processes
(`rtcli.api.local_workers`), or on a Dask cluster (`rtcli.api.dask_cluster`). Each gives
every run's row to `on_row` as it comes (in any order); the sweep puts them in run order,
so the table does not depend on the executor.

The processes a sweep starts are bounded: never more workers than runs, nor more than
`MAX_WORKERS_PER_CORE` per core this process may use (a request beyond is capped, with a
note that says so).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from rtcli.api.dask_cluster import DaskCluster, scheduler_address
from rtcli.api.local_workers import LocalProcesses
from rtcli.api.sweep_runs import (
    ATTEMPTS,
    SweepContext,
    chunks,
    one_blas_thread,
    run_chunk,
    run_one,
)
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_WORKERS_PER_CORE
from rtcli.core.study.sweep import Row, SweepRun

__all__ = [
    "ATTEMPTS",
    "DaskCluster",
    "Executor",
    "InProcess",
    "LocalProcesses",
    "available_cores",
    "chunks",
    "executor_for",
    "run_chunk",
]

OnRow = Callable[[int, Row], None]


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


@dataclass(frozen=True)
class InProcess:
    """Every run in this process, one after the other."""

    def run(self, context: SweepContext, runs: Sequence[SweepRun], on_row: OnRow) -> None:
        """See `Executor`."""
        with one_blas_thread():
            for run in runs:
                on_row(run.index, run_one(context, run))


def worker_count(asked: int | None, runs: int) -> tuple[int, str | None]:
    """The local workers of a sweep of `runs` runs when `asked` for (None: every core), and
    a note when a request was capped (by the runs, or by `MAX_WORKERS_PER_CORE`)."""
    cores = available_cores()
    ceiling = MAX_WORKERS_PER_CORE * cores
    count = min(asked or cores, ceiling, max(1, runs))
    if asked is None or count == asked:
        return count, None
    why = []
    if count == max(1, runs):
        why.append(f"the sweep has {runs:,} run{'s' if runs != 1 else ''}")
    if count == ceiling:
        why.append(
            f"at most {MAX_WORKERS_PER_CORE} per core on {cores} core{'s' if cores != 1 else ''} "
            "(MAX_WORKERS_PER_CORE, rtcli/core/limits.py)"
        )
    return count, f"--workers {asked:,} capped at {count}: {' and '.join(why)}"


def executor_for(
    workers: int | None, scheduler: str | None, runs: int
) -> tuple[Executor, str | None]:
    """The executor of `sweep`'s options for `runs` runs, and a note if `workers` was
    capped: `workers` local processes (default: every core; 1: this process), or a Dask
    cluster (`scheduler` "local" or "tcp://HOST:PORT": an address that does not parse is
    refused here; `DaskCluster.run` checks that a scheduler answers there)."""
    if workers is not None and workers < 1:
        raise InvalidInputError(f"--workers {workers}: expected an integer >= 1")
    if scheduler is not None and scheduler != "local":
        scheduler_address(scheduler)
        if workers is not None:
            raise InvalidInputError(
                "--workers applies to the local executors; a cluster at "
                f"{scheduler} has the workers it has",
            )
        return DaskCluster(scheduler, None), None
    count, note = worker_count(workers, runs)
    if scheduler == "local":
        return DaskCluster(None, count), note
    return (InProcess() if count == 1 else LocalProcesses(count)), note
