"""`rtcli teach`: a simulated hand-guided teach session → a trajectory file."""

from __future__ import annotations

from pathlib import Path

import typer

from rtcli.cli.common import (
    AllowLongOption,
    ForceOption,
    OutputOption,
    ProfileOption,
    check_seed,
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
        import numpy as np

        from rtcli.core.errors import InvalidInputError
        from rtcli.core.hand_guiding import teach as run_teach
        from rtcli.core.limits import max_samples
        from rtcli.core.skew_sine import path_limits
        from rtcli.core.teach_path import check_limits, nominal_path, passage_errors
        from rtcli.io.atomic import check_target
        from rtcli.io.mcap_file import McapOutput
        from rtcli.io.operator_script import load_script, write_teach
        from rtcli.io.profile_yaml import load_profile
        from rtcli.io.robot_files import Provenance

        check_seed(seed)
        loaded_profile = load_profile(profile)
        p = loaded_profile.profile
        sensor = p.force_sensor
        limits = path_limits(p)
        loaded = load_script(script, limits, sensor)
        check_target(output, force)  # before the session, not after it
        rng = np.random.default_rng(seed)
        record = run_teach(p, loaded.script, sensor, rng, max_samples(allow_long))
        ts = p.controller.sample_time
        start = int(np.searchsorted(record.t, record.touch - 1e-9))
        trajectory = nominal_path(record.t, record.q_measured[:, 1:], start, record.motion_end, ts)
        check_limits(trajectory, limits)
        tol = np.array([loaded.script.tolerance.turntable, loaded.script.tolerance.arm])
        passed = passage_errors(trajectory, record.points, tol)
        missed = [i + 1 for i, e in enumerate(passed) if np.any(e > tol)]
        worst = passed.max(axis=0) if passed.shape[0] else np.zeros(2)
        passage = f"{worst[0]:.2g} rad, {worst[1]:.2g} m; tolerance {tol[0]:g} rad, {tol[1]:g} m"
        clamps = record.clamped.sum(axis=0)
        clamped = (
            f"the guided motion was clamped at the design limits for {clamps[0]} (turntable) "
            f"and {clamps[1]} (arm) samples"
        )
        if missed and not allow_missed_points:
            raise InvalidInputError(
                f"the taught path misses point(s) {', '.join(map(str, missed))} of "
                f"{passed.shape[0]} (worst passage {passage}); {output} is not written",
                hint=(f"{clamped}; " if clamps.any() else "")
                + "a lower hand.speed, more dwell or a firmer grip (hand.stiffness) help; "
                "--allow-missed-points writes the path anyway",
            )
        provenance = Provenance("teach", command_of(ctx), options_of(ctx), seed, loaded_profile)
        with McapOutput(output, force=force) as out:
            write_teach(out, provenance, loaded.text, record, trajectory, passed, tol)
        typer.echo(
            f"{output}: {record.t.shape[0]} samples recorded ({record.t[-1]:.3f} s), taught path "
            f"{trajectory.samples} samples ({trajectory.duration:.3f} s), "
            f"{trajectory.segments.shape[0]} segment(s)"
        )
        if missed:
            typer.echo(
                f"misses point(s) {', '.join(map(str, missed))} of {passed.shape[0]} (worst "
                f"passage {passage}); written as --allow-missed-points asks"
            )
        elif passed.shape[0]:
            typer.echo(f"passes the {passed.shape[0]} points (worst passage {passage})")
        if clamps.any():
            typer.echo(f"Warning: {clamped}", err=True)
