"""Sweeps: hundreds of replays over a grid of settings, one table row each, on the local
cores or a Dask cluster (`rtcli.api.executors`); the table written as MCAP, CSV or Parquet.

A sweep's rows depend on its spec and profile only: the same sweep gives the same table
bytes whatever executes it, with however many workers, in whatever order (each run in
`rtcli.api.sweep_runs`).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from rtcli.api.executors import executor_for
from rtcli.api.inputs import ProfileLike, load_profile, read_path, skew_sine
from rtcli.api.sweep_result import Sweep
from rtcli.api.sweep_runs import SweepContext, kept_name, path_digest
from rtcli.core.errors import InvalidInputError
from rtcli.core.study.sweep import (
    Defaults,
    Row,
    SweepRun,
    SweepTable,
    expand,
)
from rtcli.io.atomic import check_target
from rtcli.io.profile_yaml import LoadedProfile
from rtcli.io.shipped import resolve
from rtcli.io.sweep_file import (
    LoadedSweep,
    load_sweep,
)

if TYPE_CHECKING:
    from rtcli.api.executors import Executor

Progress = Callable[[int, int], None]
"""Called with (runs done, runs in all) as a sweep goes."""


def defaults_of(profile: LoadedProfile) -> Defaults:
    """What a sweep takes from the profile: the arm's maximum load, the adaptation's
    structure, scale and update period."""
    p = profile.profile
    adaptation = p.controller.adaptation
    return Defaults(p.arm.max_load, adaptation.structure, adaptation.scale, adaptation.update_every)


def load_spec(spec: str | Path, profile: ProfileLike = None) -> tuple[LoadedSweep, LoadedProfile]:
    """A sweep spec file (a shipped one by its name) validated against its profile."""
    loaded = load_profile(profile)
    return load_sweep(Path(spec), defaults_of(loaded)), loaded


def plan(
    spec: str | Path, *, profile: ProfileLike = None, allow_long: bool = False
) -> tuple[LoadedSweep, SweepContext, tuple[SweepRun, ...]]:
    """Everything a sweep runs, before it runs: the spec, the context (its paths read and
    checked) and the runs in order. Every problem of the spec or a path is raised here."""
    loaded, profile_file = load_spec(spec, profile)
    folder = loaded.source.parent
    paths = {}
    for name in dict.fromkeys(loaded.spec.grid.path):
        file = Path(name)
        beside = folder / file
        file = (
            beside if not file.is_absolute() and beside.exists() else resolve(file, "trajectories")
        )
        if file.suffix.lower() in (".yaml", ".yml"):
            paths[name] = skew_sine(file, profile=profile_file, allow_long=allow_long)
        else:
            paths[name] = read_path(file, profile=profile_file, allow_long=allow_long)
    runs = expand(loaded.spec, defaults_of(profile_file))
    width = max(4, len(str(len(runs) - 1)))
    names = {r.index: f"run-{r.index:0{width}d}" for r in runs}
    return loaded, SweepContext(profile_file, paths, None, names), runs


def sweep(
    spec: str | Path,
    *,
    profile: ProfileLike = None,
    workers: int | None = None,
    scheduler: str | None = None,
    keep_runs: str | Path | None = None,
    force: bool = False,
    allow_long: bool = False,
    progress: Progress | None = None,
) -> Sweep:
    """Run a sweep spec (a shipped one by its name, e.g. ``load-model-error.yaml``): every
    run of its grid replayed, one table row each (settings; per axis RMS, max |e| and
    last-wave RMS, rad or m; per motor RMS and peak voltage, V, and saturation share; the
    payload, kg; outcome). `workers`: local processes (default: every core; 1 runs in this
    process); `scheduler`: "local" (a Dask LocalCluster of `workers`) or "tcp://HOST:PORT"
    (an existing Dask cluster); `keep_runs`: a folder for each run's MCAP file as well
    (`run-0000.mcap`, …; existing ones refused unless `force`).

    Example: ``rtcli.sweep("load-model-error.yaml").worst("arm")["load"]`` → kg
    """
    loaded, context, runs = plan(spec, profile=profile, allow_long=allow_long)
    executor = executor_for(workers, scheduler)
    keep = Path(keep_runs) if keep_runs is not None else None
    staging = None
    if keep is not None:
        staging = _staging(keep, context, runs, force)
        context = dataclasses.replace(context, keep_runs=staging)
    try:
        rows = run_all(executor, context, runs, progress)
        if keep is not None and staging is not None:
            _commit_kept(staging, keep, force)
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
    return Sweep(
        SweepTable(rows), context.profile, loaded.text, loaded.spec.description,
        {name: path_digest(p) for name, p in sorted(context.paths.items())},
        options={"spec": str(spec)},
    )  # fmt: skip


def run_all(
    executor: Executor,
    context: SweepContext,
    runs: Sequence[SweepRun],
    progress: Progress | None = None,
) -> tuple[Row, ...]:
    """Every run's row, in run order, by `executor`."""
    rows: list[Row | None] = [None] * len(runs)
    done = 0

    def on_row(index: int, row: Row) -> None:
        nonlocal done
        if rows[index] is None:
            done += 1
        rows[index] = row
        if progress is not None:
            progress(done, len(runs))

    executor.run(context, runs, on_row)
    missing = [r.index for r in runs if rows[r.index] is None]
    if missing:  # an executor must give every row; a bug otherwise, not a user's error
        raise RuntimeError(f"the executor returned no row for runs {missing[:5]}")
    return tuple(r for r in rows if r is not None)


def _staging(folder: Path, context: SweepContext, runs: Sequence[SweepRun], force: bool) -> Path:
    """A temporary folder inside `folder` for the kept runs, after checking that none of
    their names is taken (unless `force`)."""
    if not folder.is_dir():
        raise InvalidInputError(
            f"--keep-runs {folder}: no such folder", hint=f"create it first: mkdir -p {folder}"
        )
    for run in runs:
        for generation in range(1, run.generations + 1):
            check_target(folder / kept_name(context.run_names[run.index], run.generations,
                                            generation), force)  # fmt: skip
    return Path(tempfile.mkdtemp(prefix=".rtcli-sweep-", dir=folder))


def _commit_kept(staging: Path, folder: Path, force: bool) -> None:
    for file in sorted(staging.iterdir()):
        target = folder / file.name
        if force:
            os.replace(file, target)
        else:
            os.link(file, target)  # fails if the name was taken meanwhile
