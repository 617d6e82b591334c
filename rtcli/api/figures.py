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

from rtcli.core.errors import InvalidInputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from rtcli.api.reports import Input
    from rtcli.core.study.sweep import SweepTable
    from rtcli.io.run_summary import FileData


FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
METADATA: dict[str, dict[str, Any]] = {
    "png": {"Software": None},
    "svg": {"Date": None},
    "pdf": {"CreationDate": None, "ModDate": None},
}
"""savefig metadata per format: drop what varies from run to run (dates)."""
LINESTYLES = ("-", "--", ":", "-.")
WHATS = ("errors", "path", "voltages", "parameters", "heatmap")
"""What can be plotted."""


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

PARAMETER_COLORS = (
    *(f"C{i}" for i in range(10)),
    "black",
    "gold",
    "navy",
    "lime",
    "teal",
    "maroon",
    "magenta",
    "darkorange",
)
"""One colour per control parameter (18), none shared: a_r and f_t apart."""
TITLE_WIDTH = 72
"""Characters per title line: wider titles are wrapped, so that none is clipped."""
MAX_SPAN_LABELS = 12
"""More waves (or segments) than this are shaded but not labelled."""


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
    kinds = {d.info.kind for d in files}
    noun = f"{kinds.pop()}s" if len(kinds) == 1 else "files"
    what = labels[0] if len(files) == 1 else f"{len(files)} {noun}"
    return f"{what}\n{path}" if path else what


def _title(fig: Figure, text: str) -> None:
    """The figure's title, each line wrapped at TITLE_WIDTH characters."""
    import textwrap

    lines = [w for line in text.splitlines() for w in textwrap.wrap(line, TITLE_WIDTH)]
    fig.suptitle("\n".join(lines), fontsize="medium")


def _legend(fig: Figure, ax: Any) -> None:
    """The runs' legend below the plots, where it covers no curve."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(
            handles,
            labels,
            loc="outside lower center",
            ncols=min(len(handles), 2),
            fontsize="small",
        )


def _time_axes(axes: Sequence[Any], files: Sequence[FileData]) -> None:
    """Axes over time: the files' waves shaded, where a run diverged marked, t labelled."""
    _shade_waves(axes, files)
    _mark_divergence(axes, files)
    axes[-1].set_xlabel("time t (s)")


def _shade_waves(axes: Sequence[Any], files: Sequence[FileData]) -> None:
    """Shade every other wave (or motion segment) of the first file's path, and name them
    above the top plot, so that the shading explains itself."""
    trajectory = files[0].trajectory
    if trajectory is None:
        return
    noun = "wave" if trajectory.waves.shape[0] else "segment"
    spans = trajectory.waves if trajectory.waves.shape[0] else trajectory.segments
    for ax in axes:
        for i, (a, b) in enumerate(spans):
            if i % 2 == 0:
                ax.axvspan(a, b, color="0.93", zorder=0, linewidth=0)
    if 0 < spans.shape[0] <= MAX_SPAN_LABELS:
        top = axes[0]
        for i, (a, b) in enumerate(spans):
            top.text(
                (a + b) / 2,
                1.01,
                f"{noun} {i + 1}",
                transform=top.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize="x-small",
                color="0.4",
            )


def _mark_divergence(axes: Sequence[Any], files: Sequence[FileData]) -> None:
    """A dashed line where each diverged run stopped, in its colour, labelled on top."""
    from rtcli.io.run_summary import settings_of

    for k, d in enumerate(files):
        settings = settings_of(d)
        if settings.get("diverged") is not True:
            continue
        when = settings.get("diverged_time")
        if isinstance(when, float):
            t = when
        elif d.run is not None and d.run.t.shape[0]:
            t = float(d.run.t[-1])
        else:
            continue
        for ax in axes:
            ax.axvline(t, color=f"C{k}", linestyle="--", linewidth=1.0)
        axes[-1].text(
            t,
            0.02,
            f" diverged at {t:.3f} s",
            transform=axes[-1].get_xaxis_transform(),
            color=f"C{k}",
            fontsize="small",
            ha="left",
            va="bottom",
        )


def _require(files: Sequence[FileData], part: str, what: str, hint: str) -> None:
    for d in files:
        if getattr(d, part) is None:
            raise InvalidInputError(
                f"{d.path}: a {d.info.kind} file holds no {what}; cannot plot it",
                hint="plot a sweep's heat map with --what heatmap" if d.info.kind == "sweep"
                else hint,
            )  # fmt: skip


def errors_figure(files: Sequence[FileData]) -> Figure:
    """Tracking error over time, one subplot per axis (turntable mrad, arm mm, rotation
    motor rad: the motor side turns 200 times the turntable), runs overlaid."""
    from matplotlib.figure import Figure

    _require(files, "run", "tracking error", "plot a run file, or use --what path")
    labels = _labels(files)
    rows = (
        (1, "turntable e_φ (mrad)", 1e3),
        (2, "arm e_x (mm)", 1e3),
        (0, "rotation motor e_φm (rad)", 1.0),
    )
    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for ax, (column, ylabel, scale) in zip(axes, rows, strict=True):
        for k, (d, label) in enumerate(zip(files, labels, strict=True)):
            assert d.run is not None
            ax.plot(d.run.t, d.run.e[:, column] * scale, f"C{k}", linewidth=0.9, label=label)
        ax.set_ylabel(ylabel)
        ax.axhline(0.0, color="0.5", linewidth=0.5)
        ax.grid(True, linewidth=0.3)
    _time_axes(axes, files)
    _legend(fig, axes[0])
    _title(fig, f"Tracking error e = q_d − q: {_subject(files, labels)}")
    return fig


def path_figure(files: Sequence[FileData]) -> Figure:
    """Desired path (Fig. 6): position, velocity, acceleration of turntable and arm."""
    from matplotlib.figure import Figure

    _require(files, "trajectory", "path (/trajectory)", "rtcli writes one into every file")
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
    _shade_waves(list(axes.flat), files)
    if len(files) > 1:
        _legend(fig, axes[0, 0])
    descriptions = {d.description for d in files}
    subject = descriptions.pop() if len(descriptions) == 1 and None not in descriptions else ""
    _title(fig, "Desired path" + (f": {subject}" if subject else f" ({', '.join(labels)})"))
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
    _time_axes(axes, files)
    _legend(fig, axes[0])
    _title(fig, f"Motor voltages (amplifier limits dashed red): {_subject(files, labels)}")
    return fig


def parameters_figure(files: Sequence[FileData]) -> Figure:
    """Adapted control parameters over time: model parameters and feedback gains relative to
    their initial values (θ/θ0), a parameter that starts at 0 in V per unit (decided per
    file). Parameters that do not move are left out; files without adaptation are named in
    the title; InvalidInputError when no file adapted anything."""
    import numpy as np
    from matplotlib.figure import Figure

    from rtcli.core.control.seraji import PARAMETER_NAMES

    _require(files, "parameters", "control parameters", "plot a voltages or run file")
    labels = _labels(files)
    histories = [np.asarray(d.parameters) for d in files]
    adapted = [bool(np.any(h != h[0])) for h in histories]
    if not any(adapted):
        names = ", ".join(str(d.path) for d in files)
        raise InvalidInputError(
            f"{names}: no control parameter changed (no adaptive run): nothing to plot",
            hint="replay with --adaptive, or plot --what errors",
        )
    groups = (
        ("model parameters θ / θ0", range(11), False),
        ("feedback gains θ / θ0", range(11, 17), False),
        ("parameters starting at 0 (V per unit)", range(17), True),
    )
    fig = Figure(figsize=(9.0, 8.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for ax, (ylabel, indexes, from_zero) in zip(axes, groups, strict=True):
        shown = 0
        for k, (d, h, label) in enumerate(zip(files, histories, labels, strict=True)):
            assert d.parameter_t is not None
            if not adapted[k]:
                continue
            for i in indexes:
                if (h[0, i] == 0.0) != from_zero or not np.any(h[:, i] != h[0, i]):
                    continue
                values = h[:, i] if from_zero else h[:, i] / h[0, i]
                name = PARAMETER_NAMES[i] + (f" ({label})" if len(files) > 1 else "")
                ax.step(
                    d.parameter_t,
                    values,
                    where="post",
                    color=PARAMETER_COLORS[i],
                    linestyle=LINESTYLES[k % len(LINESTYLES)],
                    linewidth=1.0,
                    label=name,
                )
                shown += 1
        if not shown:
            ax.text(0.5, 0.5, "none moved", transform=ax.transAxes, ha="center", va="center")
        else:
            ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="x-small")
        ax.set_ylabel(ylabel)
        ax.grid(True, linewidth=0.3)
    _time_axes(axes, files)
    fixed = [d.path.name for d, a in zip(files, adapted, strict=True) if not a]
    note = f"\nnot adapted, so not drawn: {', '.join(fixed)}" if fixed else ""
    _title(
        fig, f"Adapted control parameters (unchanged ones omitted): {_subject(files, labels)}{note}"
    )
    return fig


HEATMAP_AXES = ("turntable", "arm")
"""The axes a sweep's heat map shows by default (the paper's figures' two)."""
MAX_CELLS = 40
"""Distinct values of load (or model error) beyond which a sweep is drawn as a scatter of
its runs (random samples) instead of a grid of cells."""
MAX_ANNOTATED = 12
"""Cells per side up to which each cell is labelled with its value."""
_SCALE = {"turntable": (1e3, "mrad"), "arm": (1e3, "mm"), "rotation_motor": (1.0, "rad")}


def sweep_figure(table: SweepTable, axis: str | None = None, description: str = "") -> Figure:
    """The worst RMS error of a sweep's runs over load (x) × model error (y), one panel
    per axis (turntable and arm, or `axis`) and, where the sweep has both, one row for
    fixed gains and one for adaptive; log colour scale shared by each axis's panels. A
    cell where a run diverged or failed is marked ×, in red. Sweeps of random loads or
    model errors are drawn as the runs themselves, coloured by their error."""
    import numpy as np
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    from rtcli.core.study.sweep import AXES

    if axis is not None and axis not in AXES:
        raise InvalidInputError(f"--axis {axis!r}: expected one of {', '.join(AXES)}")
    if not table.rows:
        raise InvalidInputError("the sweep has no runs; nothing to plot")
    shown = (axis,) if axis is not None else HEATMAP_AXES
    load, error = table.column("load"), table.column("model_error")
    outcome, adaptive = table.column("outcome"), table.column("adaptive")
    modes = [m for m in (False, True) if (adaptive == m).any()]
    loads, errors = np.unique(load), np.unique(error)
    scatter = max(loads.size, errors.size) > MAX_CELLS
    fig = Figure(figsize=(5.2 * len(shown), 0.6 + 4.0 * len(modes)), layout="constrained")
    panels = np.asarray(fig.subplots(len(modes), len(shown), squeeze=False))
    for column, name in enumerate(shown):
        scale, unit = _SCALE[name]
        rms = table.column(f"rms_{name}") * scale
        good = (outcome == "ok") & np.isfinite(rms) & (rms > 0.0)
        finite = rms[good]
        norm = None
        if finite.size:
            norm = LogNorm(finite.min(), max(finite.max(), finite.min() * 1.001))
        image = None
        for row, mode in enumerate(modes):
            ax = panels[row, column]
            mine = adaptive == mode
            ok, bad = good & mine, ~good & mine
            if scatter:
                image = ax.scatter(load[ok], error[ok] * 100.0, c=rms[ok], norm=norm,
                                   cmap="viridis", s=14)  # fmt: skip
                ax.scatter(load[bad], error[bad] * 100.0, marker="x", color="red", s=24)
            else:
                image = _cells(ax, load, error, rms, ok, bad, loads, errors, norm)
            ax.set_xlabel("load (kg)")
            ax.set_ylabel("model error (%)")
            ax.set_title(f"{name.replace('_', ' ')}, {'adaptive' if mode else 'fixed gains'}")
        if image is not None and finite.size:
            fig.colorbar(image, ax=list(panels[:, column]),
                         label=f"worst RMS {name.replace('_', ' ')} error ({unit})")  # fmt: skip
    counts = table.counts()
    broken_runs = counts["diverged"] + counts["failed"]
    note = f"; {broken_runs} diverged or failed (×)" if broken_runs else ""
    title = f"Sweep: {len(table.rows)} runs, the worst of each cell{note}"
    _title(fig, title + (f"\n{description}" if description else ""))
    return fig


def _cells(ax: Any, load: Any, error: Any, rms: Any, ok: Any, bad: Any, loads: Any,
           errors: Any, norm: Any) -> Any:  # fmt: skip
    """One heat map panel: the worst RMS of each (load, model error) cell."""
    import numpy as np

    grid = np.full((errors.size, loads.size), np.nan)
    broken = np.zeros(grid.shape, dtype=bool)
    i, j = np.searchsorted(errors, error), np.searchsorted(loads, load)
    for k in np.flatnonzero(ok):
        grid[i[k], j[k]] = np.fmax(grid[i[k], j[k]], rms[k])
    broken[i[bad], j[bad]] = True
    image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", norm=norm,
                      interpolation="nearest")  # fmt: skip
    ax.set_xticks(range(loads.size), [f"{v:g}" for v in loads])
    ax.set_yticks(range(errors.size), [f"{v * 100:+g}" for v in errors])
    for bi, bj in zip(*np.nonzero(broken), strict=True):
        ax.text(bj, bi, "×", ha="center", va="center", color="red", fontsize=14)
    if max(loads.size, errors.size) <= MAX_ANNOTATED:
        size = 7.0 if loads.size <= 8 else 5.0
        for (gi, gj), value in np.ndenumerate(grid):
            if np.isfinite(value) and not broken[gi, gj]:
                ax.text(gj, gi, f"{value:.2g}", ha="center", va="center", fontsize=size,
                        color="white")  # fmt: skip
    return image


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


def figure_of(items: Sequence[Input], what: str = "errors") -> Figure:
    """A figure of files or results, overlaid: `what` is errors, path, voltages or
    parameters. The figure is not shown or saved (`save_figure` writes it)."""
    from rtcli.api import arguments

    what = arguments.choice("what", what, WHATS)
    if what == "heatmap":
        return _heatmap(items)
    from rtcli.api.reports import datas_of

    return FIGURES[what](datas_of(items))


def _heatmap(items: Sequence[Input]) -> Figure:
    """The heat map of one sweep file (or sweep in memory)."""
    from rtcli.io.mcap import read_mcap
    from rtcli.io.robot_files import read_provenance
    from rtcli.io.sweep_file import read_table

    if len(items) != 1:
        raise InvalidInputError(f"--what heatmap draws one sweep, got {len(items)} files")
    (item,) = items
    if not isinstance(item, str | Path):  # a Sweep in memory (or another result: refused)
        table = getattr(item, "table", None)
        if table is None:
            raise InvalidInputError("--what heatmap draws a sweep, not a run or a path")
        return sweep_figure(table, None, str(getattr(item, "description", "")))
    contents = read_mcap(Path(item))
    kind = read_provenance(contents).kind
    if kind != "sweep":
        raise InvalidInputError(
            f"{item}: a {kind} file; --what heatmap draws a sweep file",
            hint="make one with `rtcli sweep SWEEP.yaml -o SWEEP.mcap`",
        )
    description = contents.metadata.get("sweep", {}).get("description", "")
    return sweep_figure(read_table(contents), None, description)


def plot(*items: Input, what: str = "errors") -> Figure:
    """A matplotlib figure of rtcli files or results, overlaid with a legend from their
    settings: what = "errors" (the paper's Figs. 7–11), "path" (Fig. 6), "voltages" or
    "parameters".

    Example: ``rtcli.plot(fixed, adaptive).savefig("errors.png")``
    """
    return figure_of(items, what)


def save_figure(figure: Figure, output: str | PathLike[str], *, force: bool = False) -> Path:
    """Write a figure as .png, .svg or .pdf (by `output`'s suffix), the same bytes for the
    same figure; an existing file is refused unless `force`.

    Example: ``rtcli.save_figure(rtcli.plot(run, what="parameters"), "theta.svg")``
    """
    from rtcli.api import arguments
    from rtcli.io.atomic import check_target, write_atomically

    if not callable(getattr(figure, "savefig", None)):
        raise arguments.ArgumentTypeError(
            "figure", f"<{type(figure).__name__}>", "expected a matplotlib Figure"
        )
    target, force = arguments.path("output", output), arguments.flag("force", force)
    fmt = output_format(target)
    check_target(target, force)
    write_atomically(target, render(figure, fmt), force)
    return target
