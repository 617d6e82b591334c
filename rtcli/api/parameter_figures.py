"""The adapted control parameters over a run: all 18 of `PARAMETER_NAMES`, each in one of
four panels by what it is and how it can be read.

1. the model parameters that start away from 0, relative to their start (θ / θ0);
2. the model parameters that start at 0 (friction voltages, the centrifugal and the arm's
   stiffness terms of a start without them), in their own units (V, V/m, V s²/rad²);
3. the six feedback gains relative to the profile's PD (θ / θ0);
4. the payload, kg, with the real load of the run dashed: what the adaptation identified.

Which panel a model parameter goes to is decided per file (a replay that continues starts
where the last one ended). Unchanged parameters are drawn too (flat, and marked so in the
legend): every parameter is in the figure.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from rtcli.api.figure_parts import (
    LINESTYLES,
    PARAMETER_COLORS,
    labels_of,
    require,
    set_title,
    subject_of,
    time_axes,
)
from rtcli.core.errors import InvalidInputError, Option

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from rtcli.io.run_summary import FileData

__all__ = ["PANELS", "parameters_figure"]

PANELS = (
    "model parameters\nθ / θ0",
    "model parameters\nfrom 0 (own units)",
    "feedback gains\nθ / θ0",
    "payload (kg)",
)
"""The panels' y labels, top to bottom."""
MODEL, FROM_ZERO, GAINS, PAYLOAD = range(4)
REFERENCE = "_reference"
"""The label of a panel's reference line (the real load): not a parameter, not in a legend."""


def _panel(name: str, start: float) -> int:
    """The panel of parameter `name` that starts at `start`."""
    if name == "payload":
        return PAYLOAD
    if name.startswith(("kp_", "kd_")):
        return GAINS
    return FROM_ZERO if start == 0.0 else MODEL


def parameters_figure(files: Sequence[FileData]) -> Figure:
    """Adapted control parameters over time, of every file that adapted (see the module's
    docstring); InvalidInputError when no file adapted anything."""
    import numpy as np
    from matplotlib.figure import Figure

    require(files, "parameters", "control parameters", "plot a voltages or run file")
    histories = [np.asarray(d.parameters) for d in files]
    adapted = [bool(np.any(h != h[0])) for h in histories]
    if not any(adapted):
        names = ", ".join(str(d.path) for d in files)
        raise InvalidInputError(
            f"{names}: no control parameter changed (no adaptive run): nothing to plot",
            hint=("replay with ", Option("adaptive", True), ", or plot ",
                  Option("what", "errors")),
        )  # fmt: skip
    labels = labels_of(files)
    fig = Figure(figsize=(9.0, 10.0), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True, height_ratios=(3, 2, 3, 2))
    for k, (d, h, label) in enumerate(zip(files, histories, labels, strict=True)):
        if adapted[k]:
            _draw_file(axes, d, h, k, label if len(files) > 1 else "")
    for ax, ylabel in zip(axes, PANELS, strict=True):
        ax.set_ylabel(ylabel)
        ax.grid(True, linewidth=0.3)
        if ax.lines:
            ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="x-small")
    time_axes(axes, files)
    fixed = [d.path.name for d, a in zip(files, adapted, strict=True) if not a]
    note = f"\nnot adapted, so not drawn: {', '.join(fixed)}" if fixed else ""
    set_title(fig, f"Adapted control parameters: {subject_of(files, labels)}{note}")
    return fig


def _draw_file(axes: Sequence[Any], d: FileData, history: Any, k: int, label: str) -> None:
    """Every parameter of one file into its panel; the real load dashed on the payload's."""
    import numpy as np

    from rtcli.core.control.parameters import PARAMETER_NAMES, PARAMETER_UNITS
    from rtcli.io.run_summary import settings_of

    assert d.parameter_t is not None
    style = LINESTYLES[k % len(LINESTYLES)]
    for i, name in enumerate(PARAMETER_NAMES):
        values, start = history[:, i], float(history[0, i])
        panel = _panel(name, start)
        relative = panel in (MODEL, GAINS) and start != 0.0
        raw = panel == FROM_ZERO or (panel == GAINS and start == 0.0)
        text = name + (f" ({PARAMETER_UNITS[name]})" if raw else "")
        if not np.any(values != start):
            text += ", unchanged"
        axes[panel].step(
            d.parameter_t, values / start if relative else values, where="post",
            color=PARAMETER_COLORS[i], linestyle=style, linewidth=1.0,
            label=text + (f" ({label})" if label else ""),
        )  # fmt: skip
    load = settings_of(d).get("load")
    if isinstance(load, float):
        axes[PAYLOAD].axhline(load, color="0.4", linestyle=":", linewidth=1.0, label=REFERENCE)
        axes[PAYLOAD].annotate(
            f"real load {load:g} kg", (1.0, load), xycoords=("axes fraction", "data"),
            ha="right", va="bottom", fontsize="x-small", color="0.3",
        )  # fmt: skip
