"""A sweep's runs where they execute (in a worker process, a Dask task, or this process):
the context every run needs, and one run from its settings to its table row.

Every run computes under one BLAS thread (the executors see to it, in every process
alike: a multi-threaded dot product rounds differently), and a run that diverges or
cannot be made is a row, never a crash.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from rtcli.api.inputs import compute_voltages
from rtcli.api.replaying import replay_voltages, settings_of
from rtcli.api.results import NominalPath, Run, Voltages
from rtcli.core.errors import RtcliError
from rtcli.core.study.sweep import SETTINGS, Outcome, Row, SweepRun, failed_row, row_of
from rtcli.io.profile_yaml import LoadedProfile


@dataclass(frozen=True)
class SweepContext:
    """What every run of a sweep needs, sent once to each worker: the profile, the paths
    by their names in the spec, where to keep run files (None: nowhere), and the
    provenance of kept runs."""

    profile: LoadedProfile
    paths: Mapping[str, NominalPath]
    keep_runs: Path | None = None
    run_names: Mapping[int, str] = field(default_factory=dict)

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


def run_one(context: SweepContext, run: SweepRun) -> Row:
    """One run of a sweep, replayed `run.generations` times: its table row (a run that
    cannot be made, e.g. its feedforward beyond the motors, is a failed row)."""
    try:
        voltages = _voltages(context, run)
        settings = settings_of(
            load=run.load, adaptive=run.adaptive, plant=run.plant,
            no_feedforward=not run.feedforward, structure=run.structure,
            update_every=run.update_every, adaptation_scale=run.adaptation_scale, seed=run.seed,
        )  # fmt: skip
        last: Run | None = None
        for generation in range(1, run.generations + 1):
            last = replay_voltages(voltages, settings)
            if context.keep_runs is not None:
                _keep(context, run, last)
            if last.diverged or generation == run.generations:
                break  # the table the last one leaves is not needed (0.4 ms a run)
            voltages = last.next
        assert last is not None  # generations >= 1
        return row_of(run, _outcome(last))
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
    assert context.keep_runs is not None
    name = kept_name(context.run_names[run.index], run.generations, replayed.generation)
    options = {"index": str(run.index), **{k: str(getattr(run, k)) for k in SETTINGS}}
    replayed.to_mcap(context.keep_runs / name, command="rtcli sweep", options=options)


def kept_name(stem: str, generations: int, generation: int) -> str:
    """'run-0007.mcap' for one replay; 'run-0007-3.mcap' for the third of several."""
    return f"{stem}.mcap" if generations == 1 else f"{stem}-{generation}.mcap"
