"""`rtcli feedforward`: stored motor voltages from a path, by computed torque."""

from __future__ import annotations

from pathlib import Path

import typer

from rtcli.cli.command_line import model_error as model_error_parser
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
        help="A file with /trajectory (from 'rtcli trajectory skew-sine' or 'rtcli teach'), "
        "or a trajectory spec (.yaml; a shipped one by its name, e.g. four-waves.yaml).",
        show_default=False,
    ),
    output: Path = OutputOption,
    profile: Path | None = ProfileOption,
    model_error: str = typer.Option(
        "0",
        "--model-error",
        metavar="F",
        parser=model_error_parser,
        help="The control model's parameters times (1 + F), -0.9 to 1; -0.3 is 30 % low, "
        "the paper's robustness test. Groups on their own: GROUP=F (inertia, stiffness, "
        "damping, friction, back_emf), e.g. -0.3,back_emf=0. Default: 0.",
        show_default=False,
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
        from rtcli.api.outputs import check_target
        from rtcli.api.replaying import feedforward as compute

        check_target(output, force)  # before the work, not after it
        voltages = compute(
            trajectory, model_error=model_error, model_load=model_load, profile=profile,
            allow_long=allow_long,
        )  # fmt: skip
        voltages.to_mcap(output, force=force, command=command_of(ctx), options=options_of(ctx))
        u = voltages.voltage
        typer.echo(
            f"{output}: {u.shape[0]} samples; peak voltage "
            f"rotation motor {abs(u[:, 0]).max():.1f} V, "
            f"arm motor {abs(u[:, 1]).max():.1f} V"
        )
