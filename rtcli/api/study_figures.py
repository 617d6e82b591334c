"""The figures `rtcli study paper` draws from its runs: the paper's Figs. 6-11 and the
adaptation itself (every control parameter over the adaptive 50 kg run).

Fig. 7 sets the PD alone against the PD with the feedforward: their errors differ a
hundredfold, so it shows |e| on a log scale. Figs. 8 and 10 are read side by side (fixed
gains at 0 and 50 kg, adaptive at 0 and 50 kg): they share one y-scale, and Fig. 10 holds
the fixed-gain 50 kg run as well, so that claim 2 (adaptive better at 50 kg) can be seen
in it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from rtcli.api.figures import ERROR_ROWS, errors_figure, parameters_figure, path_figure
from rtcli.api.reports import datas_of
from rtcli.api.results import Run
from rtcli.api.study_outputs import FIGURE_RUNS, FIGURES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FIGURES", "FIGURE_RUNS", "SHARED_SCALE", "study_figure", "study_figures"]

SHARED_SCALE = ("fig8", "fig10")
"""Figures drawn on one y-scale, to be compared."""

MARGIN = 1.05
"""Headroom above the largest |e| of a shared scale."""


def shared_limits(runs: Sequence[Run]) -> tuple[float, ...]:
    """Per row of the error figure, the largest |e| of `runs` (in the row's unit) with a
    margin: one y-scale for the figures that draw them."""
    return tuple(
        MARGIN * max(float(abs(run.e[:, column]).max()) * scale for run in runs)
        for column, _, _, scale in ERROR_ROWS
    )


def study_figure(what: str, runs: Sequence[Run], limits: Sequence[float] | None = None
                 ) -> Figure:  # fmt: skip
    """One of the study's figures (`what` of `FIGURES`) of its runs."""
    files = datas_of(runs)
    if what == "path":
        return path_figure(files[:1])
    if what == "parameters":
        return parameters_figure(files)
    return errors_figure(files, log=what == "log", limits=limits)


def study_figures(runs: Mapping[str, Run]) -> dict[str, Figure]:
    """Every figure of `FIGURES`, by stem, from the study's runs by name."""
    shared = shared_limits([runs[n] for stem in SHARED_SCALE for n in FIGURE_RUNS[stem]])
    return {
        stem: study_figure(what, [runs[n] for n in FIGURE_RUNS[stem]],
                           shared if stem in SHARED_SCALE else None)
        for stem, what, _ in FIGURES
    }  # fmt: skip
