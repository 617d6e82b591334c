"""`rtcli plot FILE.mcap... -o FIG.png|.svg|.pdf`: tracking errors (the paper's Figs. 7–11),
the desired path (Fig. 6), motor voltages or adapted parameters, several files overlaid
(the figures: `rtcli.api.figures`)."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from rtcli.cli.command_line import choice
from rtcli.cli.common import ForceOption, goal_option
from rtcli.cli.errors import user_errors


class What(StrEnum):
    """What to plot."""

    errors = "errors"
    path = "path"
    voltages = "voltages"
    parameters = "parameters"
    heatmap = "heatmap"


def plot(
    files: Annotated[
        list[Path],
        typer.Argument(
            metavar="FILE.mcap...", help="rtcli files to plot, overlaid.", show_default=False
        ),
    ],
    output: Annotated[
        Path,
        typer.Option(
            "--output",
            "-o",
            metavar="FIG.png",
            help="The image to write (required): .png, .svg or .pdf.",
            show_default=False,
        ),
    ],
    what: Annotated[
        What,
        typer.Option(
            "--what",
            metavar="WHAT",
            parser=choice(What),
            help="What to plot: errors (the tracking errors, the default), path (the desired "
            "path), voltages (the motor voltages), parameters (the adapted parameters) or "
            "heatmap (a sweep's worst RMS over load x model error).",
        ),
    ] = What.errors,
    force: bool = ForceOption,
    goal: Annotated[Path | None, goal_option()] = None,
) -> None:
    """Plot tracking errors, paths, voltages, parameters or a sweep.

    The tracking errors are the paper's Figs. 7-11, the desired path its Fig. 6; several
    files are overlaid, each labelled by its settings. Every other wave (or segment) of
    the path is shaded; a run that diverged is marked where it stopped. A sweep file's
    heat map: the worst RMS error of each load x model error, turntable and arm. A
    rosbag2 recording of an exported goal is plotted as a run, read with --goal.

    \b
    Examples:
      rtcli plot run.mcap -o errors.png
      rtcli plot fixed.mcap adaptive.mcap -o compare.svg
      rtcli plot run.mcap --what path -o path.pdf
      rtcli plot sweep.mcap --what heatmap -o sweep.png
    """
    with user_errors():
        from rtcli.api.figures import figure_of, output_format, save_figure
        from rtcli.api.outputs import check_target

        output_format(output)
        check_target(output, force)  # before the files are read, not after
        figure = figure_of(files, what.value, goal)
        save_figure(figure, output, force=force)
        typer.echo(f"{output}: {what.value} of {len(files)} file(s)")
