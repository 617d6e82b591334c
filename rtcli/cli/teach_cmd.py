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
)
from rtcli.cli.errors import user_errors


def teach(
    ctx: typer.Context,
    script: Path = typer.Argument(
        ..., help="Operator script YAML (see trajectories/operator-*.yaml).", show_default=False
    ),
    output: Path = OutputOption,
    profile: Path | None = ProfileOption,
    seed: int = typer.Option(
        0, "--seed", min=0, help="Seed of the sensor's and the tacho's noise (>= 0)."
    ),
    force: bool = ForceOption,
    allow_long: bool = AllowLongOption,
) -> None:
    """Lead the arm by its force sensor through the script's points; record and smooth.

    Writes /force_sensor/bridges, /force_sensor/wrench, /measured/joint_states,
    /commanded/joint_states and the nominal path (/trajectory, /desired/joint_states),
    which `rtcli feedforward` takes like any trajectory file.

    Example: rtcli teach trajectories/operator-four-points.yaml -o teach.mcap --seed 1
    """
    with user_errors():
        import numpy as np

        from rtcli.core.force_sensor import force_sensor_of
        from rtcli.core.hand_guiding import teach as run_teach
        from rtcli.core.limits import max_samples
        from rtcli.core.skew_sine import path_limits
        from rtcli.core.teach_path import check_limits, nominal_path, passage_errors
        from rtcli.io.atomic import check_target
        from rtcli.io.mcap_file import McapOutput
        from rtcli.io.operator_script import load_script, write_teach
        from rtcli.io.profile_yaml import load_profile
        from rtcli.io.robot_files import Provenance

        loaded_profile = load_profile(profile)
        p = loaded_profile.profile
        sensor = force_sensor_of(p)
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
        provenance = Provenance("teach", command_of(ctx), options_of(ctx), seed, loaded_profile)
        with McapOutput(output, force=force) as out:
            write_teach(out, provenance, loaded.text, record, trajectory, passed, tol)
        clamps = record.clamped.sum(axis=0)
        typer.echo(
            f"{output}: {record.t.shape[0]} samples recorded ({record.t[-1]:.3f} s), taught path "
            f"{trajectory.samples} samples ({trajectory.duration:.3f} s), "
            f"{trajectory.segments.shape[0]} segment(s)"
        )
        if passed.shape[0]:
            worst = passed.max(axis=0)
            typer.echo(
                f"passes the {passed.shape[0]} points within {worst[0]:.2g} rad, "
                f"{worst[1]:.2g} m (tolerance {tol[0]:g} rad, {tol[1]:g} m)"
            )
            missed = [i + 1 for i, e in enumerate(passed) if np.any(e > tol)]
            if missed:
                typer.echo(
                    f"Warning: the taught path misses point(s) {missed} beyond the tolerance; "
                    "give the hand more dwell or a firmer grip (hand.stiffness)",
                    err=True,
                )
        if clamps.any():
            typer.echo(
                f"Warning: the guided motion was clamped at the design limits for "
                f"{clamps[0]} (turntable) and {clamps[1]} (arm) samples",
                err=True,
            )
