"""Rich tables for the terminal."""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.table import Table

from rtcli.io.profile_yaml import LoadedProfile


def console() -> Console:
    """The stdout console (no colour codes when stdout is not a terminal)."""
    return Console(highlight=False)


def print_profile(loaded: LoadedProfile, figures: dict[str, Any]) -> None:
    """`rtcli profile show`: the derived figures; the parameters are the YAML itself."""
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
