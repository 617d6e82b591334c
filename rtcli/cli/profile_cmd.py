"""`rtcli profile check` and `rtcli profile show`."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from rtcli.cli.command_line import RtcliCommand, RtcliGroup
from rtcli.cli.errors import print_error, user_errors

app = typer.Typer(
    cls=RtcliGroup,
    help="Validate robot profiles and show their derived figures.",
    no_args_is_help=True,
)


@app.command("check", cls=RtcliCommand)
def check(
    profiles: list[Path] = typer.Argument(
        ...,
        metavar="PROFILE.yaml...",
        help="Profile files, or shipped ones by their names (rt-robot.yaml).",
        show_default=False,
    ),
) -> None:
    """Validate robot profiles and list every problem found.

    Each problem is one line naming the file and the key path: unknown, missing and
    mistyped keys, non-finite and non-physical values. Exit 0 when every profile is valid,
    1 otherwise.

    \b
    Example:
      rtcli profile check rt-robot.yaml
    """
    from rtcli.api.inputs import load_profile
    from rtcli.core.errors import RtcliError

    failed = 0
    for path in profiles:
        try:
            load_profile(path)
        except RtcliError as error:
            print_error(error)
            failed += 1
        else:
            typer.echo(f"{path}: ok")
    if failed:
        raise typer.Exit(1)


@app.command("show", cls=RtcliCommand)
def show(
    profile: Path | None = typer.Argument(
        None,
        metavar="PROFILE.yaml",
        help="A profile file, or a shipped one by its name. Default: the paper's robot.",
        show_default=False,
    ),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document instead."),
) -> None:
    """Show a profile's derived figures and every parameter with its unit.

    The derived figures first: transmissions, the turntable inertia J2(x) over stroke
    and load, the extended model's lowest eigenfrequencies, the control model's
    parameters; then the parameters, one per line.

    \b
    Examples:
      rtcli profile show
      rtcli profile show --json
    """
    with user_errors():
        from rtcli.api.inputs import load_profile
        from rtcli.api.models import profile_figures
        from rtcli.cli.render import print_profile

        loaded = load_profile(profile)
        figures = profile_figures(loaded)
        if as_json:
            typer.echo(json.dumps(figures, indent=2))
        else:
            print_profile(loaded, figures)
