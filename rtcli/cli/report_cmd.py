"""`rtcli report FILE.mcap`: tracking-error statistics of a run (and what any rtcli file
holds), as rich tables or JSON, with CI gates `--max-rms` and `--max-abs`.

Exit codes: 0 all gates hold (or none given); 4 a gate failed (each failing figure is
printed to stderr) or the run diverged while gates were given; 2 a malformed
``AXIS=VALUE`` or an unknown axis (the command line cannot be read); 1 a negative limit,
a bad file, or a gate on a file without tracking error.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from rtcli.cli.common import ErrorKind, error_option, goal_option
from rtcli.cli.errors import user_errors
from rtcli.core.errors import InvalidInputError, ThresholdError, UsageError

if TYPE_CHECKING:
    from rtcli.api.reports import Check, Threshold
    from rtcli.api.sweep_reports import SweepReport
    from rtcli.io.run_summary import FileSummary


def parse_thresholds(option: str, texts: list[str] | None) -> list[Threshold]:
    """``AXIS=VALUE`` texts of one option → thresholds; UsageError (exit 2) for a
    malformed text, an unknown axis (listing the known ones) or a value that is no finite
    number; InvalidInputError (exit 1) for a negative limit."""
    from rtcli.api.reports import UNITS, Threshold
    from rtcli.api.results import AXES

    out = []
    for text in texts or []:
        axis, sep, value = text.partition("=")
        axis = axis.strip()
        if not sep or not axis or not value.strip():
            example = f"{axis}=2e-4" if axis in AXES and not sep else "arm=2e-4"
            raise UsageError(
                f"{option} {text!r}: expected AXIS=VALUE, e.g. {option} {example}",
                hint=f"axes: {', '.join(AXES)}; the value is joined to the axis by '='",
            )
        if axis not in AXES:
            raise UsageError(
                f"{option} {text!r}: unknown axis {axis!r}; known axes: {', '.join(AXES)}"
            )
        try:
            limit = float(value)
        except ValueError:
            raise UsageError(
                f"{option} {text!r}: {value.strip()!r} is not a number",
                hint=f"e.g. {option} {axis}=2e-4 ({UNITS[axis]})",
            ) from None
        if not math.isfinite(limit):
            raise UsageError(f"{option} {text!r}: {value.strip()!r} is not a finite number")
        if limit < 0.0:
            raise InvalidInputError(f"{option} {text!r}: expected a limit >= 0 {UNITS[axis]}")
        out.append(Threshold(option, axis, limit))
    return out


def _checked(option: str) -> Callable[[list[str] | None], list[str] | None]:
    """A parse-time check of a gate's AXIS=VALUE texts: it runs as the option is read, so
    that ``--max-rms turntable 2e-4`` is told its form, not that FILE came twice."""

    def check(texts: list[str] | None) -> list[str] | None:
        with user_errors():  # its exit code, from within the parser too
            parse_thresholds(option, texts)
        return texts

    return check


def report(
    file: Annotated[
        Path,
        typer.Argument(
            metavar="FILE.mcap",
            help="A run file, a sweep file, or any rtcli file.",
            show_default=False,
        ),
    ],
    json_output: Annotated[
        bool, typer.Option("--json", help="Print one JSON document (schema rtcli.report/2).")
    ] = False,
    max_rms: Annotated[
        list[str] | None,
        typer.Option(
            "--max-rms",
            metavar="AXIS=VALUE",
            callback=_checked("--max-rms"),
            help="Fail (exit 4) if the axis's RMS error exceeds VALUE (rad or m); "
            "repeatable. Axes: turntable, arm, rotation_motor.",
            show_default=False,
        ),
    ] = None,
    max_abs: Annotated[
        list[str] | None,
        typer.Option(
            "--max-abs",
            metavar="AXIS=VALUE",
            callback=_checked("--max-abs"),
            help="Fail (exit 4) if the axis's largest |e| exceeds VALUE (rad or m); repeatable.",
            show_default=False,
        ),
    ] = None,
    error: Annotated[ErrorKind, error_option("the gates")] = ErrorKind.measured,
    goal: Annotated[Path | None, goal_option()] = None,
) -> None:
    """Show a run's tracking-error statistics and gate on them.

    Per axis (turntable, arm, rotation_motor): RMS, max |e| and when, mean, 95th
    percentile, RMS per wave, as the encoders show them, with the true error's RMS of a
    simulated run and the encoders' floor (what a perfect tracker would show) beside; the
    control effort, the adapted parameters and the settings. A trajectory, voltages or
    teach file: the statistics of its path. A sweep file: its outcomes, the worst and best
    run per axis, the settings that vary and the table (--json: every row); a gate then
    holds on its worst run, and fails if any diverged. A rosbag2 recording of a goal
    'rtcli export' wrote (the bag's folder or its .mcap): its run on the goal's path, read
    with --goal.

    Exit 0 when every gate holds, 4 when one fails (a diverged run fails every gate),
    2 for a malformed AXIS=VALUE or an unknown axis, 1 for a negative VALUE or a bad file.

    \b
    Examples:
      rtcli report run.mcap
      rtcli report run.mcap --json --max-rms arm=2e-4 --max-rms turntable=2e-4
      rtcli report run.mcap --error true --max-rms arm=3e-6
      rtcli report recording/ --goal run.mcap
    """
    with user_errors():
        thresholds = parse_thresholds("--max-rms", max_rms) + parse_thresholds("--max-abs", max_abs)
        from rtcli.api.sweep_reports import SweepReport, report_any

        result = report_any(file, thresholds, error.value, goal)
        if json_output:
            import json

            typer.echo(json.dumps(result.document, indent=2, allow_nan=False))
        else:
            from rtcli.cli.report_render import print_report, print_sweep_report, report_console

            if isinstance(result, SweepReport):
                print_sweep_report(result, report_console())
            else:
                print_report(result.statistics, report_console())
        if isinstance(result, SweepReport):
            finish_sweep_checks(result)
        else:
            finish_checks(result.statistics, list(result.checks))


def finish_sweep_checks(result: SweepReport) -> None:
    """Print each gate's sentence to stderr; ThresholdError (exit 4) if any failed."""
    for c in result.checks:
        typer.echo(c.message, err=True)
    failed = sum(not c.passed for c in result.checks)
    if failed:
        raise ThresholdError(f"{failed} of {len(result.checks)} thresholds failed on the sweep")


def finish_checks(summary: FileSummary, checks: list[Check]) -> None:
    """Print each gate's sentence to stderr; ThresholdError (exit 4) if any failed."""
    if not checks:
        return
    if summary.diverged:
        when = summary.settings.get("diverged_time")
        at = f" at t = {when:.3f} s" if isinstance(when, float) else ""
        typer.echo(f"{summary.file}: the run diverged{at}; no gate holds on it", err=True)
    for c in checks:
        typer.echo(c.message, err=True)
    failed = sum(not c.passed for c in checks)
    if failed:
        why = " (the run diverged)" if summary.diverged else ""
        raise ThresholdError(f"{failed} of {len(checks)} thresholds failed{why}")
