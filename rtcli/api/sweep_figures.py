"""A sweep's heat map: the worst RMS error over load × model error."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rtcli.api import arguments
from rtcli.api.figure_parts import set_title
from rtcli.core.errors import InvalidInputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from rtcli.core.study.sweep import SweepTable

__all__ = ["CELL_LABEL_SIZE", "sweep_figure"]

HEATMAP_AXES = ("turntable", "arm")
"""The axes a sweep's heat map shows by default (the paper's figures' two)."""
MAX_CELLS = 40
"""Distinct values of load (or model error) beyond which a sweep is drawn as a scatter of
its runs (random samples) instead of a grid of cells."""
MAX_ANNOTATED = 12
"""Cells per side up to which each cell is labelled with its value."""
CELL_LABEL_SIZE = 8.0
"""Points of a cell's label (legible at the figure's 150 dpi and printed at its size)."""
CELL_INCHES = 0.6
"""Inches a cell is wide at the least, so that its label fits in it."""
BRIGHT = 0.6
"""A cell whose colour is past this fraction of the colour scale is labelled in black."""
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

    if axis is not None:
        arguments.choice("axis", axis, AXES)
    if not table.rows:
        raise InvalidInputError("the sweep has no runs; nothing to plot")
    shown = (axis,) if axis is not None else HEATMAP_AXES
    load, error = table.column("load"), table.column("model_error")
    outcome, adaptive = table.column("outcome"), table.column("adaptive")
    modes = [m for m in (False, True) if (adaptive == m).any()]
    loads, errors = np.unique(load), np.unique(error)
    scatter = max(loads.size, errors.size) > MAX_CELLS
    width = 5.2 if scatter else max(5.2, CELL_INCHES * loads.size + 2.2)
    height = 4.0 if scatter else max(4.0, 0.4 * errors.size + 1.6)
    fig = Figure(figsize=(width * len(shown), 0.6 + height * len(modes)), layout="constrained")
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
    set_title(fig, title + (f"\n{description}" if description else ""))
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
        for (gi, gj), value in np.ndenumerate(grid):
            if np.isfinite(value) and not broken[gi, gj]:
                bright = norm is not None and float(norm(value)) > BRIGHT
                ax.text(gj, gi, f"{value:.2g}", ha="center", va="center",
                        fontsize=CELL_LABEL_SIZE, color="black" if bright else "white")  # fmt: skip
    return image
