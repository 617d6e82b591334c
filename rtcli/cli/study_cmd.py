"""`rtcli study paper -o DIR`: the paper's §4 claims measured, its figures, its runs."""

from __future__ import annotations

from pathlib import Path

import typer

from rtcli.cli.command_line import RtcliCommand, RtcliGroup
from rtcli.cli.common import ForceOption, ProfileOption, QuietOption
from rtcli.cli.errors import user_errors
from rtcli.core.errors import ThresholdError

app = typer.Typer(cls=RtcliGroup, help="Reproduce a study of the paper.", no_args_is_help=True)


@app.command("paper", cls=RtcliCommand)
def paper(
    output: Path = typer.Option(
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
    force: bool = ForceOption,
    quiet: bool = QuietOption,
) -> None:
    """Measure the paper's §4 claims; write its figures and runs.

    Every claim of §4 on both of the paper's paths, first run and settled, against the
    profile's fixed-gain PD, beside the paper's words (claims.md, claims.json); Figs. 6-11
    drawn from the runs (fig6.png ... fig11.png, runs/*.mcap). About five seconds.

    \b
    Example:
      rtcli study paper -o study --check
    """
    with user_errors():
        from rtcli.api.study import check_study_targets, study_paper, write_study

        check_study_targets(output, force=force)  # before the work, not after it

        def say(what: str) -> None:
            if not quiet:
                typer.echo(f"measuring {what}", err=True)

        study = study_paper(profile=profile, progress=say)
        write_study(study, output, force=force)
        for claim in study.claims:
            mark = "holds" if claim.holds else "DOES NOT HOLD"
            typer.echo(f"claim {claim.number} ({mark}): {claim.title}\n    {claim.measured}")
        held = sum(c.holds for c in study.claims)
        typer.echo(
            f"{output}: {held} of {len(study.claims)} claims hold; claims.md, claims.json, "
            f"{len(study.figures)} figures, {len(study.runs)} runs"
        )
        failing = [c.key for c in study.claims if not c.holds]
        if check and failing:
            raise ThresholdError(
                f"{len(failing)} of {len(study.claims)} claims do not hold: {', '.join(failing)}",
                hint=f"{output / 'claims.md'} has the figures",
            )
