"""`rtcli learn`: the next stored voltages from a real robot's recorded run."""

from __future__ import annotations

from pathlib import Path

import typer

from rtcli.cli.command_line import choice
from rtcli.cli.common import (
    AdaptationScaleOption,
    ForceOption,
    UpdateEveryOption,
    command_of,
    options_of,
)
from rtcli.cli.errors import user_errors
from rtcli.cli.replay_cmd import StructureName


def learn(
    ctx: typer.Context,
    recording: Path = typer.Argument(
        ...,
        metavar="RECORDING",
        help="A rosbag2 recording of an exported goal's run: the bag's folder or its .mcap.",
        show_default=False,
    ),
    goal: Path = typer.Option(
        ...,
        "--goal",
        metavar="GOAL.mcap",
        help="The voltages or run file 'rtcli export' was given for the goal (required).",
        show_default=False,
    ),
    output: Path = typer.Option(
        ...,
        "--output",
        "-o",
        metavar="OUT.mcap",
        help="The voltages file to write (required): the next table and parameters.",
        show_default=False,
    ),
    structure: StructureName | None = typer.Option(
        None,
        "--structure",
        metavar="NAME",
        parser=choice(StructureName),
        help="The adaptation structure (payload or paper). Default: the profile's.",
        show_default=False,
    ),
    update_every: int | None = UpdateEveryOption,
    adaptation_scale: float | None = AdaptationScaleOption,
    force: bool = ForceOption,
) -> None:
    """Learn the next stored voltages from a robot's recorded run.

    The adaptation law 'rtcli replay --adaptive' runs on-line, driven off-line by the
    errors the recording shows along the goal's path (in a closed loop around the control
    model, so that a run's worth of errors does not overshoot), gives the next stored
    voltages and control parameters: a voltages file to export again ('rtcli export OUT
    -o DIR') or to replay. Prints how much of the path the recording covered, its RMS
    errors and the payload identified from it.

    \b
    Examples:
      rtcli learn recording/ --goal run.mcap -o next.mcap
      rtcli learn recording/recording_0.mcap --goal voltages.mcap -o next.mcap
    """
    with user_errors():
        from rtcli.api.learning import learn as learn_from
        from rtcli.api.outputs import check_target

        check_target(output, force)  # before the work, not after it
        learnt = learn_from(
            recording, goal=goal, structure=None if structure is None else structure.value,
            update_every=update_every, adaptation_scale=adaptation_scale,
        )  # fmt: skip
        learnt.next.to_mcap(output, force=force, command=command_of(ctx), options=options_of(ctx))
        e = learnt.rms
        typer.echo(
            f"{output}: {learnt.headline()}; RMS error turntable {e['turntable']:.3g} rad, "
            f"arm {e['arm']:.3g} m, rotation motor {e['rotation_motor']:.3g} rad (as the "
            "encoders showed it)"
        )
