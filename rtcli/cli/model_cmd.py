"""`rtcli model modes`: undamped eigenfrequencies and mode shapes of a model."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Any

import typer

from rtcli.cli.common import ProfileOption
from rtcli.cli.errors import user_errors
from rtcli.core.errors import InvalidInputError

app = typer.Typer(help="The robot's lumped-parameter models.", no_args_is_help=True)


class ModelName(StrEnum):
    """The three models of the paper."""

    extended = "extended"
    simulation = "simulation"
    control = "control"


@app.command("modes")
def modes_command(
    model: ModelName = typer.Option(ModelName.extended, "--model", "-m", help="Which model."),
    x: list[float] = typer.Option(
        None, "--x", help="Arm position(s), m (default: stroke start, 0, stroke end)."
    ),
    load: float = typer.Option(0.0, "--load", help="Payload at the arm's tip, kg."),
    as_json: bool = typer.Option(False, "--json", help="A JSON document instead of a table."),
    profile: Path | None = ProfileOption,
) -> None:
    """Eigenfrequencies (Hz) and mode shapes at arm positions x.

    Example: rtcli model modes --model simulation --x -0.27 --x 0.365 --load 50
    """
    with user_errors():
        from rtcli.core.derived import model_of, stroke_points
        from rtcli.core.modal import modes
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
        result: list[dict[str, Any]] = [
            {
                "x": xi,
                "modes": [
                    {
                        "frequency": md.frequency,
                        "axis": md.axis,
                        "rigid": md.rigid,
                        "shape": dict(zip(m.coordinates, md.shape.tolist(), strict=True)),
                    }
                    for md in modes(m, xi)
                ],
            }
            for xi in positions
        ]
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
