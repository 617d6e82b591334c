"""Sweeps: hundreds of replays over a grid of settings, one table row each, on the local
cores or a Dask cluster (`rtcli.api.executors`); the table written as MCAP, CSV or Parquet.

A sweep's rows depend on its spec and profile only: the same sweep gives the same table
bytes whatever executes it, with however many workers, in whatever order (each run in
`rtcli.api.sweep_runs`). `prepare` does every check before any run (the spec, its paths,
the executor, the kept runs' folder and names against the command's other outputs), and
says what the sweep will cost (`PreparedSweep.samples`, `estimated_seconds`); `execute`
runs it; `sweep` does both.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from rtcli.api.executors import executor_for
from rtcli.api.inputs import ProfileLike, load_profile, read_path, skew_sine
from rtcli.api.kept_runs import KeptNames, Staging, check_collisions, check_folder
from rtcli.api.sweep_result import Sweep
from rtcli.api.sweep_runs import SweepContext, path_digest
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_SWEEP_SAMPLES
from rtcli.core.study.sweep import Defaults, Row, SweepRun, SweepTable, expand
from rtcli.io.profile_yaml import LoadedProfile
from rtcli.io.shipped import resolve
from rtcli.io.sweep_file import LoadedSweep, load_sweep

if TYPE_CHECKING:
    from rtcli.api.executors import Executor

Progress = Callable[[int, int], None]
"""Called with (runs done, runs in all) as a sweep goes."""

SECONDS_PER_SAMPLE = 0.8e-6
"""s of one core per path sample of a replay on the 5-DOF plant with the compiled loop, a
sweep's overheads included (benchmarks/bench_sweep.py: 747 runs/s on 2 cores of the
3,401-sample four-wave path)."""
PYTHON_LOOP_FACTOR = 100.0
"""The Python loop's time over the compiled one's (no C compiler)."""
EXTENDED_FACTOR = 2.3
"""The 11-DOF plant's time over the 5-DOF one's (4.1 ms against 1.8 ms a replay)."""
SECONDS_PER_KEPT_FILE = 0.035
"""s of one core to write one kept run's file (52 runs/s on 2 cores with --keep-runs)."""
ESTIMATE_FROM = 10.0
"""s: a sweep expected to take longer says so before it starts."""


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
    return loaded, SweepContext(profile_file, paths), runs


@dataclass(frozen=True)
class PreparedSweep:
    """A sweep checked and ready to run: its spec (as given, and loaded), context and runs,
    the executor (and how many local workers, None on an existing cluster), the kept runs'
    folder (None: none kept) and `force`, and notes for the user (a capped --workers)."""

    spec: str
    loaded: LoadedSweep
    context: SweepContext
    runs: tuple[SweepRun, ...]
    executor: Executor
    workers: int | None
    keep: Path | None
    force: bool
    notes: tuple[str, ...] = ()

    @property
    def samples(self) -> int:
        """Path samples it replays in all: Σ over runs of generations × path samples."""
        lengths = {name: p.trajectory.t.shape[0] for name, p in self.context.paths.items()}
        return sum(r.generations * lengths[r.path] for r in self.runs)

    def estimated_seconds(self, compiled: bool = True) -> float:
        """Its time on one core, roughly (with the compiled loop, or the Python one)."""
        lengths = {name: p.trajectory.t.shape[0] for name, p in self.context.paths.items()}
        per_sample = SECONDS_PER_SAMPLE * (1.0 if compiled else PYTHON_LOOP_FACTOR)
        total = 0.0
        for r in self.runs:
            plant = EXTENDED_FACTOR if r.plant == "extended" else 1.0
            total += r.generations * lengths[r.path] * per_sample * plant
            if self.keep is not None:
                total += r.generations * SECONDS_PER_KEPT_FILE
        return total

    @property
    def asks_first(self) -> bool:
        """Whether it replays more than MAX_SWEEP_SAMPLES (it then runs only when asked to)."""
        return self.samples > MAX_SWEEP_SAMPLES

    def estimate(self, compiled: bool = True) -> str | None:
        """'3,000 replays, 10,203,000 path samples: about 12 s on 2 workers' for a sweep
        expected to take ESTIMATE_FROM or more (or that asks first), else None."""
        seconds = self.estimated_seconds(compiled)
        if seconds / (self.workers or 1) < ESTIMATE_FROM and not self.asks_first:
            return None
        replays = sum(r.generations for r in self.runs)
        plural = "s" if self.workers != 1 else ""
        where = (
            f"about {duration_text(seconds / self.workers)} on {self.workers} worker{plural}"
            if self.workers
            else f"about {duration_text(seconds)} of one core's time"
        )
        return f"{replays:,} replays, {self.samples:,} path samples: {where}"

    def unasked(self, compiled: bool = True) -> InvalidInputError:
        """The refusal of a sweep that `asks_first` where no one can be asked."""
        return InvalidInputError(
            f"{self.estimate(compiled)}: more than MAX_SWEEP_SAMPLES = {MAX_SWEEP_SAMPLES:,} "
            "(rtcli/core/limits.py), and no terminal to ask",
            hint="add --yes to run it, or split the sweep",
        )


def duration_text(seconds: float) -> str:
    """'45 s', '12 min', '3.5 h', '4.2 days'."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 172_800:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86_400:,.1f} days"


def loop_warnings(local: bool) -> tuple[list[str], bool]:
    """Why this machine's replays run the Python loop, and why rtcli's cache could not be
    used (`loop_build.take_note`: once a day), for a sweep that runs here (`local`); and
    whether the compiled loop runs (on an existing cluster: assumed, nothing said)."""
    if not local:
        return [], True
    from rtcli.api.replaying import slow_loop_warning
    from rtcli.core.control.loop_build import take_note

    warning, note = slow_loop_warning(), take_note()
    return [line for line in (warning, note) if line is not None], warning is None


def prepare(
    spec: str | Path,
    *,
    profile: ProfileLike = None,
    workers: int | None = None,
    scheduler: str | None = None,
    keep_runs: str | Path | None = None,
    force: bool = False,
    allow_long: bool = False,
    outputs: Mapping[str, Path] | None = None,
) -> PreparedSweep:
    """Every check of `sweep` before any run: the spec and its paths, the executor's
    options (a --workers beyond the runs or the cores capped, with a note), the kept
    runs' folder and names (taken ones refused unless `force`; none may be one of the
    command's other `outputs`, by option: {"-o": path, …})."""
    loaded, context, runs = plan(spec, profile=profile, allow_long=allow_long)
    executor, note = executor_for(workers, scheduler, len(runs))
    count = getattr(executor, "workers", 1)
    keep = Path(keep_runs) if keep_runs is not None else None
    if keep is not None:
        names = KeptNames.of(runs)
        check_collisions(keep, names, outputs or {})
        check_folder(keep, names, force)
        context = dataclasses.replace(context, keep_runs=keep, kept_names=names)
    notes = () if note is None else (note,)
    return PreparedSweep(str(spec), loaded, context, runs, executor, count, keep, force, notes)


def execute(
    prepared: PreparedSweep,
    progress: Progress | None = None,
    write: Callable[[Sweep], object] | None = None,
) -> Sweep:
    """Run a prepared sweep; then put its kept runs in place and call `write(result)`
    (the command line's own output): if `write` fails or is interrupted, the kept runs
    it linked into place are taken back (without --force: with it, replaced files are
    gone), so that a failure leaves nothing."""
    context = prepared.context
    if prepared.keep is None or context.kept_names is None:
        result = _result(prepared, run_all(prepared.executor, context, prepared.runs, progress))
        if write is not None:
            write(result)
        return result
    with Staging(prepared.keep, context.kept_names, prepared.force) as staging:
        staged = dataclasses.replace(context, keep_runs=staging.path)
        result = _result(prepared, run_all(prepared.executor, staged, prepared.runs, progress))
        failed = {row["index"] for row in result.rows if row["outcome"] == "failed"}
        staging.commit(lambda index: index not in failed)
        try:
            if write is not None:
                write(result)
        except BaseException:
            staging.rollback()
            raise
    return result


def _result(prepared: PreparedSweep, rows: tuple[Row, ...]) -> Sweep:
    context, loaded = prepared.context, prepared.loaded
    return Sweep(
        SweepTable(rows), context.profile, loaded.text, loaded.spec.description,
        {name: path_digest(p) for name, p in sorted(context.paths.items())},
        options={"spec": prepared.spec},
    )  # fmt: skip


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
    process; capped at the runs and at 2 per core); `scheduler`: "local" (a Dask
    LocalCluster of `workers`) or "tcp://HOST:PORT" (an existing Dask cluster); `keep_runs`:
    a folder for each run's MCAP file as well (`run-0000.mcap`, …; existing ones refused
    unless `force`).

    Example: ``rtcli.sweep("load-model-error.yaml").worst("arm")["load"]`` → kg
    """
    prepared = prepare(
        spec, profile=profile, workers=workers, scheduler=scheduler, keep_runs=keep_runs,
        force=force, allow_long=allow_long,
    )  # fmt: skip
    return execute(prepared, progress)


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
