"""`rtcli plot FILE.mcap... -o FIG.png|.svg|.pdf`: tracking errors (the paper's Figs. 7–11),
the desired path (Fig. 6), motor voltages or adapted parameters, several files overlaid.

matplotlib runs with the Agg backend (no display needed). The figure is written like the
MCAP outputs: to a temporary file in the target folder, renamed into place when complete;
an existing output is refused without `--force`. Same inputs, same bytes: the SVG hash
salt is fixed and no creation date or software version varying by run is written.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from rtcli.cli.command_line import choice
from rtcli.cli.common import ForceOption
from rtcli.cli.errors import user_errors
from rtcli.core.errors import InvalidInputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from rtcli.io.run_summary import FileData

FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
METADATA: dict[str, dict[str, Any]] = {
    "png": {"Software": None},
    "svg": {"Date": None},
    "pdf": {"CreationDate": None, "ModDate": None},
}
"""savefig metadata per format: drop what varies from run to run (dates)."""
LINESTYLES = ("-", "--", ":", "-.")


class What(StrEnum):
    """What to plot."""

    errors = "errors"
    path = "path"
    voltages = "voltages"
    parameters = "parameters"


def output_format(output: Path) -> str:
    """The image format of `output` from its extension; InvalidInputError (exit 1: the
    value is read but cannot be used) otherwise."""
    fmt = FORMATS.get(output.suffix.lower())
    if fmt is None:
        raise InvalidInputError(
            f"-o {output}: unknown image format {output.suffix or '(no extension)'!r}; "
            f"expected one of {', '.join(FORMATS)}"
        )
    return fmt


# --- figures ----------------------------------------------------------------------------------


def _labels(files: Sequence[FileData]) -> list[str]:
    """Legend texts from the settings; the file name added when two would read alike."""
    from rtcli.io.run_summary import label_of, settings_of

    labels = [label_of(settings_of(d)) for d in files]
    if len(set(labels)) < len(labels) or len(files) == 1:
        return [f"{lab} ({d.path.name})" for lab, d in zip(labels, files, strict=True)]
    return labels


def _subject(files: Sequence[FileData], labels: Sequence[str]) -> str:
    """What was run, for the title: the path's description and the run's label."""
    descriptions = {d.description for d in files}
    path = descriptions.pop() if len(descriptions) == 1 else None
    what = labels[0] if len(files) == 1 else f"{len(files)} files"
    return f"{what}\n{path}" if path else what


def _shade_waves(axes: Sequence[Any], files: Sequence[FileData]) -> None:
    trajectory = files[0].trajectory
    if trajectory is None:
        return
    spans = trajectory.waves if trajectory.waves.shape[0] else trajectory.segments
    for ax in axes:
        for i, (a, b) in enumerate(spans):
            if i % 2 == 0:
                ax.axvspan(a, b, color="0.93", zorder=0, linewidth=0)


def _require(files: Sequence[FileData], part: str, what: str, hint: str) -> None:
    for d in files:
        if getattr(d, part) is None:
            raise InvalidInputError(
                f"{d.path}: a {d.info.kind} file holds no {what}; cannot plot it", hint=hint
            )


def errors_figure(files: Sequence[FileData]) -> Figure:
    """Tracking error over time, one subplot per axis (mrad, mm, mrad), runs overlaid."""
    from matplotlib.figure import Figure

    _require(files, "run", "tracking error", "plot a run file, or use --what path")
    labels = _labels(files)
    rows = (
        (1, "turntable e_φ (mrad)", 1e3),
        (2, "arm e_x (mm)", 1e3),
        (0, "rotation motor e_φm (mrad)", 1e3),
    )
    fig = Figure(figsize=(8.0, 7.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for ax, (column, ylabel, scale) in zip(axes, rows, strict=True):
        for d, label in zip(files, labels, strict=True):
            assert d.run is not None
            ax.plot(d.run.t, d.run.e[:, column] * scale, linewidth=0.9, label=label)
        ax.set_ylabel(ylabel)
        ax.axhline(0.0, color="0.5", linewidth=0.5)
        ax.grid(True, linewidth=0.3)
    _shade_waves(axes, files)
    axes[-1].set_xlabel("time t (s)")
    axes[0].legend(loc="upper right", fontsize="small")
    fig.suptitle(f"Tracking error e = q_d − q: {_subject(files, labels)}")
    return fig


def path_figure(files: Sequence[FileData]) -> Figure:
    """Desired path (Fig. 6): position, velocity, acceleration of turntable and arm."""
    from matplotlib.figure import Figure

    _require(files, "trajectory", "path (/trajectory)", "rtcli writes one into every file")
    labels = [d.path.name for d in files]
    fig = Figure(figsize=(9.0, 7.0), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    units = (("turntable φ", "rad"), ("arm x", "m"))
    kinds = (("q", ""), ("dq", "/s"), ("ddq", "/s²"))
    for col, (name, unit) in enumerate(units):
        for row, (attr, per) in enumerate(kinds):
            ax = axes[row, col]
            for d, label in zip(files, labels, strict=True):
                assert d.trajectory is not None
                values = getattr(d.trajectory, attr)
                ax.plot(d.trajectory.t, values[:, col], linewidth=1.0, label=label)
            prefix = ("", "velocity ", "acceleration ")[row]
            ax.set_ylabel(f"{prefix}{name} ({unit}{per})")
            ax.grid(True, linewidth=0.3)
        axes[-1, col].set_xlabel("time t (s)")
    _shade_waves(list(axes.flat), files)
    if len(files) > 1:
        axes[0, 0].legend(fontsize="small")
    descriptions = {d.description for d in files}
    subject = descriptions.pop() if len(descriptions) == 1 and None not in descriptions else ""
    fig.suptitle(
        "Desired path" + (f": {subject}" if subject else f" ({', '.join(labels)})"),
    )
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
    labels = _labels(files)
    fig = Figure(figsize=(8.0, 5.5), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for col, (ax, motor) in enumerate(zip(axes, ("rotation motor", "arm motor"), strict=True)):
        limits = set()
        for d, label in zip(files, labels, strict=True):
            if d.run is not None:
                ax.plot(d.run.t, d.run.u_applied[:, col], linewidth=0.9, label=f"{label}, applied")
            else:
                assert d.stored_t is not None and d.stored_voltage is not None
                ax.plot(
                    d.stored_t, d.stored_voltage[:, col], linewidth=0.9, label=f"{label}, stored"
                )
            if d.voltage_limit is not None:
                limits.add(float(d.voltage_limit[col]))
        for limit in sorted(limits):
            for sign in (-1.0, 1.0):
                ax.axhline(sign * limit, color="tab:red", linestyle="--", linewidth=0.8)
        ax.set_ylabel(f"{motor} voltage u (V)")
        ax.grid(True, linewidth=0.3)
    _shade_waves(axes, files)
    axes[-1].set_xlabel("time t (s)")
    axes[0].legend(loc="upper right", fontsize="small")
    fig.suptitle(f"Motor voltages (limits dashed): {_subject(files, labels)}")
    return fig


def parameters_figure(files: Sequence[FileData]) -> Figure:
    """Adapted control parameters over time: model parameters and feedback gains relative to
    their initial values (θ/θ0), parameters that start at 0 in V per unit. Parameters that
    do not move in any file, and files without adaptation, are left out."""
    import numpy as np
    from matplotlib.figure import Figure

    from rtcli.core.seraji import PARAMETER_NAMES

    _require(files, "parameters", "control parameters", "plot a voltages or run file")
    labels = _labels(files)
    histories = [np.asarray(d.parameters) for d in files]
    initial_zero = np.all([h[0] == 0.0 for h in histories], axis=0)
    moved = np.any([np.any(h != h[0], axis=0) for h in histories], axis=0)
    groups = (
        ("model parameters θ / θ0", [i for i in range(11) if not initial_zero[i]]),
        ("feedback gains θ / θ0", [i for i in range(11, 17) if not initial_zero[i]]),
        ("parameters starting at 0 (V per unit)", [i for i in range(17) if initial_zero[i]]),
    )
    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    colors = [f"C{i % 10}" for i in range(17)]
    for ax, (ylabel, indexes) in zip(axes, groups, strict=True):
        shown = [i for i in indexes if moved[i]]
        for k, (d, h, label) in enumerate(zip(files, histories, labels, strict=True)):
            assert d.parameter_t is not None
            if not np.any(h != h[0]):
                continue  # not adapted: nothing to show but a legend entry
            for i in shown:
                values = h[:, i] if initial_zero[i] else h[:, i] / h[0, i]
                name = PARAMETER_NAMES[i] + (f" ({label})" if len(files) > 1 else "")
                ax.step(
                    d.parameter_t,
                    values,
                    where="post",
                    color=colors[i],
                    linestyle=LINESTYLES[k % len(LINESTYLES)],
                    linewidth=1.0,
                    label=name,
                )
        if not shown:
            ax.text(0.5, 0.5, "none moved", transform=ax.transAxes, ha="center", va="center")
        else:
            ax.legend(loc="best", fontsize="x-small", ncol=2)
        ax.set_ylabel(ylabel)
        ax.grid(True, linewidth=0.3)
    axes[-1].set_xlabel("time t (s)")
    fig.suptitle(f"Adapted control parameters (unchanged ones omitted): {_subject(files, labels)}")
    return fig


FIGURES = {
    What.errors: errors_figure,
    What.path: path_figure,
    What.voltages: voltages_figure,
    What.parameters: parameters_figure,
}


def render(fig: Figure, fmt: str) -> bytes:
    """The figure's bytes in `fmt`, without dates (and, for SVG, with fixed ids)."""
    import matplotlib

    with matplotlib.rc_context({"svg.hashsalt": "rtcli", "pdf.compression": 6}):
        buffer = io.BytesIO()
        fig.savefig(buffer, format=fmt, dpi=150, metadata=METADATA[fmt])
    return buffer.getvalue()


def plot(
    files: Annotated[
        list[Path],
        typer.Argument(
            metavar="FILE.mcap...", help="rtcli files to plot, overlaid.", show_default=False
        ),
    ],
    output: Annotated[
        Path,
        typer.Option(
            "--output",
            "-o",
            metavar="FIG.png",
            help="The image to write (required): .png, .svg or .pdf.",
            show_default=False,
        ),
    ],
    what: Annotated[
        What,
        typer.Option(
            "--what",
            metavar="WHAT",
            parser=choice(What),
            help="What to plot: errors (the tracking errors, the default), path (the desired "
            "path), voltages (the motor voltages) or parameters (the adapted parameters).",
        ),
    ] = What.errors,
    force: bool = ForceOption,
) -> None:
    """Plot tracking errors, paths, voltages or parameters.

    The tracking errors are the paper's Figs. 7-11, the desired path its Fig. 6; several
    files are overlaid, each labelled by its settings. Every other wave (or segment) of
    the path is shaded; a run that diverged is marked where it stopped.

    \b
    Examples:
      rtcli plot run.mcap -o errors.png
      rtcli plot fixed.mcap adaptive.mcap -o compare.svg
      rtcli plot run.mcap --what path -o path.pdf
    """
    with user_errors():
        from rtcli.io.atomic import check_target, write_atomically

        fmt = output_format(output)
        check_target(output, force)
        import matplotlib

        matplotlib.use("Agg")
        from rtcli.io.run_summary import load_file

        data = [load_file(p) for p in files]
        fig = FIGURES[what](data)
        write_atomically(output, render(fig, fmt), force)
        typer.echo(f"{output}: {what.value} of {len(data)} file(s)")
