"""`rtcli trajectory skew-sine`: a nominal path from a spec file."""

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

app = typer.Typer(help="Nominal trajectories.", no_args_is_help=True)


@app.command("skew-sine")
def skew_sine(
    ctx: typer.Context,
    spec: Path = typer.Argument(
        ..., help="Trajectory spec YAML (see trajectories/).", show_default=False
    ),
    output: Path = OutputOption,
    profile: Path | None = ProfileOption,
    force: bool = ForceOption,
    allow_long: bool = AllowLongOption,
) -> None:
    """Sample a skew-sine path at the profile's sample time and write it as MCAP.

    Example: rtcli trajectory skew-sine trajectories/four-waves.yaml -o path.mcap
    """
    with user_errors():
        from rtcli.core.limits import max_samples
        from rtcli.core.skew_sine import sample
        from rtcli.io.atomic import check_target
        from rtcli.io.mcap_file import McapOutput
        from rtcli.io.profile_yaml import load_profile
        from rtcli.io.robot_files import (
            SPEC_ATTACHMENT,
            Provenance,
            write_provenance,
            write_trajectory,
        )
        from rtcli.io.trajectory_spec import load_skew_sine

        check_target(output, force)  # before the work, not after it
        loaded_profile = load_profile(profile)
        loaded = load_skew_sine(spec, loaded_profile.profile, max_samples(allow_long))
        trajectory = sample(loaded.path)
        provenance = Provenance(
            "trajectory", command_of(ctx), options_of(ctx), None, loaded_profile
        )
        with McapOutput(output, force=force) as out:
            write_provenance(out, provenance)
            out.add_attachment(SPEC_ATTACHMENT, "application/yaml", loaded.text.encode())
            write_trajectory(out, trajectory)
        typer.echo(
            f"{output}: {trajectory.samples} samples, {trajectory.duration:.3f} s, "
            f"{len(trajectory.waves)} wave(s)"
        )
