"""`rtcli replay`: the 7 ms controller replays stored voltages on the simulated robot."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from rtcli.cli.common import (
    AllowLongOption,
    ForceOption,
    ProfileOption,
    QuietOption,
    command_of,
    options_of,
    progress_bar,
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
        help="Voltages or run file, trajectory file, or trajectory spec (.yaml). "
        "Default: the paper's four-wave path.",
        show_default=False,
    ),
    output: Path = typer.Option(Path("run.mcap"), "--output", "-o", help="The run file to write."),
    adaptive: bool = typer.Option(
        False, "--adaptive", help="Adapt the 17 control parameters (MRAC)."
    ),
    load: float = typer.Option(0.0, "--load", help="Real payload at the arm's tip, kg."),
    plant: PlantName = typer.Option(
        PlantName.simulation, "--plant", help="5-DOF simulation model or 11-DOF extended model."
    ),
    no_feedforward: bool = typer.Option(False, "--no-feedforward", help="PD control only."),
    update_every: int | None = typer.Option(
        None, "--update-every", min=1, help="Samples between parameter updates (profile's: 1)."
    ),
    adaptation_scale: float | None = typer.Option(
        None, "--adaptation-scale", help="All adaptation gains × S (> 0)."
    ),
    model_error: float | None = typer.Option(
        None, "--model-error", help="With a path input: control model × (1 + F)."
    ),
    model_load: float | None = typer.Option(
        None, "--model-load", help="With a path input: payload the model assumes, kg."
    ),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of the tacho noise (>= 0)."),
    profile: Path | None = ProfileOption,
    force: bool = ForceOption,
    quiet: bool = QuietOption,
    allow_long: bool = AllowLongOption,
) -> None:
    """Replay a path on the simulated robot with the PD loop (eq. 8), adaptive on request.

    Examples: rtcli replay -o run.mcap;  rtcli replay voltages.mcap -o run.mcap --adaptive --load 50
    """
    with user_errors():
        from rtcli.cli.pipeline import resolve_replay_input, schedule_of, write_run_file
        from rtcli.core.errors import InvalidInputError
        from rtcli.core.limits import MAX_UPDATE_EVERY
        from rtcli.core.replay import ReplaySettings, check_settings
        from rtcli.core.replay import replay as run_replay
        from rtcli.core.statistics import rms
        from rtcli.io.atomic import check_target
        from rtcli.io.robot_files import Provenance

        if update_every is not None and update_every > MAX_UPDATE_EVERY:
            raise InvalidInputError(
                f"--update-every {update_every:.3g}: expected at most MAX_UPDATE_EVERY = "
                f"{MAX_UPDATE_EVERY:,} (the samples of the longest path; an update that never "
                "comes within a run is no adaptation)"
            )
        check_target(output, force)  # before the inputs are read, not after the run
        src = resolve_replay_input(source, profile, model_error, model_load, allow_long)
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
