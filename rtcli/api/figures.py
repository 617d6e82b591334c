"""Figures of rtcli files and results: the tracking errors (the paper's Figs. 7–11), the
desired path (Fig. 6), the motor voltages and the adapted parameters, several overlaid; and
writing them with the same bytes for the same inputs.

The figures are `matplotlib.figure.Figure` objects made without pyplot: no display and no
backend are needed, and none is changed (a notebook's inline backend shows them). A figure
is written like the MCAP outputs: to a temporary file in the target folder, renamed into
place when complete; an existing output is refused without `force`. Same inputs, same
bytes: the SVG hash salt is fixed and no creation date or software version varying by run
is written.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rtcli.api.figure_parts import (
    PARAMETER_COLORS,
    TITLE_WIDTH,
    labels_of,
    legend_below,
    require,
    set_title,
    shade_waves,
    subject_of,
    time_axes,
)
from rtcli.api.parameter_figures import parameters_figure
from rtcli.api.sweep_figures import sweep_figure
from rtcli.core.errors import ArgumentError, InvalidInputError, Option

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from rtcli.api.reports import Input
    from rtcli.io.run_summary import FileData

__all__ = [
    "FORMATS",
    "PARAMETER_COLORS",
    "TITLE_WIDTH",
    "WHATS",
    "errors_figure",
    "figure_of",
    "output_format",
    "parameters_figure",
    "path_figure",
    "plot",
    "render",
    "save_figure",
    "sweep_figure",
    "voltages_figure",
]


FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
METADATA: dict[str, dict[str, Any]] = {
    "png": {"Software": None},
    "svg": {"Date": None},
    "pdf": {"CreationDate": None, "ModDate": None},
}
"""savefig metadata per format: drop what varies from run to run (dates)."""
WHATS = ("errors", "path", "voltages", "parameters", "heatmap")
"""What can be plotted."""


def output_format(output: Path) -> str:
    """The image format of `output` from its extension; InvalidInputError (exit 1: the
    value is read but cannot be used) otherwise."""
    fmt = FORMATS.get(output.suffix.lower())
    if fmt is None:
        raise ArgumentError(
            "output", str(output),
            f"unknown image format {output.suffix or '(no extension)'!r}; expected one of "
            f"{', '.join(FORMATS)}",
        )  # fmt: skip
    return fmt


ERROR_ROWS = (
    (1, "turntable e_φ", "mrad", 1e3),
    (2, "arm e_x", "mm", 1e3),
    (0, "rotation motor e_φm", "rad", 1.0),
)
"""The error figure's rows: column of e, name, unit, scale from SI."""
LOG_DECADES = 1e-5
"""A log-scale error figure shows five decades below its largest |e| (a run at rest holds
exact zeros, and a float's last digits, below that)."""


def errors_figure(files: Sequence[FileData], *, log: bool = False,
                  limits: Sequence[float] | None = None) -> Figure:  # fmt: skip
    """Tracking error over time, one subplot per axis (turntable mrad, arm mm, rotation
    motor rad: the motor side turns 200 times the turntable), runs overlaid; `log`: |e| on
    a log scale (errors that differ 100-fold both visible); `limits`: each row's largest
    |e| shown (in its unit: one y-scale for figures to be compared)."""
    from matplotlib.figure import Figure

    require(files, "run", "tracking error", ("plot a run file, or use ", Option("what", "path")))
    labels = labels_of(files)
    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for row, (ax, (column, name, unit, scale)) in enumerate(zip(axes, ERROR_ROWS, strict=True)):
        top = 0.0
        for k, (d, label) in enumerate(zip(files, labels, strict=True)):
            assert d.run is not None
            e = d.run.e[:, column] * scale
            top = max(top, float(abs(e).max(initial=0.0)))
            ax.plot(d.run.t, abs(e) if log else e, f"C{k}", linewidth=0.9, label=label)
        if log:
            ax.set_yscale("log")
            if top > 0.0:
                ax.set_ylim(top * LOG_DECADES, top * 2.0)
            ax.set_ylabel(f"|{name}| ({unit}, log)")
        else:
            ax.set_ylabel(f"{name} ({unit})")
            ax.axhline(0.0, color="0.5", linewidth=0.5)
            if limits is not None:
                ax.set_ylim(-limits[row], limits[row])
        ax.grid(True, linewidth=0.3)
    time_axes(axes, files)
    legend_below(fig, axes[0])
    what = "|e|, log scale" if log else "e = q_d − q"
    set_title(fig, f"Tracking error {what}: {subject_of(files, labels)}")
    return fig


def path_figure(files: Sequence[FileData]) -> Figure:
    """Desired path (Fig. 6): position, velocity, acceleration of turntable and arm."""
    from matplotlib.figure import Figure

    require(files, "trajectory", "path (/trajectory)", "rtcli writes one into every file")
    labels = [d.path.name for d in files]
    fig = Figure(figsize=(9.0, 7.5), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    units = (("turntable φ", "rad"), ("arm x", "m"))
    kinds = (("q", ""), ("dq", "/s"), ("ddq", "/s²"))
    for col, (name, unit) in enumerate(units):
        for row, (attr, per) in enumerate(kinds):
            ax = axes[row, col]
            for k, (d, label) in enumerate(zip(files, labels, strict=True)):
                assert d.trajectory is not None
                values = getattr(d.trajectory, attr)
                ax.plot(d.trajectory.t, values[:, col], f"C{k}", linewidth=1.0, label=label)
            prefix = ("", "velocity ", "acceleration ")[row]
            ax.set_ylabel(f"{prefix}{name} ({unit}{per})")
            ax.grid(True, linewidth=0.3)
        axes[-1, col].set_xlabel("time t (s)")
    shade_waves(list(axes.flat), files)
    if len(files) > 1:
        legend_below(fig, axes[0, 0])
    descriptions = {d.description for d in files}
    subject = descriptions.pop() if len(descriptions) == 1 and None not in descriptions else ""
    set_title(fig, "Desired path" + (f": {subject}" if subject else f" ({', '.join(labels)})"))
    return fig


def voltages_figure(files: Sequence[FileData]) -> Figure:
    """Motor voltages over time: the applied voltage of a run, the stored table otherwise;
    the amplifier limits dashed."""
    from matplotlib.figure import Figure

    for d in files:
        if d.run is None and d.stored_voltage is None:
            raise InvalidInputError(
                f"{d.path}: a {d.info.kind} file holds no motor voltages; cannot plot them",
                hint="plot a voltages or run file (`rtcli feedforward` writes one)",
            )
    labels = labels_of(files)
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for col, (ax, motor) in enumerate(zip(axes, ("rotation motor", "arm motor"), strict=True)):
        limits = set()
        for k, (d, label) in enumerate(zip(files, labels, strict=True)):
            if d.run is not None:
                t, u, which = d.run.t, d.run.u_applied[:, col], "applied"
            else:
                assert d.stored_t is not None and d.stored_voltage is not None
                t, u, which = d.stored_t, d.stored_voltage[:, col], "stored"
            ax.plot(t, u, f"C{k}", linewidth=0.9, label=f"{label}, {which}")
            if d.voltage_limit is not None:
                limits.add(float(d.voltage_limit[col]))
        for limit in sorted(limits):
            for sign in (-1.0, 1.0):
                ax.axhline(sign * limit, color="tab:red", linestyle="--", linewidth=0.8)
        ax.set_ylabel(f"{motor} voltage u (V)")
        ax.grid(True, linewidth=0.3)
    time_axes(axes, files)
    legend_below(fig, axes[0])
    set_title(fig, f"Motor voltages (amplifier limits dashed red): {subject_of(files, labels)}")
    return fig


FIGURES = {
    "errors": errors_figure,
    "path": path_figure,
    "voltages": voltages_figure,
    "parameters": parameters_figure,
}


def render(fig: Figure, fmt: str) -> bytes:
    """The figure's bytes in `fmt`, without dates (and, for SVG, with fixed ids)."""
    import matplotlib

    with matplotlib.rc_context({"svg.hashsalt": "rtcli", "pdf.compression": 6}):
        buffer = io.BytesIO()
        fig.savefig(buffer, format=fmt, dpi=150, metadata=METADATA[fmt])
    return buffer.getvalue()


def figure_of(items: Sequence[Input], what: str = "errors", goal: Input | None = None) -> Figure:
    """A figure of files or results, overlaid: `what` is errors, path, voltages or
    parameters; recordings read with `goal` (`rtcli.api.reports.data_of`). The figure is
    not shown or saved (`save_figure` writes it)."""
    from rtcli.api import arguments

    what = arguments.choice("what", what, WHATS)
    from rtcli.api.reports import goal_argument

    goal = goal_argument(goal)
    if what == "heatmap":
        return _heatmap(items)
    from rtcli.api.reports import datas_of

    return FIGURES[what](datas_of(items, goal=goal))


def _heatmap(items: Sequence[Input]) -> Figure:
    """The heat map of one sweep file (or sweep in memory)."""
    from rtcli.io.mcap import read_mcap
    from rtcli.io.robot_files import read_provenance
    from rtcli.io.sweep_file import read_table

    if len(items) != 1:
        raise ArgumentError("what", "heatmap", f"draws one sweep, got {len(items)} files")
    (item,) = items
    if not isinstance(item, str | Path):  # a Sweep in memory (or another result: refused)
        table = getattr(item, "table", None)
        if table is None:
            raise ArgumentError("what", "heatmap", "draws a sweep, not a run or a path")
        return sweep_figure(table, None, str(getattr(item, "description", "")))
    contents = read_mcap(Path(item))
    kind = read_provenance(contents).kind
    if kind != "sweep":
        raise InvalidInputError(
            (f"{item}: a {kind} file; ", Option("what", "heatmap"), " draws a sweep file"),
            hint="make one with `rtcli sweep SWEEP.yaml -o SWEEP.mcap`",
        )
    description = contents.metadata.get("sweep", {}).get("description", "")
    return sweep_figure(read_table(contents), None, description)


def plot(*items: Input, what: str = "errors", goal: Input | None = None) -> Figure:
    """A matplotlib figure of rtcli files or results, overlaid with a legend from their
    settings: what = "errors" (the paper's Figs. 7–11), "path" (Fig. 6), "voltages" or
    "parameters"; a rosbag2 recording among them is read with `goal` (`rtcli.report`'s).

    Example: ``rtcli.plot(fixed, adaptive).savefig("errors.png")``
    """
    return figure_of(items, what, goal)


def save_figure(figure: Figure, output: str | PathLike[str], *, force: bool = False) -> Path:
    """Write a figure as .png, .svg or .pdf (by `output`'s suffix), the same bytes for the
    same figure; an existing file is refused unless `force`.

    Example: ``rtcli.save_figure(rtcli.plot(run, what="parameters"), "theta.svg")``
    """
    from rtcli.api import arguments
    from rtcli.io.atomic import check_target, write_atomically

    if not callable(getattr(figure, "savefig", None)):
        raise arguments.wrong_type("figure", figure, "a matplotlib Figure")
    target, force = arguments.path("output", output), arguments.flag("force", force)
    fmt = output_format(target)
    check_target(target, force)
    write_atomically(target, render(figure, fmt), force)
    return target
