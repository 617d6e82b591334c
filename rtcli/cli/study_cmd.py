"""`rtcli study paper -o DIR`: the paper's §4 claims measured, its figures, its runs."""

from __future__ import annotations

from pathlib import Path

import typer

from rtcli.cli.command_line import RtcliCommand, RtcliGroup
from rtcli.cli.common import ProfileOption, QuietOption
from rtcli.cli.errors import user_errors
from rtcli.core.errors import ThresholdError

app = typer.Typer(cls=RtcliGroup, help="Reproduce a study of the paper.", no_args_is_help=True)


@app.command("paper", cls=RtcliCommand)
def paper(
    output: str = typer.Option(
        ...,
        "--output",
        "-o",
        metavar="DIR",
        help="The folder to write into (made if missing; required).",
        show_default=False,
    ),
    check: bool = typer.Option(
        False, "--check", help="Exit 4 if a claim does not hold (after writing everything)."
    ),
    profile: Path | None = ProfileOption,
    force: bool = typer.Option(
        False,
        "--force",
        "-f",
        help="Overwrite the study's files in the output folder if they exist.",
    ),
    quiet: bool = QuietOption,
) -> None:
    """Measure the paper's §4 claims; write its figures and runs.

    Every claim of §4 on both of the paper's paths, first run and settled, against the
    profile's fixed-gain PD, beside the paper's words (claims.md, claims.json); Figs. 6-11
    drawn from the runs (fig6.png ... fig11.png, runs/*.mcap) and the adaptation's
    parameters (parameters.png). The paths are the shipped specs, whatever the current
    folder holds; the folder is checked before any run. About five seconds.

    \b
    Example:
      rtcli study paper -o study --check
    """
    with user_errors():
        from rtcli.api.study_outputs import check_study_targets, study_folder

        folder = study_folder(output)
        check_study_targets(folder, force=force)  # before the work (and numpy), not after it
        from rtcli.api.study import study_paper, write_study

        def say(what: str) -> None:
            if not quiet:
                typer.echo(f"measuring {what}", err=True)

        study = study_paper(profile=profile, progress=say)
        write_study(study, folder, force=force)
        for claim in study.claims:
            mark = "holds" if claim.holds else "DOES NOT HOLD"
            typer.echo(f"claim {claim.number} ({mark}): {claim.title}\n    {claim.measured}")
        held = sum(c.holds for c in study.claims)
        typer.echo(
            f"{folder}: {held} of {len(study.claims)} claims hold; claims.md, claims.json, "
            f"{len(study.figures)} figures, {len(study.runs)} runs"
        )
        failing = [c.key for c in study.claims if not c.holds]
        if check and failing:
            raise ThresholdError(
                f"{len(failing)} of {len(study.claims)} claims do not hold: {', '.join(failing)}",
                hint=f"{folder / 'claims.md'} has the figures",
            )
