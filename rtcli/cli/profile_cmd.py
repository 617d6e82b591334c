"""`rtcli profile check` and `rtcli profile show`."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from rtcli.cli.errors import print_error, user_errors
from rtcli.core.errors import RtcliError

app = typer.Typer(
    help="Validate robot profiles and show their derived figures.", no_args_is_help=True
)


@app.command("check")
def check(
    profiles: list[Path] = typer.Argument(..., help="Profile YAML files.", show_default=False),
) -> None:
    """Validate profiles and list every problem found (exit 0 all valid, 1 otherwise).

    Example: rtcli profile check profiles/rt-robot.yaml
    """
    from rtcli.io.profile_yaml import load_profile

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


@app.command("show")
def show(
    profile: Path | None = typer.Argument(None, help="Profile YAML (default: the paper's robot)."),
    as_json: bool = typer.Option(False, "--json", help="A JSON document instead of a table."),
) -> None:
    """Parameters and derived figures: J2(x) over stroke and load, ratios, eigenfrequencies.

    Example: rtcli profile show --json
    """
    with user_errors():
        from rtcli.cli.render import print_profile
        from rtcli.core.derived import derived_figures
        from rtcli.io.profile_yaml import load_profile

        loaded = load_profile(profile)
        figures = derived_figures(loaded.profile)
        if as_json:
            typer.echo(
                json.dumps({"source": loaded.source, "digest": loaded.digest, **figures}, indent=2)
            )
        else:
            print_profile(loaded, figures)
