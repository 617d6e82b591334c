"""`rtcli profile check` and `rtcli profile show`."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from rtcli.cli.command_line import RtcliCommand, RtcliGroup
from rtcli.cli.errors import COMMAND_LINE, user_errors
from rtcli.core.errors import InvalidInputError, RtcliError

app = typer.Typer(
    cls=RtcliGroup,
    help="Validate robot profiles and show their derived figures.",
    no_args_is_help=True,
)


SHOWN_PROBLEMS = 25
"""Problems listed per profile; the rest are counted (a list of 10,000 wrong items is one
mistake repeated)."""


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

    Each problem is one line on stderr naming the file and the key path (unknown,
    missing and mistyped keys, non-finite and non-physical values), then one Error line
    counts the profiles that are not valid. Exit 0 when every profile is valid, 1
    otherwise.

    \b
    Example:
      rtcli profile check rt-robot.yaml
    """
    with user_errors():
        if len(profiles) == 1:
            _refuse_unreadable(profiles[0])
        problems = [_check_one(path) for path in profiles]
        invalid, found = sum(n > 0 for n in problems), sum(problems)
        listed = f"{found} problem{'s' if found > 1 else ''}"
        if len(profiles) == 1 and invalid:
            raise InvalidInputError(f"{profiles[0]}: not a valid profile ({listed})")
        if invalid:
            raise InvalidInputError(f"{invalid} of {len(profiles)} profiles are not valid "
                                    f"({listed})")  # fmt: skip


def _refuse_unreadable(path: Path) -> None:
    """Raise the error of one profile that is not a profile at all (no such file, another
    kind of YAML), with its hint; a profile with problems is listed by `_check_one`."""
    from rtcli.api.inputs import ProfileError, load_profile

    try:
        load_profile(path)
    except ProfileError:
        return


def _check_one(path: Path) -> int:
    """Load one profile: 'FILE: ok' on stdout, or each of its problems on stderr; how
    many it has."""
    from rtcli.api.inputs import ProfileError, load_profile

    try:
        load_profile(path)
    except ProfileError as error:
        shown = error.problems[:SHOWN_PROBLEMS]
        for key, problem in shown:
            typer.echo(f"{error.source}: {key or '<top>'}: {problem}", err=True)
        if len(error.problems) > len(shown):
            more = len(error.problems) - len(shown)
            typer.echo(f"{error.source}: ... and {more} more problems", err=True)
        return len(error.problems)
    except RtcliError as error:
        typer.echo(error.render(COMMAND_LINE)[0], err=True)
        return 1
    typer.echo(f"{path}: ok")
    return 0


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
