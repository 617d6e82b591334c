"""`rtcli replay`: the 7 ms controller replays stored voltages on the simulated robot."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from rtcli.cli.command_line import choice, integer, number
from rtcli.cli.common import (
    AllowLongOption,
    ForceOption,
    ProfileOption,
    QuietOption,
    check_seed,
    command_of,
    options_of,
    progress_bar,
    seed_option,
)
from rtcli.cli.errors import Interrupted, report_interrupt, user_errors
from rtcli.core.errors import DivergedError

if TYPE_CHECKING:
    import numpy as np

    from rtcli.cli.pipeline import Source
    from rtcli.core.closed_loop import RunResult, Schedule
    from rtcli.core.profile import Controller
    from rtcli.core.replay import ReplaySettings


class PlantName(StrEnum):
    """The robot the controller runs against."""

    simulation = "simulation"
    extended = "extended"


class StructureName(StrEnum):
    """The adaptation structure (rtcli.core.seraji)."""

    payload = "payload"
    paper = "paper"


WORSENING = 3.0
"""An adaptive run whose last wave's RMS error is this many times its first wave's is
reported with a warning: its adaptation made things worse."""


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
    allow_long: bool = AllowLongOption,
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
      rtcli replay skew-sine.yaml -o gen.mcap --adaptive --load 50 --generations 5
    """
    with user_errors():
        from rtcli.cli.pipeline import Source, model_error_of, resolve_replay_input, schedule_of
        from rtcli.core.errors import InvalidInputError
        from rtcli.core.replay import ReplaySettings, check_settings
        from rtcli.io.atomic import check_target, forget_commits
        from rtcli.io.robot_files import StoredControl

        check_seed(seed)
        if generations < 1:
            raise InvalidInputError(f"--generations {generations}: expected an integer >= 1")
        outputs = generation_outputs(output, generations)
        for out in outputs:
            check_target(out, force)  # before the inputs are read, not after the run
        src = resolve_replay_input(source, profile, model_error, model_load, allow_long)
        for warning in src.warnings:
            typer.echo(f"Warning: {warning}", err=True)
        settings = ReplaySettings(
            load=load,
            plant=plant.value,
            feedforward=not no_feedforward,
            adaptive=adaptive,
            structure=None if structure is None else structure.value,
            update_every=update_every,
            adaptation_scale=adaptation_scale,
            seed=seed,
        )
        check_settings(src.profile.profile, settings)
        schedule = schedule_of(src.stored, model_error_of(src))
        first = int(src.carried.get("lineage", {}).get("generation", "0")) + 1
        controller = src.profile.profile.controller
        for k, out in enumerate(outputs):
            try:
                result = replay_one(
                    ctx, out, force, quiet, src, schedule, settings, first + k, controller,
                    label="replay" if generations == 1 else f"replay {k + 1}/{generations}",
                )  # fmt: skip
            except Interrupted as interrupt:
                raise typer.Exit(report_interrupt(interrupt, outputs[:k])) from None
            forget_commits()  # OUT-k is complete: an interrupt may stop the next replay
            typer.echo(summary_line(out, result))
            worse = worsening(result, src.trajectory.waves) if adaptive else None
            if worse:
                typer.echo(f"Warning: {out}: {worse}", err=True)
            schedule = result.next_schedule
            stored = StoredControl(
                schedule.t,
                schedule.q_d,
                schedule.dq_d,
                schedule.ddq_d,
                schedule.u_stored,
                schedule.parameters,
            )
            src = Source(
                src.trajectory, stored, src.profile, src.carried, src.spec_text, src.warnings
            )


def replay_one(
    ctx: typer.Context,
    out: Path,
    force: bool,
    quiet: bool,
    src: Source,
    schedule: Schedule,
    settings: ReplaySettings,
    generation: int,
    controller: Controller,
    label: str,
) -> RunResult:
    """One replay written to `out`; DivergedError (exit 3) after writing a diverged run."""
    from rtcli.cli.pipeline import write_run_file
    from rtcli.core.replay import replay as run_replay
    from rtcli.io.robot_files import Provenance

    with progress_bar(label, quiet) as progress:
        result = run_replay(src.profile.profile, schedule, settings, progress)
    record = run_record(settings, result, generation, controller)
    provenance = Provenance("run", command_of(ctx), options_of(ctx), settings.seed, src.profile)
    write_run_file(out, force, src, result, provenance, record)
    if result.divergence is not None:
        d = result.divergence
        raise DivergedError(
            f"the run diverged at t = {d.time:.3f} s on the {d.axis}: {d.reason}; "
            f"the {result.samples} samples before are kept in {out} (marked diverged)",
            hint="lower the PD gains or the adaptation gains, or check the model error",
        )
    return result


def generation_outputs(output: Path, generations: int) -> list[Path]:
    """OUT for one replay; OUT-1 … OUT-N (before the suffix) for N successive ones."""
    if generations == 1:
        return [output]
    names = (f"{output.stem}-{k}{output.suffix}" for k in range(1, generations + 1))
    return [output.with_name(name) for name in names]


def summary_line(output: Path, result: RunResult) -> str:
    """'run.mcap: 3401 samples, RMS error turntable … rad, arm … m, rotation motor … rad'
    (and the identified payload of an adaptive run)."""
    from rtcli.core.seraji import PAYLOAD
    from rtcli.core.statistics import rms

    e = rms(result.e)
    line = (
        f"{output}: {result.samples} samples, RMS error turntable {e[1]:.3g} rad, "
        f"arm {e[2]:.3g} m, rotation motor {e[0]:.3g} rad"
    )
    if result.parameter_history.shape[0] > 1:
        line += f"; payload {result.final_parameters[PAYLOAD]:.1f} kg"
    return line


def worsening(result: RunResult, waves: np.ndarray) -> str | None:
    """A warning when the last wave's RMS error is `WORSENING` × the first's, else None."""
    import numpy as np

    from rtcli.core.statistics import span_rms

    if waves.shape[0] < 2:
        return None
    per_wave = span_rms(result.t, result.e, waves)
    worse = []
    for axis, column, unit in (("turntable", 1, "rad"), ("arm", 2, "m")):
        first, last = per_wave[0, column], per_wave[-1, column]
        if np.isfinite(first) and np.isfinite(last) and last > WORSENING * first:
            worse.append(f"{axis} {first:.3g} → {last:.3g} {unit}")
    if not worse:
        return None
    return (
        "the adaptive run ends worse than it began (RMS of the first and the last wave: "
        + ", ".join(worse)
        + "); its adaptation gains may be too high for this path"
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
        "structure": settings.structure or adaptation.structure,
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
