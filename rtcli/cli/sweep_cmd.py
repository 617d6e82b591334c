"""`rtcli sweep SWEEP.yaml -o SWEEP.mcap`: many replays over a grid of settings, one table
row each, on every local core or a Dask cluster."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from rtcli.cli.command_line import integer
from rtcli.cli.common import (
    AllowLongOption,
    ForceOption,
    OutputOption,
    ProfileOption,
    QuietOption,
    command_of,
    options_of,
    progress_bar,
)
from rtcli.cli.errors import Interrupted, report_interrupt, user_errors

if TYPE_CHECKING:
    from rtcli.api.sweep_result import Sweep
    from rtcli.api.sweeps import PreparedSweep

SPEC_FORMAT = """\
\b
Sweep spec format (YAML; each setting a list; one left out takes its default):
  description: TEXT
  grid:
    path: [four-waves.yaml]      trajectory specs or files with a path
    model_error: [-0.3, 0, 0.3]  the control model's parameters x (1 + F)
    model_load: [0]              payload the control model assumes, kg
    plant: [simulation]          simulation (5 DOF) or extended (11 DOF)
    load: [0, 25, 50]            real payload, kg
    feedforward: [true]          false: PD alone
    adaptive: [false, true]      MRAC on-line
    structure: [payload]         default: the profile's (so adaptation_scale,
                                 update_every)
    seed: [0]                    the tachogenerators' noise
    generations: [1]             successive replays; the row is the last one's
  random:                        optional: seeded uniform draws, x the grid
    count: 40
    seed: 7
    load: [0, 50]                a range of load, model_error, model_load or
                                 adaptation_scale (one not on the grid)

Runs are the grid's product in this order (the first varies slowest) times the random
points; run k is the same run whatever executes it, and the table the same bytes."""


def sweep(
    ctx: typer.Context,
    spec: Path = typer.Argument(
        ...,
        metavar="SWEEP.yaml",
        help="A sweep spec: a file, or a shipped one by its name (load-model-error.yaml; "
        "see 'rtcli trajectory list').",
        show_default=False,
    ),
    output: Path = OutputOption,
    table: Path | None = typer.Option(
        None,
        "--table",
        metavar="FILE.csv",
        help="Also write the table as .csv or .parquet (for pandas, polars).",
        show_default=False,
    ),
    keep_runs: Path | None = typer.Option(
        None,
        "--keep-runs",
        metavar="DIR",
        help="Also write each run's MCAP file into DIR (run-0000.mcap, ...; all or none).",
        show_default=False,
    ),
    workers: int | None = typer.Option(
        None,
        "--workers",
        metavar="N",
        parser=integer,
        help="Local worker processes (1: this process). Default: every core.",
        show_default=False,
    ),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        metavar="ADDRESS",
        help="Run on Dask: 'local' (a LocalCluster of --workers processes) or "
        "tcp://HOST:PORT (an existing scheduler). Needs pip install 'rtcli[cluster]'.",
        show_default=False,
    ),
    profile: Path | None = ProfileOption,
    force: bool = ForceOption,
    quiet: bool = QuietOption,
    allow_long: bool = AllowLongOption,
    yes: bool = typer.Option(
        False,
        "--yes",
        "-y",
        help="Run a sweep beyond MAX_SWEEP_SAMPLES without asking (needed where no "
        "terminal can answer).",
    ),
) -> None:
    """Replay a path over a grid of settings; one table row per run.

    Per run: its settings and, of its last replay, the RMS, max |e| and last-wave RMS of
    each axis, the motor voltages' RMS, peak and saturation, the payload it ended with,
    and whether it diverged (a row, not an error). 'rtcli report', 'rtcli compare
    sweeps', 'rtcli plot --what heatmap' and 'rtcli inspect' read the file.

    \b
    Examples:
      rtcli sweep load-model-error.yaml -o sweep.mcap
      rtcli sweep my-sweep.yaml -o sweep.mcap --table sweep.parquet --workers 2
      rtcli sweep my-sweep.yaml -o sweep.mcap --scheduler tcp://10.0.0.5:8786
    """
    with user_errors():
        from rtcli.api.sweeps import execute, prepare

        outputs = _checked_outputs(output, table, force)
        prepared = prepare(
            spec, profile=profile, workers=workers, scheduler=scheduler, keep_runs=keep_runs,
            force=force, allow_long=allow_long, outputs=outputs,
        )  # fmt: skip
        _before_start(prepared, scheduler, yes)
        options = {k: v for k, v in options_of(ctx).items() if k != "yes"}

        def write(result: Sweep) -> None:
            result.to_mcap(output, force=force, command=command_of(ctx), options=options)

        start = time.perf_counter()
        with progress_bar("sweep", quiet) as progress:
            result = execute(prepared, progress, write)
        elapsed = time.perf_counter() - start
        if table is not None:
            _write_table(result, table, force, [p for p in (output, keep_runs) if p])
        for line in summary_lines(output, result, elapsed, keep_runs):
            typer.echo(line)
        if result.counts["failed"]:
            typer.echo(
                f"Warning: {result.counts['failed']} run(s) failed; their rows say why "
                f"(rtcli report {output})",
                err=True,
            )


def _checked_outputs(output: Path, table: Path | None, force: bool) -> dict[str, Path]:
    """The command's outputs by option, each checked, none the same file as another."""
    from rtcli.api.outputs import check_distinct, check_target
    from rtcli.api.sweep_result import table_format

    outputs = {"-o": output}
    check_target(output, force)  # before the work, not after it
    if table is not None:
        table_format(table)
        check_target(table, force)
        outputs["--table"] = table
    check_distinct(outputs)
    return outputs


def _before_start(prepared: PreparedSweep, scheduler: str | None, yes: bool) -> None:
    """Notes, warnings about the loop, the estimate and the question, before any run."""
    from rtcli.api.sweeps import loop_warnings

    for note in prepared.notes:
        typer.echo(f"Note: {note}", err=True)
    said, compiled = loop_warnings(scheduler in (None, "local"))
    for warning in said:
        typer.echo(f"Warning: {warning}", err=True)
    _confirm(prepared, compiled, yes)


def _write_table(result: Sweep, table: Path, force: bool, done: list[Path]) -> None:
    """The table after the sweep file (and the kept runs): an interrupt now says they are
    complete."""
    from rtcli.api.outputs import forget_commits

    forget_commits()  # the sweep file is complete: an interrupt may stop the table
    try:
        result.to_table(table, force=force)
    except Interrupted as interrupt:
        raise typer.Exit(report_interrupt(interrupt, done)) from None


def _confirm(prepared: PreparedSweep, compiled: bool, yes: bool) -> None:
    """Say what a long sweep will take before it starts; one that asks first goes on only
    with --yes or a terminal's yes."""
    from rtcli.core.errors import InvalidInputError

    text = prepared.estimate(compiled)
    if not prepared.asks_first or yes:
        if text is not None:
            typer.echo(f"Note: {text}", err=True)
        return
    if not (sys.stdin.isatty() and sys.stderr.isatty()):
        raise prepared.unasked(compiled)
    if not typer.confirm(f"{text}, more than MAX_SWEEP_SAMPLES. Run it?", default=False, err=True):
        raise InvalidInputError("not confirmed; nothing was run")


def summary_lines(output: Path, result: Sweep, elapsed: float, keep: Path | None) -> list[str]:
    """'sweep.mcap: 154 runs (154 ok) in 0.7 s, 220 runs/s' and the worst run per axis."""
    counts = result.counts
    runs = len(result.table.rows)
    outcome = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
    rate = runs / elapsed if elapsed > 0 else float("inf")
    lines = [f"{output}: {runs} runs ({outcome}) in {elapsed:.1f} s, {rate:.0f} runs/s"]
    if keep is not None:
        lines.append(f"  run files in {keep}")
    units = {"turntable": "rad", "arm": "m"}
    for axis, unit in units.items():
        worst = result.worst(axis)
        if worst is not None:
            lines.append(
                f"  worst {axis} RMS {worst[f'rms_{axis}']:.3g} {unit}: run {worst['index']} "
                f"({_settings_text(worst)})"
            )
    return lines


def _settings_text(row: dict[str, object]) -> str:
    mode = "adaptive" if row["adaptive"] else "fixed gains"
    error = float(row["model_error"])  # type: ignore[arg-type]
    text = f"{mode}, {row['load']:g} kg, {row['plant']}, model error {error * 100:+g} %"
    if row["generations"] != 1:
        text += f", replay {row['generation']}"
    return f"{row['path']}: {text}"
