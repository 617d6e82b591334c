"""`rtcli feedforward`: stored motor voltages from a path, by computed torque."""

from __future__ import annotations

from pathlib import Path

import typer

from rtcli.cli.command_line import number
from rtcli.cli.common import (
    AllowLongOption,
    ForceOption,
    OutputOption,
    ProfileOption,
    command_of,
    options_of,
)
from rtcli.cli.errors import user_errors


def feedforward(
    ctx: typer.Context,
    trajectory: Path = typer.Argument(
        ...,
        metavar="TRAJECTORY.mcap",
        help="A file with /trajectory: from 'rtcli trajectory skew-sine' or 'rtcli teach'.",
        show_default=False,
    ),
    output: Path = OutputOption,
    profile: Path | None = ProfileOption,
    model_error: float = typer.Option(
        0.0,
        "--model-error",
        metavar="F",
        parser=number,
        help="The control model's parameters times (1 + F), -0.9 to 1; -0.3 is 30 % low, "
        "the paper's robustness test. Default: 0.",
    ),
    model_load: float = typer.Option(
        0.0,
        "--model-load",
        metavar="KG",
        parser=number,
        help="The payload the control model assumes, kg. Default: 0.",
    ),
    force: bool = ForceOption,
    allow_long: bool = AllowLongOption,
) -> None:
    """Compute a path's motor voltages by computed torque.

    The feedforward of the 3-DOF control model along the path (eqs. 2-5, 10-13), turned
    into motor voltages by the motor equation, with the initial control parameters: the
    voltages file that 'rtcli replay' takes.

    \b
    Example:
      rtcli feedforward path.mcap -o voltages.mcap --model-error -0.3
    """
    with user_errors():
        from rtcli.cli.pipeline import source_from_trajectory_file, write_voltages_file
        from rtcli.io.atomic import check_target
        from rtcli.io.mcap_file import read_mcap
        from rtcli.io.robot_files import Provenance

        check_target(output, force)  # before the work, not after it
        source = source_from_trajectory_file(
            read_mcap(trajectory), profile, model_error, model_load, allow_long
        )
        provenance = Provenance("voltages", command_of(ctx), options_of(ctx), None, source.profile)
        write_voltages_file(output, force, source, provenance)
        u = source.stored.u_stored
        typer.echo(
            f"{output}: {u.shape[0]} samples; peak voltage "
            f"rotation motor {abs(u[:, 0]).max():.1f} V, "
            f"arm motor {abs(u[:, 1]).max():.1f} V"
        )
