"""A sweep's runs where they execute (in a worker process, a Dask task, or this process):
the context every run needs, and one run from its settings to its table row.

Every run computes under one BLAS thread (the executors see to it, in every process
alike: a multi-threaded dot product rounds differently), and a run that diverges or
cannot be made is a row, never a crash.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from rtcli.api.inputs import compute_voltages
from rtcli.api.kept_runs import KeptNames
from rtcli.api.replaying import drift_warning, replay_voltages, settings_of
from rtcli.api.results import NominalPath, Run, Voltages
from rtcli.core.errors import RtcliError
from rtcli.core.study.sweep import SETTINGS, Outcome, Row, SweepRun, failed_row, row_of
from rtcli.io.profile_yaml import LoadedProfile

ATTEMPTS = 2
"""Times a run is tried on a worker that dies (or stops answering) under it before it is
reported failed."""
CHUNKS_PER_WORKER = 6
"""Chunks per worker a sweep is cut into at least (the last ones balance the load)."""
MAX_CHUNK = 32
"""Runs per chunk at most (a chunk is what a worker's death puts back in the queue)."""


@dataclass(frozen=True)
class SweepContext:
    """What every run of a sweep needs, sent once to each worker: the profile, the paths
    by their names in the spec, where to keep run files (None: nowhere) and their names."""

    profile: LoadedProfile
    paths: Mapping[str, NominalPath]
    keep_runs: Path | None = None
    kept_names: KeptNames | None = None

    @cached_property
    def token(self) -> str:
        """Identifies the context in a worker's caches."""
        digest = hashlib.sha256(self.profile.digest.encode())
        for name in sorted(self.paths):
            digest.update(name.encode() + path_digest(self.paths[name]).encode())
        return digest.hexdigest()


def path_digest(path: NominalPath) -> str:
    """'sha256:…' of a path's samples (t, q, q̇, q̈): the same path, the same digest."""
    trajectory = path.trajectory
    digest = hashlib.sha256()
    for array in (trajectory.t, trajectory.q, trajectory.dq, trajectory.ddq):
        digest.update(np.ascontiguousarray(array, dtype="<f8").tobytes())
    return "sha256:" + digest.hexdigest()


_VOLTAGES: dict[tuple[str, str, float, float], Voltages] = {}
"""A worker's feedforwards, by context and control model (a sweep's runs of one path and
model are neighbours; a few dozen are kept)."""
_VOLTAGES_KEPT = 64


def _voltages(context: SweepContext, run: SweepRun) -> Voltages:
    key = (context.token, *run.control_model)
    found = _VOLTAGES.get(key)
    if found is None:
        if len(_VOLTAGES) >= _VOLTAGES_KEPT:
            _VOLTAGES.pop(next(iter(_VOLTAGES)))
        found = compute_voltages(context.paths[run.path], run.model_error, run.model_load)
        _VOLTAGES[key] = found
    return found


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


def one_blas_thread() -> Any:
    """A context in which numpy's BLAS runs one thread (the same rounding everywhere; a
    run uses no scipy, whose own OpenBLAS this would not reach)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def run_chunk(context: SweepContext, chunk: Sequence[SweepRun]) -> list[tuple[int, Row]]:
    """The rows of a chunk of runs (what a Dask task computes)."""
    with one_blas_thread():
        return [(run.index, run_one(context, run)) for run in chunk]


def run_one(context: SweepContext, run: SweepRun, between: Callable[[], None] | None = None) -> Row:
    """One run of a sweep, replayed `run.generations` times: its table row (a run that
    cannot be made, e.g. its feedforward beyond the motors, is a failed row). `between` is
    called after each replay but the last (a worker's sign of life)."""
    try:
        voltages = _voltages(context, run)
        settings = settings_of(
            load=run.load, adaptive=run.adaptive, plant=run.plant,
            no_feedforward=not run.feedforward, structure=run.structure,
            update_every=run.update_every, adaptation_scale=run.adaptation_scale, seed=run.seed,
        )  # fmt: skip
        last: Run | None = None
        best: dict[str, tuple[float, int]] = {}
        drifted: str | None = None
        for generation in range(1, run.generations + 1):
            last = replay_voltages(voltages, settings)
            if settings.adaptive and not last.diverged:  # the last replay against the best
                drifted = drift_warning(last, best)
            if context.keep_runs is not None:
                _keep(context, run, last)
            if last.diverged or generation == run.generations:
                break  # the table the last one leaves is not needed (0.4 ms a run)
            if between is not None:
                between()
            voltages = last.next
        assert last is not None  # generations >= 1
        return row_of(run, dataclasses.replace(_outcome(last), drifted=drifted))
    except RtcliError as error:
        return failed_row(run, error.message)


def _outcome(run: Run) -> Outcome:
    result, trajectory = run.result, run.source.path.trajectory
    spans = trajectory.waves if trajectory.waves.shape[0] else trajectory.segments
    d = result.divergence
    return Outcome(
        run.generation, result.t, result.e, result.u_applied, result.u_command, spans,
        run.payload, None if d is None else (d.time, f"{d.axis}: {d.reason}"),
    )  # fmt: skip


def _keep(context: SweepContext, run: SweepRun, replayed: Run) -> None:
    """Write a run's file into the staging folder (`Sweep.keep` moves it into place)."""
    assert context.keep_runs is not None and context.kept_names is not None
    name = context.kept_names.name(run.index, replayed.generation)
    options = {"index": str(run.index), **{k: str(getattr(run, k)) for k in SETTINGS}}
    # force: the staging folder is this sweep's own, and a retried run writes its files again
    replayed.to_mcap(context.keep_runs / name, force=True, command="rtcli sweep", options=options)
