"""`rtcli model modes`: undamped eigenfrequencies and mode shapes of a model."""

from __future__ import annotations

import json
import math
from enum import StrEnum
from pathlib import Path
from typing import Any

import typer

from rtcli.cli.command_line import RtcliCommand, RtcliGroup, choice, number
from rtcli.cli.common import ProfileOption
from rtcli.cli.errors import user_errors
from rtcli.core.errors import InvalidInputError

app = typer.Typer(cls=RtcliGroup, help="The robot's lumped-parameter models.", no_args_is_help=True)


class ModelName(StrEnum):
    """The three models of the paper."""

    extended = "extended"
    simulation = "simulation"
    control = "control"


@app.command("modes", cls=RtcliCommand)
def modes_command(
    model: ModelName = typer.Option(
        ModelName.extended,
        "--model",
        "-m",
        metavar="MODEL",
        parser=choice(ModelName),
        help="The model: extended (11 DOF, the default), simulation (5 DOF) or control (3 DOF).",
    ),
    x: list[float] = typer.Option(
        None,
        "--x",
        metavar="X",
        parser=number,
        help="Arm position x, m; repeatable. Default: the stroke's start, 0 and its end.",
    ),
    load: float = typer.Option(
        0.0, "--load", metavar="KG", parser=number, help="Payload at the arm's tip, kg. Default: 0."
    ),
    as_json: bool = typer.Option(
        False, "--json", help="Print one JSON document, with the mode shapes, instead of a table."
    ),
    profile: Path | None = ProfileOption,
) -> None:
    """Show a model's undamped eigenfrequencies at arm positions x.

    The table lists every mode's frequency (Hz) per position and the axis it belongs to;
    --json adds per position the mode shapes and the lowest flexible mode of each axis
    (lowest_rotation_hz, lowest_translation_hz; null when the model has none).

    \b
    Example:
      rtcli model modes --model simulation --x -0.27 --x 0.365 --load 50
    """
    with user_errors():
        from rtcli.core.derived import model_of, stroke_points
        from rtcli.core.modal import lowest_flexible, modes
        from rtcli.io.profile_yaml import load_profile

        p = load_profile(profile).profile
        if not 0.0 <= load <= p.arm.max_load:
            raise InvalidInputError(
                f"--load {load:g} kg: expected 0 to {p.arm.max_load:g} kg (the arm's maximum load)"
            )
        positions = list(x) if x else list(stroke_points(p))
        for xi in positions:
            if not p.arm.stroke_min <= xi <= p.arm.stroke_max:
                raise InvalidInputError(
                    f"--x {xi:g} m: outside the stroke "
                    f"[{p.arm.stroke_min:g}, {p.arm.stroke_max:g}] m"
                )
        m = model_of(p, model.value, load)
        result: list[dict[str, Any]] = []
        for xi in positions:
            found = modes(m, xi)
            lowest = {a: lowest_flexible(found, a) for a in ("rotation", "translation")}
            flexible = {f"lowest_{a}_hz": None if math.isnan(f) else f for a, f in lowest.items()}
            result.append(
                {
                    "x": xi,
                    **flexible,
                    "modes": [
                        {
                            "frequency": md.frequency,
                            "axis": md.axis,
                            "rigid": md.rigid,
                            "shape": dict(zip(m.coordinates, md.shape.tolist(), strict=True)),
                        }
                        for md in found
                    ],
                }
            )
        if as_json:
            typer.echo(
                json.dumps(
                    {
                        "model": m.name,
                        "load": load,
                        "coordinates": m.coordinates,
                        "positions": result,
                    },
                    indent=2,
                )
            )
            return
        from rich.table import Table

        from rtcli.cli.render import console

        table = Table(title=f"{m.name} model, {m.dof} DOF, load {load:g} kg: eigenfrequencies (Hz)")
        table.add_column("mode", justify="right")
        table.add_column("axis")
        for xi in positions:
            table.add_column(f"x={xi:+.3f} m", justify="right")
        for k in range(m.dof):
            first = result[0]["modes"][k]
            table.add_row(
                str(k + 1),
                first["axis"] + (" (rigid)" if first["rigid"] else ""),
                *(f"{r['modes'][k]['frequency']:.2f}" for r in result),
            )
        console().print(table)
