"""`rtcli compare runs BASE.mcap OTHER.mcap...`: run statistics side by side, each as a
ratio to the base run, the settings that differ, and the CI gate `--fail-if-worse PCT`.

Ratios are other / base (below 1: the other run is better). Runs of different paths
(/trajectory differs) or profiles (digest differs) are compared with a warning on stderr.
Exit codes: 0; 4 when `--fail-if-worse` finds an RMS more than PCT % above the base's (or a
diverged run); 1 a bad file, a file that is not a run, a negative PCT; 2 an unknown `--axis`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from rtcli.cli.command_line import RtcliCommand, RtcliGroup, number
from rtcli.cli.common import ErrorKind, error_option, goal_option
from rtcli.cli.errors import user_errors
from rtcli.core.errors import ThresholdError, UsageError

app = typer.Typer(
    cls=RtcliGroup, help="Compare runs, or sweeps, against a base.", no_args_is_help=True
)

AxisOption = typer.Option(
    "--axis",
    metavar="AXIS",
    help="An axis that --fail-if-worse checks: turntable, arm or rotation_motor; "
    "repeatable. Default: all three.",
    show_default=False,
)


def gated_axes(axis: list[str] | None, fail_if_worse: float | None) -> list[str]:
    """The axes --fail-if-worse checks (all three by default); UsageError (exit 2) for an
    unknown one, InvalidInputError (exit 1) for a PCT below 0."""
    from rtcli.api.reports import check_fail_if_worse
    from rtcli.api.results import AXES

    check_fail_if_worse(fail_if_worse)
    axes = list(dict.fromkeys(axis)) if axis else list(AXES)
    unknown = [a for a in axes if a not in AXES]
    if unknown:
        raise UsageError(f"--axis {unknown[0]!r}: unknown axis; known axes: {', '.join(AXES)}")
    return axes


@app.command("runs", cls=RtcliCommand)
def runs(
    base: Annotated[
        Path,
        typer.Argument(metavar="BASE.mcap", help="The run to compare against.", show_default=False),
    ],
    others: Annotated[
        list[Path],
        typer.Argument(
            metavar="OTHER.mcap...", help="The runs to compare with BASE.", show_default=False
        ),
    ],
    json_output: Annotated[
        bool, typer.Option("--json", help="Print one JSON document (schema rtcli.compare/1).")
    ] = False,
    fail_if_worse: Annotated[
        float | None,
        typer.Option(
            "--fail-if-worse",
            metavar="PCT",
            parser=number,
            help="Exit 4 if any run's RMS error on an axis is more than PCT % above BASE's "
            "(PCT >= 0).",
            show_default=False,
        ),
    ] = None,
    axis: Annotated[list[str] | None, AxisOption] = None,
    error: Annotated[ErrorKind, error_option("the comparison")] = ErrorKind.measured,
    goal: Annotated[Path | None, goal_option()] = None,
) -> None:
    """Compare runs with a base run, side by side.

    The tracking-error statistics of each run as ratios to the base's ("... is 6.3x
    better on the arm"), the control effort and the settings that differ. Runs of
    another path or profile than the base are compared with a warning. A rosbag2
    recording of an exported goal is a run too, read with --goal.

    \b
    Examples:
      rtcli compare runs base.mcap adaptive.mcap
      rtcli compare runs base.mcap new.mcap --fail-if-worse 5 --axis arm
      rtcli compare runs base.mcap new.mcap --error true
      rtcli compare runs run.mcap recording/ --goal run.mcap
    """
    with user_errors():
        from rtcli.api.reports import compare

        axes = gated_axes(axis, fail_if_worse)
        result = compare(
            base, *others, fail_if_worse=fail_if_worse, axes=axes, error=error.value, goal=goal
        )
        for w in result.warnings:
            typer.echo(f"Warning: {w}", err=True)
        if json_output:
            import json

            typer.echo(json.dumps(result.document, indent=2, allow_nan=False))
        else:
            from rtcli.cli.report_render import print_comparison, report_console

            print_comparison(
                list(result.summaries), list(result.ratios), result.differing,
                list(result.sentences), report_console(),
            )  # fmt: skip
        for _, message in result.checks:
            typer.echo(message, err=True)
        failed = sum(f for f, _ in result.checks)
        if failed:
            raise ThresholdError(
                f"{failed} of {len(result.checks)} comparisons are more than "
                f"{fail_if_worse:g} % worse than the base"
            )


@app.command("sweeps", cls=RtcliCommand)
def sweeps(
    base: Annotated[
        Path,
        typer.Argument(
            metavar="BASE.mcap", help="The sweep to compare against.", show_default=False
        ),
    ],
    others: Annotated[
        list[Path],
        typer.Argument(
            metavar="OTHER.mcap...", help="The sweeps to compare with BASE.", show_default=False
        ),
    ],
    json_output: Annotated[
        bool,
        typer.Option("--json", help="Print one JSON document (schema rtcli.compare-sweeps/1)."),
    ] = False,
    fail_if_worse: Annotated[
        float | None,
        typer.Option(
            "--fail-if-worse",
            metavar="PCT",
            parser=number,
            help="Exit 4 if any sweep's worst RMS error on an axis is more than PCT % above "
            "BASE's, or any of its runs diverged or failed (PCT >= 0).",
            show_default=False,
        ),
    ] = None,
    axis: Annotated[list[str] | None, AxisOption] = None,
) -> None:
    """Compare sweeps with a base sweep, worst cases first.

    Per axis, each sweep's worst, median and best RMS error as ratios to the base's, and
    of the runs both sweeps made (the same settings) how many are better. A regression
    gate for a controller change: the same sweep before and after.

    \b
    Examples:
      rtcli compare sweeps before.mcap after.mcap
      rtcli compare sweeps before.mcap after.mcap --fail-if-worse 5 --axis arm
    """
    with user_errors():
        from rtcli.api.sweep_reports import compare_sweeps

        axes = gated_axes(axis, fail_if_worse)
        result = compare_sweeps(base, *others, fail_if_worse=fail_if_worse, axes=axes)
        if json_output:
            import json

            typer.echo(json.dumps(result.document, indent=2, allow_nan=False))
        else:
            from rtcli.cli.report_render import print_sweep_comparison, report_console

            print_sweep_comparison(result, report_console())
        for _, message in result.checks:
            typer.echo(message, err=True)
        failed = sum(f for f, _ in result.checks)
        if failed:
            raise ThresholdError(
                f"{failed} of {len(result.checks)} comparisons fail --fail-if-worse "
                f"{fail_if_worse:g} %"
            )
