"""What rtcli's figures share: legend texts and titles from the files' settings, the
waves shaded and named, where a run diverged, the legend below the plots."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from rtcli.core.errors import InvalidInputError, Option, Words

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from rtcli.io.run_summary import FileData

LINESTYLES = ("-", "--", ":", "-.")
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


def labels_of(files: Sequence[FileData]) -> list[str]:
    """Legend texts from the settings; the file name added when two would read alike (a
    result in memory is named by its settings already: 'adaptive, 50 kg, simulation')."""
    from rtcli.io.run_summary import label_of, settings_of

    labels = [label_of(settings_of(d)) for d in files]
    alike = len(set(labels)) < len(labels) or len(files) == 1
    out = []
    for label, d in zip(labels, files, strict=True):
        name = d.path.name
        if name == label or name.startswith(label + " #"):
            out.append(name)
        else:
            out.append(f"{label} ({name})" if alike else label)
    return out


def subject_of(files: Sequence[FileData], labels: Sequence[str]) -> str:
    """What was run, for the title: the path's description and the run's label."""
    descriptions = {d.description for d in files}
    path = descriptions.pop() if len(descriptions) == 1 else None
    kinds = {d.info.kind for d in files}
    noun = f"{kinds.pop()}s" if len(kinds) == 1 else "files"
    what = labels[0] if len(files) == 1 else f"{len(files)} {noun}"
    return f"{what}\n{path}" if path else what


def set_title(fig: Figure, text: str) -> None:
    """The figure's title, each line wrapped at TITLE_WIDTH characters."""
    import textwrap

    lines = [w for line in text.splitlines() for w in textwrap.wrap(line, TITLE_WIDTH)]
    fig.suptitle("\n".join(lines), fontsize="medium")


def legend_below(fig: Figure, ax: Any) -> None:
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


def time_axes(axes: Sequence[Any], files: Sequence[FileData]) -> None:
    """Axes over time: the files' waves shaded, where a run diverged marked, t labelled."""
    shade_waves(axes, files)
    mark_divergence(axes, files)
    axes[-1].set_xlabel("time t (s)")


def shade_waves(axes: Sequence[Any], files: Sequence[FileData]) -> None:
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


def mark_divergence(axes: Sequence[Any], files: Sequence[FileData]) -> None:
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


def require(files: Sequence[FileData], part: str, what: str, hint: Words) -> None:
    """Refuse a file that holds no `part` (its `what`) to plot."""
    for d in files:
        if getattr(d, part) is None:
            raise InvalidInputError(
                f"{d.path}: a {d.info.kind} file holds no {what}; cannot plot it",
                hint=("plot a sweep's heat map with ", Option("what", "heatmap"))
                if d.info.kind == "sweep" else hint,
            )  # fmt: skip
