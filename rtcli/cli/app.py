"""The `rtcli` command line: one typer app, one thin module per command.

Heavy modules (scipy, mcap, matplotlib) are imported inside the commands that use them,
so that `rtcli --help` starts fast. How errors become exit codes and how help reads:
`rtcli.cli.command_line`.
"""

from __future__ import annotations

import sys

import typer

from rtcli import __version__
from rtcli.cli import (
    compare_cmd,
    feedforward_cmd,
    inspect_cmd,
    learn_cmd,
    model_cmd,
    plot_cmd,
    profile_cmd,
    replay_cmd,
    report_cmd,
    study_cmd,
    sweep_cmd,
    teach_cmd,
    trajectory_cmd,
)
from rtcli.cli.command_line import CONTEXT_SETTINGS, RtcliCommand, RtcliGroup
from rtcli.cli.errors import Interrupted, install_signal_handlers, report_interrupt

app = typer.Typer(
    name="rtcli",
    cls=RtcliGroup,
    help=(
        "Teach, replay and adaptively control a rotation-translation robot, in simulation.\n\n"
        "Every file rtcli writes is ROS 2 MCAP. Start with 'rtcli replay -o run.mcap' (the "
        "paper's four-wave path on the paper's robot), then 'rtcli report run.mcap'."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings=CONTEXT_SETTINGS,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"rtcli {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """rtcli: teach, replay, adapt, report."""


app.add_typer(profile_cmd.app, name="profile")
app.add_typer(model_cmd.app, name="model")
app.add_typer(trajectory_cmd.app, name="trajectory")
app.command("inspect", cls=RtcliCommand, short_help="Show what an MCAP file holds.")(
    inspect_cmd.inspect
)
app.command("feedforward", cls=RtcliCommand)(feedforward_cmd.feedforward)
app.command("teach", cls=RtcliCommand)(teach_cmd.teach)
app.command("replay", cls=RtcliCommand)(replay_cmd.replay)
app.command("learn", cls=RtcliCommand)(learn_cmd.learn)
app.command("sweep", cls=RtcliCommand, epilog=sweep_cmd.SPEC_FORMAT)(sweep_cmd.sweep)
app.command("report", cls=RtcliCommand)(report_cmd.report)
app.add_typer(compare_cmd.app, name="compare")
app.add_typer(study_cmd.app, name="study")
app.command("plot", cls=RtcliCommand)(plot_cmd.plot)


def main() -> None:
    """Console-script entry point (exits with the command's code; a handled signal with
    128 + its number)."""
    install_signal_handlers()
    try:
        app(prog_name="rtcli")
    except Interrupted as interrupt:  # outside a command's own handling (e.g. while parsing)
        sys.exit(report_interrupt(interrupt))
