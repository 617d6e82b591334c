"""`rtcli replay`: the 7 ms controller replays stored voltages on the simulated robot."""

from __future__ import annotations

from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from rtcli.cli.command_line import choice, integer, number
from rtcli.cli.command_line import model_error as model_error_parser
from rtcli.cli.common import (
    AdaptationScaleOption,
    AllowLongOption,
    ForceOption,
    ProfileOption,
    QuietOption,
    UpdateEveryOption,
    command_of,
    options_of,
    progress_bar,
    seed_option,
)
from rtcli.cli.errors import Interrupted, report_interrupt, user_errors
from rtcli.core.errors import DivergedError

if TYPE_CHECKING:
    from rtcli.api.results import Run


class PlantName(StrEnum):
    """The robot the controller runs against."""

    simulation = "simulation"
    extended = "extended"


class ControllerName(StrEnum):
    """The controller that replays (rtcli.api.controllers)."""

    rtcli = "rtcli"
    jtc = "jtc"


class EffortName(StrEnum):
    """The unit of a joint_trajectory_controller's effort command."""

    voltage = "voltage"
    current = "current"
    torque = "torque"


class TurntableStateName(StrEnum):
    """The encoder the turntable joint's state carries under a JTC."""

    motor = "motor"
    table = "table"


class StructureName(StrEnum):
    """The adaptation structure (rtcli.core.control.seraji)."""

    payload = "payload"
    paper = "paper"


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
        False,
        "--adaptive",
        help="Adapt the control parameters (the model's and the PD gains, as --structure "
        "says) on-line (MRAC).",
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
    structure: StructureName | None = typer.Option(
        None,
        "--structure",
        metavar="NAME",
        parser=choice(StructureName),
        help="The adaptation structure: payload (regressors of the payload and the "
        "physical parameters) or paper (eqs. 13/15/24 as written). Default: the profile's.",
        show_default=False,
    ),
    generations: int = typer.Option(
        1,
        "--generations",
        metavar="N",
        parser=integer,
        help="Replay N times in succession, each from the last one's voltages and "
        "parameters; writes OUT-1.mcap … OUT-N.mcap and prints each one's RMS. Default: 1.",
    ),
    update_every: int | None = UpdateEveryOption,
    adaptation_scale: float | None = AdaptationScaleOption,
    computation_delay: float | None = typer.Option(
        None,
        "--computation-delay",
        metavar="S",
        parser=number,
        help="The board's computation delay, s, 0 to the sample time: the voltage computed "
        "from the readings at t_k acts from t_k + S. Default: the profile's (7 ms; 0 is "
        "the paper's simulation).",
        show_default=False,
    ),
    model_error: str | None = typer.Option(
        None,
        "--model-error",
        metavar="F",
        parser=model_error_parser,
        help="With a path as INPUT: the control model's parameters times (1 + F), or a "
        "group's on its own (GROUP=F, e.g. -0.3,back_emf=0). Default: 0.",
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
    controller: ControllerName = typer.Option(
        ControllerName.rtcli,
        "--controller",
        metavar="NAME",
        parser=choice(ControllerName),
        help="rtcli (the paper's board: PD on motor, table and arm plus the stored "
        "voltages; the default) or jtc (ros2_control's joint_trajectory_controller "
        "replaying the goal 'rtcli export' writes, each run's table learnt off-line from "
        "it, as 'rtcli learn' does from a recording).",
    ),
    update_rate: int | None = typer.Option(
        None,
        "--update-rate",
        metavar="HZ",
        parser=integer,
        help="With --controller jtc: the controller_manager's update rate, Hz. Default: "
        "143 (the board's 7 ms, rounded up to a whole Hz).",
        show_default=False,
    ),
    effort: EffortName | None = typer.Option(
        None,
        "--effort",
        metavar="UNIT",
        parser=choice(EffortName),
        help="With --controller jtc: the effort the hardware takes: voltage (the "
        "default), current (an ideal current amplifier) or torque (N m at the table, N on "
        "the carriage).",
        show_default=False,
    ),
    turntable_state: TurntableStateName | None = typer.Option(
        None,
        "--turntable-state",
        metavar="ENCODER",
        parser=choice(TurntableStateName),
        help="With --controller jtc: the encoder the turntable joint's state carries: motor "
        "(the rotation motor's, referred to the table; the default) or table.",
        show_default=False,
    ),
    seed: int = seed_option("the tachogenerators' noise"),
    profile: Path | None = ProfileOption,
    force: bool = ForceOption,
    quiet: bool = QuietOption,
    allow_long: bool = AllowLongOption,
) -> None:
    """Replay a path on the simulated robot with the 7 ms PD loop.

    The loop adds the PD part (eq. 8) to the stored voltages; with --adaptive the control
    parameters adapt on-line and the run file holds the updated voltages, so that
    replaying it continues where the adaptation left off. Prints the RMS error per axis.

    \b
    Examples:
      rtcli replay -o run.mcap
      rtcli replay voltages.mcap -o adaptive.mcap --adaptive --load 50
      rtcli replay run.mcap -o run-2.mcap --adaptive --load 50
      rtcli replay skew-sine.yaml -o gen.mcap --adaptive --load 50 --generations 5
      rtcli replay -o jtc.mcap --controller jtc --load 50 --generations 5
    """
    with user_errors():
        from rtcli.api.controllers import controller_of
        from rtcli.api.inputs import voltages_of
        from rtcli.api.outputs import check_target, forget_commits
        from rtcli.api.replaying import (
            check_generations,
            check_replay,
            series,
            settings_of,
            slow_loop_warning,
        )

        settings = settings_of(
            load=load, plant=plant.value, no_feedforward=no_feedforward, adaptive=adaptive,
            structure=None if structure is None else structure.value,
            update_every=update_every, adaptation_scale=adaptation_scale,
            computation_delay=computation_delay, seed=seed,
        )  # fmt: skip
        chosen = controller_of(
            controller.value, update_rate, None if effort is None else effort.value,
            None if turntable_state is None else turntable_state.value,
        )  # fmt: skip
        check_generations(generations)
        outputs = generation_outputs(output, generations)
        for out in outputs:
            check_target(out, force)  # before the inputs are read, not after the run
        voltages = voltages_of(
            source, profile=profile, model_error=model_error, model_load=model_load,
            allow_long=allow_long,
        )  # fmt: skip
        check_replay(voltages, settings, chosen)  # the load against the arm, before any bar
        for warning in (*voltages.path.warnings, slow_loop_warning()):
            if warning is not None:
                typer.echo(f"Warning: {warning}", err=True)
        current: dict[str, Callable[[int, int], None] | None] = {"progress": None}
        runs = series(voltages, settings, generations, lambda _k: current["progress"], chosen)
        for k, out in enumerate(outputs):
            label = "replay" if generations == 1 else f"replay {k + 1}/{generations}"
            try:
                with progress_bar(label, quiet) as progress:
                    current["progress"] = progress
                    run = next(runs)
                run.to_mcap(out, force=force, command=command_of(ctx), options=options_of(ctx))
            except Interrupted as interrupt:
                raise typer.Exit(report_interrupt(interrupt, outputs[:k])) from None
            forget_commits()  # OUT-k is complete: an interrupt may stop the next replay
            if run.divergence is not None:
                d = run.divergence
                raise DivergedError(
                    f"the run diverged at t = {d.time:.3f} s on the {d.axis}: {d.reason}; "
                    f"the {run.samples} samples before are kept in {out} (marked diverged)",
                    hint="lower the PD gains or the adaptation gains, or check the model error",
                )
            typer.echo(summary_line(out, run))
            for warning in run.warnings:
                typer.echo(f"Warning: {out}: {warning}", err=True)


def generation_outputs(output: Path, generations: int) -> list[Path]:
    """OUT for one replay; OUT-1 … OUT-N (before the suffix) for N successive ones."""
    if generations == 1:
        return [output]
    names = (f"{output.stem}-{k}{output.suffix}" for k in range(1, generations + 1))
    return [output.with_name(name) for name in names]


def summary_line(output: Path, run: Run) -> str:
    """'run.mcap: 3401 samples, RMS error turntable … rad, arm … m, rotation motor … rad'
    (and, of an adaptive run, the payload identified from it with the adaptation's
    parameter beside)."""
    e = run.rms
    line = (
        f"{output}: {run.samples} samples, RMS error turntable {e['turntable']:.3g} rad, "
        f"arm {e['arm']:.3g} m, rotation motor {e['rotation_motor']:.3g} rad"
    )
    if run.settings.adaptive or run.controller.is_jtc:
        found = run.identified_payload
        if found.identified:
            line += f"; payload {found.payload:.1f} ± {found.uncertainty:.1f} kg"
        else:
            line += "; payload not identified"
        line += f" (the adaptation's parameter {run.payload:.1f} kg)"
    return line
