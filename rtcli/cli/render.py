"""Rich tables for the terminal."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table

if TYPE_CHECKING:
    from rtcli.io.profile_yaml import LoadedProfile


def console() -> Console:
    """The stdout console (no colour codes when stdout is not a terminal)."""
    return Console(highlight=False)


def parameter_rows(obj: object, prefix: str = "") -> list[tuple[str, str, str]]:
    """(key path, value, unit) of every field of a profile dataclass tree."""
    rows: list[tuple[str, str, str]] = []
    for f in dataclasses.fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        path = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            rows += parameter_rows(value, path + ".")
        elif isinstance(value, tuple) and value and dataclasses.is_dataclass(value[0]):
            for i, item in enumerate(value):
                rows += parameter_rows(item, f"{path}[{i}].")
        else:
            rows.append((path, _shown(value), str(f.metadata.get("unit", ""))))
    return rows


def _shown(value: object) -> str:
    """A parameter value in a table cell: numbers to 6 digits, matrices by their shape."""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, tuple):
        if value and isinstance(value[0], tuple):
            return f"{len(value)}×{len(value[0])} matrix (see --json)"
        return "[" + ", ".join(_shown(v) for v in value) + "]"
    return str(value)


def _section_rows(profile: object) -> dict[str, list[tuple[str, str, str]]]:
    """The parameter rows grouped by top-level block, keys relative to the block."""
    sections: dict[str, list[tuple[str, str, str]]] = {}
    for key, value, unit in parameter_rows(profile):
        section, _, rest = key.partition(".")
        sections.setdefault(section if rest else "", []).append((rest or key, value, unit))
    return sections


def print_profile(loaded: LoadedProfile, figures: dict[str, Any]) -> None:
    """`rtcli profile show`: the derived figures first, then every parameter with its unit,
    one table per block of the profile (keys never wrapped; long values fold at spaces)."""
    from rich import box

    out = console()
    derived = figures["derived"]
    out.print(f"[bold]{figures['name']}[/bold]  ({loaded.source}, {loaded.digest[:19]}…)")
    ratios = Table(title="Transmissions and sampling", show_header=False)
    ratios.add_row("gear ratio i^R", f"{derived['gear_ratio']:g}")
    ratios.add_row("spindle ratio i^T", f"{derived['spindle_ratio']:.4g} rad/m")
    ratios.add_row("sample time Ts", f"{derived['sample_time'] * 1e3:g} ms")
    out.print(ratios)
    j2 = Table(title="Turntable inertia J2(x) (kg m²)")
    j2.add_column("load")
    positions = list(next(iter(derived["turntable_inertia"].values())))
    for x in positions:
        j2.add_column(x, justify="right")
    for load, row in derived["turntable_inertia"].items():
        j2.add_row(load, *(f"{row[x]:.3f}" for x in positions))
    out.print(j2)
    modes = Table(title="Lowest eigenfrequencies, extended model (Hz)")
    modes.add_column("load")
    modes.add_column("axis")
    for x in positions:
        modes.add_column(x, justify="right")
    for load, row in derived["lowest_eigenfrequencies_extended"].items():
        for axis in ("rotation", "translation"):
            modes.add_row(load, axis, *(f"{row[x][axis]:.1f}" for x in positions))
    out.print(modes)
    params = Table(title="Control-model parameters (V per unit)")
    params.add_column("parameter")
    params.add_column("value", justify="right")
    for name, value in derived["control_model_parameters"].items():
        params.add_row(name, f"{value:.6g}")
    out.print(params)
    for section, rows in _section_rows(loaded.profile).items():
        if not section:
            continue  # the name, shown above
        table = Table(title=f"Parameters: {section}", box=box.SIMPLE_HEAD, title_justify="left")
        table.add_column("key", no_wrap=True)
        table.add_column("value", justify="right", overflow="fold")
        table.add_column("unit", no_wrap=True)
        for key, value, unit in rows:
            table.add_row(key, escape(value), unit)
        out.print(table)
