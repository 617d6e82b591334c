"""`rtcli replay`: the 7 ms controller replays stored voltages on the simulated robot."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from rtcli.cli.command_line import choice, integer, number
from rtcli.cli.common import (
    ForceOption,
    ProfileOption,
    QuietOption,
    check_seed,
    command_of,
    options_of,
    progress_bar,
    seed_option,
)
from rtcli.cli.errors import user_errors
from rtcli.core.errors import DivergedError

if TYPE_CHECKING:
    from rtcli.core.closed_loop import RunResult
    from rtcli.core.profile import Controller
    from rtcli.core.replay import ReplaySettings


class PlantName(StrEnum):
    """The robot the controller runs against."""

    simulation = "simulation"
    extended = "extended"


def replay(
    ctx: typer.Context,
    source: Path | None = typer.Argument(
        None,
        metavar="INPUT",
        help="A voltages or run file, a trajectory or teach file, or a trajectory spec "
        "(.yaml; a shipped one by its name, e.g. four-waves.yaml). Default: the paper's "
        "four-wave path.",
        show_default=False,
    ),
    output: Path = typer.Option(
        Path("run.mcap"),
        "--output",
        "-o",
        metavar="OUT.mcap",
        help="The run file to write. Default: run.mcap.",
    ),
    adaptive: bool = typer.Option(
        False, "--adaptive", help="Adapt the 17 control parameters on-line (MRAC)."
    ),
    load: float = typer.Option(
        0.0,
        "--load",
        metavar="KG",
        parser=number,
        help="Real payload at the arm's tip, kg. Default: 0.",
    ),
    plant: PlantName = typer.Option(
        PlantName.simulation,
        "--plant",
        metavar="PLANT",
        parser=choice(PlantName),
        help="The robot to run on: simulation (the 5-DOF model, the default) or extended "
        "(the 11-DOF model).",
    ),
    no_feedforward: bool = typer.Option(
        False, "--no-feedforward", help="PD control only, without the stored voltages."
    ),
    update_every: int | None = typer.Option(
        None,
        "--update-every",
        metavar="N",
        parser=integer,
        help="Update the parameters every N samples (>= 1). Default: the profile's.",
        show_default=False,
    ),
    adaptation_scale: float | None = typer.Option(
        None,
        "--adaptation-scale",
        metavar="S",
        parser=number,
        help="Multiply every adaptation gain by S (> 0). Default: the profile's.",
        show_default=False,
    ),
    model_error: float | None = typer.Option(
        None,
        "--model-error",
        metavar="F",
        parser=number,
        help="With a path as INPUT: the control model's parameters times (1 + F). Default: 0.",
        show_default=False,
    ),
    model_load: float | None = typer.Option(
        None,
        "--model-load",
        metavar="KG",
        parser=number,
        help="With a path as INPUT: the payload the control model assumes, kg. Default: 0.",
        show_default=False,
    ),
    seed: int = seed_option("the tachogenerators' noise"),
    profile: Path | None = ProfileOption,
    force: bool = ForceOption,
    quiet: bool = QuietOption,
) -> None:
    """Replay a path on the simulated robot with the 7 ms PD loop.

    The loop adds the PD part (eq. 8) to the stored voltages; with --adaptive the control
    parameters adapt on-line and the run file holds the updated voltages, so that
    replaying it continues where the adaptation left off. Prints the RMS error per axis.

    \b
    Examples:
      rtcli replay -o run.mcap
      rtcli replay voltages.mcap -o run.mcap --adaptive --load 50
      rtcli replay run.mcap -o run-2.mcap --adaptive --load 50
    """
    with user_errors():
        from rtcli.cli.pipeline import resolve_replay_input, schedule_of, write_run_file
        from rtcli.core.replay import ReplaySettings, check_settings
        from rtcli.core.replay import replay as run_replay
        from rtcli.core.statistics import rms
        from rtcli.io.atomic import check_target
        from rtcli.io.robot_files import Provenance

        check_seed(seed)
        src = resolve_replay_input(source, profile, model_error, model_load)
        for warning in src.warnings:
            typer.echo(f"Warning: {warning}", err=True)
        settings = ReplaySettings(
            load=load,
            plant=plant.value,
            feedforward=not no_feedforward,
            adaptive=adaptive,
            update_every=update_every,
            adaptation_scale=adaptation_scale,
            seed=seed,
        )
        check_settings(src.profile.profile, settings)
        check_target(output, force)  # before the simulation, not after it
        with progress_bar("replay", quiet) as progress:
            result = run_replay(src.profile.profile, schedule_of(src.stored), settings, progress)
        generation = int(src.carried.get("lineage", {}).get("generation", "0")) + 1
        record = run_record(settings, result, generation, src.profile.profile.controller)
        provenance = Provenance("run", command_of(ctx), options_of(ctx), seed, src.profile)
        write_run_file(output, force, src, result, provenance, record)
        if result.divergence is not None:
            d = result.divergence
            raise DivergedError(
                f"the run diverged at t = {d.time:.3f} s on the {d.axis}: {d.reason}; "
                f"the {result.samples} samples before are kept in {output} (marked diverged)",
                hint="lower the PD gains or the adaptation gains, or check the model error",
            )
        e = rms(result.e)
        typer.echo(
            f"{output}: {result.samples} samples, RMS error turntable {e[1]:.3g} rad, "
            f"arm {e[2]:.3g} m, rotation motor {e[0]:.3g} rad"
        )


def run_record(
    settings: ReplaySettings, result: RunResult, generation: int, controller: Controller
) -> dict[str, str]:
    """The ``run`` metadata record."""
    adaptation = controller.adaptation
    d = result.divergence
    return {
        "load": repr(settings.load),
        "plant": settings.plant,
        "feedforward": str(settings.feedforward).lower(),
        "adaptive": str(settings.adaptive).lower(),
        "update_every": str(settings.update_every or adaptation.update_every),
        "adaptation_scale": repr(settings.adaptation_scale or adaptation.scale),
        "seed": str(settings.seed),
        "generation": str(generation),
        "samples": str(result.samples),
        "diverged": "true" if d is not None else "false",
        "diverged_time": "" if d is None else repr(d.time),
        "diverged_axis": "" if d is None else d.axis,
        "diverged_reason": "" if d is None else d.reason,
    }
