"""`rtcli model modes`: undamped eigenfrequencies and mode shapes of a model."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Any

import typer

from rtcli.cli.command_line import RtcliCommand, RtcliGroup, choice, number
from rtcli.cli.common import ProfileOption
from rtcli.cli.errors import user_errors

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
        from rtcli.api.models import modes

        found = modes(model.value, x=x or (), load=load, profile=profile)
        if as_json:
            typer.echo(json.dumps(found.document, indent=2))
            return
        from rich.table import Table

        from rtcli.cli.render import console

        table = Table(
            title=f"{found.model} model, {found.dof} DOF, load {load:g} kg: eigenfrequencies (Hz)"
        )
        table.add_column("mode", justify="right")
        table.add_column("axis")
        for position in found.positions:
            table.add_column(f"x={position['x']:+.3f} m", justify="right")
        for k in range(found.dof):
            first = found.positions[0]["modes"][k]
            table.add_row(
                str(k + 1),
                first["axis"] + (" (rigid)" if first["rigid"] else ""),
                *(f"{r['modes'][k]['frequency']:.2f}" for r in found.positions),
            )
        console().print(table)


@app.command("margins", cls=RtcliCommand)
def margins_command(
    load: list[float] = typer.Option(
        None,
        "--load",
        metavar="KG",
        parser=number,
        help="Payload at the arm's tip, kg; repeatable. Default: 0 and the arm's maximum.",
    ),
    x: list[float] = typer.Option(
        None,
        "--x",
        metavar="X",
        parser=number,
        help="Arm position x, m; repeatable. Default: both stroke ends.",
    ),
    computation_delay: float | None = typer.Option(
        None,
        "--computation-delay",
        metavar="S",
        parser=number,
        help="The board's computation delay, s, 0 to the sample time: the voltage computed "
        "from the readings at t_k acts from t_k + S. Default: the profile's (7 ms); the "
        "margins without a delay are shown beside.",
        show_default=False,
    ),
    as_json: bool = typer.Option(
        False, "--json", help="Print one JSON document instead of tables."
    ),
    profile: Path | None = ProfileOption,
) -> None:
    """Show the stability margins of the sampled PD loop.

    The loop (7 ms, the voltage held from the board's computation delay on) on the
    simulation model, linearised at rest at each arm position and load: closed-loop poles
    (Hz, damping), the turntable's lowest flexible mode as the closed loop moves it (6-16
    Hz with the arm's position and the load; the extended model's 18.2 Hz is the open
    loop's, mid-stroke, unloaded), and the gain margin of each of the six feedback gains:
    the factor by which that gain alone can grow before the loop becomes unstable (and,
    where reducing it destabilises the loop, the factor it can shrink by), at the delay
    and, in parentheses, without it. Coulomb friction and encoder quantization are left
    out.

    \b
    Example:
      rtcli model margins --load 50 --x -0.27 --x 0.365 --computation-delay 0.0035
    """
    with user_errors():
        from rtcli.api.models import margins

        document = margins(
            load=load or (), x=x or (), computation_delay=computation_delay, profile=profile
        ).document
        if as_json:
            typer.echo(json.dumps(document, indent=2, allow_nan=False))
        else:
            _print_margins(document)


def _print_margins(document: dict[str, Any]) -> None:
    """The gain margins, then the closed-loop poles, one column per operating point."""
    from rich import box
    from rich.table import Table

    from rtcli.cli.render import console

    out = console()
    points = document["points"]
    undelayed = document["without_delay"]
    plain = undelayed["points"] if undelayed is not None else [None] * len(points)
    headers = [f"{pt['x']:+.3f} m\n{pt['load']:g} kg" for pt in points]
    delay_ms = document["computation_delay"] * 1e3
    out.print(
        f"{document['profile']}: the sampled PD loop on the simulation model, "
        f"Ts {document['sample_time'] * 1e3:g} ms, computation delay {delay_ms:g} ms; "
        "Coulomb friction and quantization left out."
    )
    beside = " (in parentheses: without the delay)" if undelayed is not None else ""
    margins = Table(
        title=f"Gain margins: ×f the gain alone may grow by, ÷f it may shrink by{beside}",
        box=box.SIMPLE_HEAD,
    )
    margins.add_column("gain", no_wrap=True)
    margins.add_column("value", justify="right", no_wrap=True)
    for header in headers:
        margins.add_column(header, justify="right", no_wrap=True)
    highest = document["margin_search"]["highest"]
    for gain, value in document["gains"].items():
        unit = document["units"][gain]
        cells = (
            _margin_cell(pt, gain, highest, alone) for pt, alone in zip(points, plain, strict=True)
        )
        margins.add_row(gain, f"{value:g} {unit}", *cells)
    margins.add_row("largest |z|", "", *(f"{pt['spectral_radius']:.4f}" for pt in points))
    margins.add_row(
        "turntable mode", "Hz, ζ", *(_pole_cell(pt["turntable_mode"], "\n") for pt in points)
    )
    out.print(margins)
    poles = Table(
        title="Closed-loop poles, slowest first: Hz, damping ratio, axis (R rotation, "
        "T translation); frequencies of ln(z)/Ts, aliased above the Nyquist frequency",
        box=box.SIMPLE_HEAD,
    )
    poles.add_column("#", justify="right")
    for header in headers:
        poles.add_column(header, justify="right", no_wrap=True)
    for k in range(max(len(pt["poles"]) for pt in points)):
        poles.add_row(
            str(k + 1),
            *(_pole_cell(pt["poles"][k], " ") if k < len(pt["poles"]) else "" for pt in points),
        )
    out.print(poles)
    unstable = [
        h.replace("\n", ", ") for h, pt in zip(headers, points, strict=True) if not pt["stable"]
    ]
    if unstable:
        out.print(f"Unstable (a pole on or outside the unit circle): {'; '.join(unstable)}")


def _margin_cell(
    point: dict[str, Any], gain: str, highest: float, without: dict[str, Any] | None
) -> str:
    """'×3.95' with '÷2.55' below where reducing the gain destabilises the loop; '>1000'
    where nothing up to the search's limit does; 'unstable' for a loop that is; the same
    without the delay below, in parentheses, if given."""
    cell = _margins_of(point, gain, highest)
    if without is None:
        return cell
    plain = _margins_of(without, gain, highest).replace("\n", " ")
    return f"{cell}\n({plain})"


def _margins_of(point: dict[str, Any], gain: str, highest: float) -> str:
    if not point["stable"]:
        return "unstable"
    loop = point["loops"][gain]
    upper = loop["gain_margin"]
    cell = f">{highest:g}" if upper is None else f"×{upper:.2f}"
    if loop["lower_gain_margin"] is not None:
        cell += f"\n÷{1.0 / loop['lower_gain_margin']:.2f}"
    return cell


def _pole_cell(pole: dict[str, Any] | None, separator: str) -> str:
    """'6.33 0.043 R' (Hz, damping ratio, axis), '-' for none."""
    if pole is None:
        return "-"
    frequency = "∞" if pole["frequency"] is None else f"{pole['frequency']:.2f}"
    return f"{frequency}{separator}{pole['damping']:.3f} {pole['axis'][0].upper()}"
