"""`rtcli trajectory skew-sine`: a nominal path from a spec file; `rtcli trajectory list`:
the shipped specs and operator scripts."""

from __future__ import annotations

from pathlib import Path

import typer

from rtcli.cli.command_line import RtcliCommand, RtcliGroup
from rtcli.cli.common import (
    AllowLongOption,
    ForceOption,
    OutputOption,
    ProfileOption,
    command_of,
    options_of,
)
from rtcli.cli.errors import user_errors

app = typer.Typer(
    cls=RtcliGroup,
    help="Nominal paths: skew sines from a spec, and the shipped specs.",
    no_args_is_help=True,
)

SPEC_FORMAT = """\
\b
Spec format (YAML; times in s, turntable in rad, arm in m):
  description: TEXT              one line, shown in reports and plots
  start: {turntable: RAD, arm: M}
  segments:                      one wave: motions in order, e.g. out and back
    - duration: S
      turntable: {stroke: RAD}   signed; optional "duration: S" of its own
      arm: {stroke: M}           an axis left out rests in this segment
      dwell: S                   rest after this segment (default: dwell)
  waves: N                       the segments repeated N times (default 1)
  dwell: S                       rest between segments (default 0)
  rest_before: S                 at rest before the first segment (default 0)
  rest_after: S                  at rest after the last segment (default 0)
  sample_time: S                 default: the profile's (7 ms)

Each motion is a skew sine s = h (tau - sin(2 pi tau) / (2 pi)), tau = t / T: peak speed
2h/T, peak acceleration 2 pi h / T^2. A path beyond the profile's limits (speed,
acceleration, stroke, angle range) is refused with the remedy. Durations that are
multiples of the sample time put segment boundaries on samples."""


@app.command("skew-sine", cls=RtcliCommand, epilog=SPEC_FORMAT)
def skew_sine(
    ctx: typer.Context,
    spec: Path = typer.Argument(
        ...,
        metavar="SPEC.yaml",
        help="Trajectory spec: a file, or a shipped one by its name (four-waves.yaml, "
        "skew-sine.yaml; see 'rtcli trajectory list').",
        show_default=False,
    ),
    output: Path = OutputOption,
    profile: Path | None = ProfileOption,
    force: bool = ForceOption,
    allow_long: bool = AllowLongOption,
) -> None:
    """Sample a skew-sine path from a spec and write it as MCAP.

    The path is sampled at the profile's sample time; the file holds /trajectory (the
    whole path in one message) and /desired/joint_states, and 'rtcli feedforward' takes it.

    \b
    Example:
      rtcli trajectory skew-sine four-waves.yaml -o path.mcap
    """
    with user_errors():
        from rtcli.api.inputs import skew_sine as sample_spec
        from rtcli.api.outputs import check_target

        check_target(output, force)  # before the work, not after it
        path = sample_spec(spec, profile=profile, allow_long=allow_long)
        path.to_mcap(output, force=force, command=command_of(ctx), options=options_of(ctx))
        trajectory = path.trajectory
        typer.echo(
            f"{output}: {trajectory.samples} samples, {trajectory.duration:.3f} s, "
            f"{len(trajectory.waves)} wave(s)"
        )
        for warning in path.warnings:
            typer.echo(f"Warning: {warning}", err=True)


@app.command("list", cls=RtcliCommand)
def list_shipped() -> None:
    """List the shipped trajectory specs, operator scripts and sweeps.

    Each can be given by its name from any folder; a file of the same name in the current
    folder comes first. To make your own, copy one from the folder shown and edit it.

    \b
    Example:
      rtcli trajectory list
    """
    from rtcli.api.inputs import SHIPPED_KINDS, TAKEN_BY, shipped_documents

    documents = shipped_documents()
    width = max(len(d.name) for d in documents)
    for kind in SHIPPED_KINDS:
        listed = [d for d in documents if d.kind == kind]
        if not listed:
            continue
        typer.echo(f"{kind}s ({TAKEN_BY[kind]}), in {listed[0].path.parent}:")
        for d in listed:
            typer.echo(f"  {d.name:<{width}}  {d.description}")
