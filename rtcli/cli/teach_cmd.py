"""`rtcli teach`: a simulated hand-guided teach session → a trajectory file."""

from __future__ import annotations

from pathlib import Path

import typer

from rtcli.cli.common import (
    AllowLongOption,
    ForceOption,
    OutputOption,
    ProfileOption,
    command_of,
    options_of,
    seed_option,
)
from rtcli.cli.errors import user_errors


def teach(
    ctx: typer.Context,
    script: Path = typer.Argument(
        ...,
        metavar="OPERATOR.yaml",
        help="Operator script: a file, or a shipped one by its name "
        "(operator-four-points.yaml; see 'rtcli trajectory list').",
        show_default=False,
    ),
    output: Path = OutputOption,
    profile: Path | None = ProfileOption,
    seed: int = seed_option("the sensor's and the tachogenerators' noise"),
    allow_missed_points: bool = typer.Option(
        False,
        "--allow-missed-points",
        help="Write the taught path even if it misses a point beyond the script's tolerance "
        "(otherwise that is an error, exit 1, and nothing is written).",
    ),
    force: bool = ForceOption,
    allow_long: bool = AllowLongOption,
) -> None:
    """Teach a path by leading the arm through the script's points.

    A simulated operator leads the arm by its 3-D force sensor (hand, sensor, admittance,
    position loops, robot); the recorded motion, smoothed, is the nominal path. Writes
    /force_sensor/bridges, /force_sensor/wrench, /measured/joint_states,
    /commanded/joint_states and the path (/trajectory, /desired/joint_states), which
    'rtcli feedforward' and 'rtcli replay' take like any trajectory file.

    \b
    Example:
      rtcli teach operator-four-points.yaml -o teach.mcap --seed 1
    """
    with user_errors():
        from rtcli.api.outputs import check_target
        from rtcli.api.teaching import (
            MissedPointsError,
            clamp_text,
            passage_text,
        )
        from rtcli.api.teaching import teach as run_teach

        check_target(output, force)  # before the session, not after it
        try:
            session = run_teach(
                script, seed=seed, profile=profile, allow_missed_points=allow_missed_points,
                allow_long=allow_long,
            )  # fmt: skip
        except MissedPointsError as error:
            words = (error.words,) if isinstance(error.words, str) else tuple(error.words)
            raise MissedPointsError((*words, f"; {output} is not written"), error.hint_words
                                    ) from None  # fmt: skip
        session.to_mcap(output, force=force, command=command_of(ctx), options=options_of(ctx))
        record, trajectory = session.record, session.path.trajectory
        points = session.passage.shape[0]
        typer.echo(
            f"{output}: {record.t.shape[0]} samples recorded ({record.t[-1]:.3f} s), taught path "
            f"{trajectory.samples} samples ({trajectory.duration:.3f} s), "
            f"{trajectory.segments.shape[0]} segment(s)"
        )
        if session.missed:
            typer.echo(
                f"misses point(s) {', '.join(map(str, session.missed))} of {points} (worst "
                f"passage {passage_text(session)}); written as --allow-missed-points asks"
            )
        elif points:
            typer.echo(f"passes the {points} points (worst passage {passage_text(session)})")
        if record.clamped.any():
            typer.echo(f"Warning: {clamp_text(session)}", err=True)
